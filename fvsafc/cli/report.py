"""``fvsafc report``: regenerate the whole study into reports/ (the README's first command)."""

from __future__ import annotations

import argparse
from pathlib import Path

from fvsafc.cli import _args

NAME = "report"
HELP = "regenerate the full reproducible report into reports/ (Markdown + PNG + data.json)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="reports", help="output folder (default: reports/)")
    p.add_argument("--quick", action="store_true", help="fewer seeds and cases (for CI)")
    p.add_argument("--seeds", type=_args.count, default=10, help="seeds per configuration")


def run(args: argparse.Namespace) -> int:
    from fvsafc.report.builder import ReportConfig, build_report

    out = _args.output_dir("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    index = build_report(ReportConfig(out=Path(args.out), quick=args.quick, seeds=args.seeds))
    print(f"report written: {index}")
    return 0
