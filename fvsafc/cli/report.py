"""``fvsafc report``: regenerate the whole study (the README's first command), or one plant's."""

from __future__ import annotations

import argparse
import sys

from fvsafc.cli import _args
from fvsafc.common.files import staged_folder

NAME = "report"
HELP = ("regenerate the full reproducible report into reports/ (Markdown + PNG + data.json), "
        "or the whole study of one plant: fvsafc report FILE.toml --out DIR")


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc report``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("subject", metavar=_args.SUBJECT_METAVAR, nargs="?", default=None,
                   help="an experiment file FILE.toml (or example1/example2 taken as one): "
                        "the whole study of its plant. Default: the paper's report")
    p.add_argument("--out", default=None, type=_args.path, metavar="DIR",
                   help="output folder (default: reports/, or reports/NAME/ for a plant NAME)")
    p.add_argument("--quick", action="store_true",
                   help="at most 2 seeds, the ci ledger profile, shorter tuning and one "
                        "comparison figure per variant (for CI)")
    p.add_argument("--seeds", type=_args.count, default=None,
                   help="seeds per configuration (default: 10 for the paper's report, 5 for "
                        "a plant; at most 2 with --quick)")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc report``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0, or 1 when the study's own run diverges.
    """
    if args.quick and args.seeds is not None and args.seeds > 2:
        # The quick report caps the seeds at 2: more, given, would be dropped unsaid (and the
        # command quoted in its captions would claim them).
        raise _args.UsageError(f"--seeds {args.seeds}: --quick runs at most 2 seeds per "
                               f"configuration; leave out --quick to run {args.seeds}")
    if args.subject is None:
        from fvsafc.report.builder import ReportConfig, build_report

        out = _args.output_dir("--out", "reports" if args.out is None else args.out)
        # Built in a stage and published at the end: an interrupted report leaves the
        # folder's previous one whole, not half old and half new.
        with staged_folder(out) as stage:
            index = build_report(ReportConfig(out=stage, quick=args.quick,
                                              seeds=args.seeds or 10))
        print(f"wrote {out / index.relative_to(stage)}")
        return 0
    from fvsafc.report.plant_report import PlantReportConfig, build_plant_report

    subject = _args.study_subject(args.subject)
    out = _args.output_dir(
        "--out", f"reports/{subject.name}" if args.out is None else args.out)
    command = " ".join(["fvsafc report", args.subject, "--out", str(out)]
                       + (["--quick"] if args.quick else [])
                       + ([f"--seeds {args.seeds}"] if args.seeds else []))
    from fvsafc.simulation.result import SimulationFailed

    try:
        with staged_folder(out) as stage:
            index = build_plant_report(PlantReportConfig(subject, stage, quick=args.quick,
                                                         seeds=args.seeds or 5,
                                                         command=command))
    except SimulationFailed as exc:
        # The file's gains make the study's own run diverge: nothing to report on (the stage
        # is removed, a previous report in the folder kept).
        print(f"fvsafc report: the study's run of FVSAFC with the file's gains diverged, so "
              f"there is no report ({exc}; `fvsafc simulate {args.subject}` shows the run)",
              file=sys.stderr)
        return 1
    print(f"wrote {out / index.relative_to(stage)}")
    return 0
