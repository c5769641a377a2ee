"""``fvsafc export c``: the experiment's controllers as a C99 library, checked in the loop."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fvsafc.cli import _args

NAME = "export"
HELP = ("write the controllers of example1|example2|FILE.toml as a self-contained C99 library; "
        "--check runs the closed loop with it against the simulator")
#: The exit statuses, as ``--help`` states them.
EPILOG = ("exit status: 0 written (and with --check: passed, the C and its closed loop at "
          "round-off); 1 --check failed: the C disagrees with the simulator; 2 invalid input, "
          "no C compiler, or a compiler error or warning; 3 --check: the C agrees with the "
          "simulator (shadow run and mirror), its closed loop moves beyond round-off by what "
          "the loop's own sensitivity explains (docs/deploying.md)")
#: Exit status of each verdict of --check.
EXIT_STATUS = {"passed": 0, "failed": 1, "sensitive": 3}

#: Export targets: the C99 library of fvsafc.codegen.c_export.
TARGETS = ("c",)


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc export``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from fvsafc.examples.registry import EXAMPLE_NAMES

    p.epilog = EPILOG
    p.add_argument("target", choices=TARGETS, help="what to write: c (a C99 library)")
    p.add_argument("example", metavar=_args.SUBJECT_METAVAR,
                   help=f"{' or '.join(EXAMPLE_NAMES)}, or an experiment file FILE.toml "
                        "(its first case)")
    p.add_argument("--out", required=True, type=_args.path, metavar="DIR",
                   help="folder for fvsafc_controller.h and fvsafc_controller.c (created)")
    p.add_argument("--check", action="store_true",
                   help="compile with cc (double and -DFVSAFC_FLOAT), run the closed loop with "
                        "the C controller and compare u, s and the weights with the simulator: "
                        "the C fed the simulator's inputs (shadow) within 1e-9, the closed loop "
                        "within 1e-9 or, with the simulator's controller fed the closed loop's "
                        "inputs (mirror) within 1e-9, within 100 times the simulator's own "
                        "movement under a last-bit change of its initial weights (exit "
                        "status 3)")
    p.add_argument("--t-final", type=_args.positive, default=None,
                   help="horizon of the check (s); default the experiment's (10 s for the "
                        "examples)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


#: The table's row of the simulator's own run under a last-bit change of its initial weights.
PERTURBED_LABEL = "simulator v0 +-1 ulp"


def _row(label: str, deviation: dict, ns: str) -> str:
    cells = [f"{deviation[k]['relative']:.2e}" if k in deviation else "-"
             for k in ("u", "s", "v_norm", "fhat", "ghat", "x")]
    return f"{label:<20} " + " ".join(f"{c:>9}" for c in cells) + f" {ns:>8}"


def _stopped(c: dict) -> str:
    """Where and why the simulator's run of a check stopped before its horizon."""
    return (f"the simulator's run stopped before {c['t_final']:g} s ({c['status']}: "
            f"{c['message']}); the check compares the {c['steps']} steps it ran")


def _report(c: dict, dt: float) -> None:
    print(f"C controller against the simulator, {c['t_final']:g} s ({c['steps']} steps at "
          f"dt = {dt:g} s); largest deviation relative to the largest |value| of each "
          "trace, loop by loop:")
    print(f"{'run':<20} " + " ".join(f"{h:>9}" for h in ("u", "s", "||v||", "fhat", "ghat", "x"))
          + f" {'ns/step':>8}")
    for build in ("double", "float"):
        b = c[build]
        print(_row(f"{build} closed loop", b["closed_loop"]["deviation"],
                   f"{b['ns_per_step']:.0f}"))
        print(_row(f"{build} shadow", b["shadow"]["deviation"], ""))
        if b["mirror"]:
            print(_row(f"{build} mirror", b["mirror"]["deviation"], ""))
    print(_row(PERTURBED_LABEL, c["perturbed"]["deviation"], ""))
    print(f"({PERTURBED_LABEL}: the simulator itself under a last-bit change of its initial "
          f"weights, each way" + ("; mirror: the closed loop against the simulator's controller "
                                  "fed its own inputs, x the same by construction)"
                                  if c["double"]["mirror"] else ")"))
    if c["status"] != "ok":
        print(f"note: {_stopped(c)}")
    if c["note"]:
        print(f"note: {c['note']}")
    tol, factor = c["tolerance"], c["sensitivity_factor"]
    if c["verdict"] == "passed":
        print(f"passed: the C agrees with the simulator within {tol:g} (u, s and ||v|| of the "
              f"double build, closed loop and shadow)")
    elif c["verdict"] == "sensitive":
        print(f"sensitive: the C agrees with the simulator's controller on the simulator's "
              f"trajectory (shadow) and on its own (mirror), within {tol:g}; its closed "
              f"loop deviates by {', '.join(c['sensitive'])} (in parentheses: times the "
              f"simulator's own movement under a last-bit change of its initial weights, at "
              f"most {factor:g}): the loop amplifies round-off (exit status 3)")
    else:
        print(f"FAILED: {'; '.join(c['reasons'])}")


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc export c``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        0 (written, and the check passed), 1 (the check failed: the C disagrees with the
        simulator), 2 (invalid input, no C compiler, or a compilation error), 3 (the C agrees,
        the closed loop is sensitive beyond round-off: :data:`EXIT_STATUS`).
    """
    from fvsafc.codegen.c_export import HEADER, SOURCE
    from fvsafc.common.files import write_text_atomic
    from fvsafc.common.jsonsafe import json_safe
    from fvsafc.examples.registry import EXAMPLE_NAMES

    out_dir = _args.output_dir("--out", args.out)
    for name in (HEADER, SOURCE):
        # Both checked before either is written: the header was written, then the source
        # failed on a folder of its name, which left half a library.
        if (out_dir / name).exists() and not (out_dir / name).is_file():
            raise _args.UsageError(f"--out {str(args.out)!r}: {str(out_dir / name)!r} is a "
                                   f"directory or another file than a regular one; the "
                                   f"library writes its {name} there")
    target = args.example
    if args.example not in EXAMPLE_NAMES:
        if not args.example.endswith(".toml") and not Path(args.example).exists():
            raise _args.UsageError(
                f"{_args.SUBJECT_METAVAR} {args.example!r}: neither an example "
                f"({', '.join(EXAMPLE_NAMES)}) nor an experiment file FILE.toml")
        # Loaded once: a file read twice (a pipe, <(...)) was empty the second time.
        target = _args.experiment_file(_args.SUBJECT_METAVAR, args.example)
    from fvsafc.deploy.check import check, check_size, deployment
    from fvsafc.deploy.tables import controller_library

    dep = deployment(target)
    dt = dep.simulation["dt"]
    if args.t_final is not None:
        if not args.check:
            raise _args.UsageError("--t-final sets the horizon of --check only; add --check")
        _args.horizon("--t-final", args.t_final, dt)
    if args.check:
        from fvsafc.deploy.c_build import compiler, no_compiler_message

        if compiler() is None:
            raise _args.UsageError(f"--check: {no_compiler_message()}")
        check_size(dep, args.t_final)   # refused before the files are written
    files = controller_library(dep.plant, dep.controllers, dt=dt, title=dep.title)
    written = [str(write_text_atomic(out_dir / name, text, parents=True))
               for name, text in files.items()]
    result = {"target": args.example, "title": dep.title, "files": written}
    if args.check:
        result["check"] = check(dep, files, t_final=args.t_final)
    if args.json:
        print(json.dumps(json_safe(result)))
    else:
        print(f"{dep.title}: wrote {', '.join(written)}")
        if args.check:
            _report(result["check"], dt)
    if not args.check:
        return 0
    c = result["check"]
    if args.json and c["status"] != "ok":
        print(f"fvsafc export: check: {_stopped(c)}", file=sys.stderr)
    if args.json and c["verdict"] == "failed":
        print(f"fvsafc export: check failed: {'; '.join(c['reasons'])}", file=sys.stderr)
    elif args.json and c["verdict"] == "sensitive":
        print(f"fvsafc export: check: the C agrees with the simulator; its closed loop "
              f"amplifies round-off: {', '.join(c['sensitive'])}", file=sys.stderr)
    return EXIT_STATUS[c["verdict"]]
