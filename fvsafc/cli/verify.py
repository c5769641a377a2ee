"""``fvsafc verify``: judge every claim of the paper and write the claims ledger.

Writes ``ledger.json`` and ``ledger.md`` into ``--out`` (default ``reports/``; with ``--only``, a
partial ledger, only into an ``--out`` given) and prints one
line per claim. The exit status is non-zero only if a check errors; a refuted or
not-reproduced claim is a finding, not a failure.
"""

from __future__ import annotations

import argparse
import sys

from fvsafc.cli import _args

NAME = "verify"
HELP = "check every claim of the paper and write the claims ledger (JSON + Markdown)"


#: Profiles of :data:`fvsafc.audit.strategies.PROFILES` (named here so that building the CLI
#: parser does not import hypothesis).
PROFILE_NAMES = ("ci", "thorough")


def _claim_ids(text: str) -> str:
    """argparse ``type=`` of ``--only``: comma-separated ids of the claims ledger, checked."""
    ids = [x.strip() for x in text.split(",") if x.strip()]
    if not ids:   # an empty --only is not the full ledger (which is --only left out)
        raise argparse.ArgumentTypeError(f"no claim id in {text!r}: give one or more, "
                                         f"comma-separated (fvsafc verify --list), or leave "
                                         f"--only out for every claim")
    from fvsafc.audit.ledger import claim_ids

    known = claim_ids()
    unknown = [x for x in ids if x not in known]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown claim id(s) {unknown} in {text!r}; known: "
                                         f"{', '.join(known)}")
    return text


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc verify``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("subject", metavar=_args.SUBJECT_METAVAR, nargs="?", default=None,
                   help="an experiment file FILE.toml: judge the claims on its plant and gains "
                        "(default: the paper's ledger on example1 and example2)")
    p.add_argument("--profile", choices=PROFILE_NAMES, default="ci",
                   help="amount of evidence: 'ci' (derandomized, quick) or 'thorough'")
    p.add_argument("--json", action="store_true", help="print the ledger as JSON on stdout")
    p.add_argument("--out", default=None, type=_args.path, metavar="DIR",
                   help="folder of ledger.json and ledger.md (default: reports/, or "
                        "reports/NAME/ for an experiment file named NAME; with --only, "
                        "written only when given)")
    p.add_argument("--only", default=None, type=_claim_ids,
                   help="comma-separated claim ids to judge (default: all; see --list)")
    p.add_argument("--list", action="store_true", help="list the claim ids and exit")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")


def run(args: argparse.Namespace) -> int:
    from fvsafc.audit.ledger import CLAIMS, build_ledger, write_ledger

    if args.list:
        for spec in CLAIMS:
            print(f"{spec.id:<22} {spec.reference:<36} {spec.claim}")
        return 0
    only = None if args.only is None else [x.strip() for x in args.only.split(",") if x.strip()]
    subject = None if args.subject is None else _args.study_subject(args.subject)
    if subject is not None and subject.builtin:
        subject = None   # a built-in example: the paper's ledger judges both examples
    # A partial ledger (--only) is written only where asked: by default it would replace the
    # full ledger of reports/ with a few claims.
    write = args.out is not None or only is None
    if args.out is None:
        args.out = "reports" if subject is None else f"reports/{subject.name}"
    out = _args.output_dir("--out", args.out) if write else None
    progress = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    try:
        ledger = build_ledger(args.profile, only=only, progress=progress, subject=subject)
    except ValueError as exc:   # a claim id the subject's ledger does not judge
        raise _args.UsageError(f"--only {args.only}: {exc}") from None
    if write:
        out.mkdir(parents=True, exist_ok=True)
        jpath, mpath = write_ledger(ledger, args.out)
        wrote = f"wrote {jpath} and {mpath}"
    else:
        wrote = "not written (--only: a partial ledger; --out DIR writes it)"
    if args.json:
        print(ledger.to_json())
    else:
        width = max(len(c.id) for c in ledger.claims)
        for c in ledger.claims:
            verdict = c.verdict + ("*" if c.condition else "")
            print(f"{c.id:<{width}}  {verdict:<16}  {c.evidence[:100]}")
        counts = ", ".join(f"{n} {v}" for v, n in sorted(ledger.counts().items()))
        print(f"\n{len(ledger.claims)} claims: {counts} ({ledger.seconds:.0f} s, profile "
              f"{ledger.profile}); * = with a condition (see the ledger); {wrote}")
    for c in ledger.errors:
        print(f"fvsafc verify: check of {c.id} errored:" + (f"\n{c.error}" if c.error else
                                                         f" {c.evidence}"), file=sys.stderr)
    return 1 if ledger.errors else 0
