"""``fvsafc prove``: run every proof script and print a one-line verdict per claim."""

from __future__ import annotations

import argparse
import json

from fvsafc.audit.proof_runner import proof_names, run_proofs
from fvsafc.cli._args import UsageError

NAME = "prove"
HELP = "run the symbolic proofs in proofs/ and print one verdict per claim"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", help="proofs to run (default: all)")
    p.add_argument("--verbose", "-v", action="store_true", help="print every certificate in full")
    p.add_argument("--json", action="store_true", help="print the certificates as JSON")


def run(args: argparse.Namespace) -> int:
    if args.verbose and args.json:
        # --json prints every certificate in full already: --verbose was ignored without a word.
        raise UsageError("--verbose prints the certificates as text, --json prints them in "
                         "full as JSON: give one of them")
    unknown = set(args.names) - set(proof_names())
    if unknown:
        raise UsageError(f"NAME: unknown proof(s) {sorted(unknown)}; "
                         f"available: {proof_names()}")
    # Each proof once, in the order given (a repeated name ran it twice).
    results = run_proofs(list(dict.fromkeys(args.names)) or None)
    if args.json:
        print(json.dumps({name: cert.as_dict() for name, cert in results}, indent=2))
    else:
        for name, cert in results:
            if args.verbose:
                print(cert.render(), end="\n\n")
            status = "ok  " if cert.passed else "FAIL"
            print(f"[{status}] {name:<22} {cert.verdict:<11} {cert.summary}  "
                  f"({cert.seconds:.1f} s)")
    return 0 if all(cert.passed for _, cert in results) else 1
