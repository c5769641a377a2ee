"""``fvsafc falsify FILE.toml``: search an experiment's [falsify] box for its worst case."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from fvsafc.cli import _args

NAME = "falsify"
HELP = ("search initial states, delays and disturbances for the worst reaching-time ratio or "
        "a boundary-layer exit; save the worst case as a replayable experiment file")


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc falsify``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("file", metavar="FILE", help="experiment file (TOML) with a [falsify] table")
    p.add_argument("--maxiter", type=_args.count, default=None,
                   help="generations (default: the file's)")
    p.add_argument("--popsize", type=_args.count, default=None,
                   help="population per dimension (default: the file's)")
    p.add_argument("--seed", type=_args.integer(0, 2 ** 32 - 1), default=None,
                   help="optimiser seed in [0, 2^32 - 1] (default: the file's)")
    p.add_argument("--objective", default=None, metavar="NAME",
                   help="what to maximise (default: the file's falsify.objective): "
                        "theta_ratio (N-time to the self-consistent layer over the corrected "
                        "Lemma 1 time), layer_invariance (max |s|/delta after entry), "
                        "error_bounds (|e|/(36), |e'|/(37) inside), reaching_ratio, layer_exit")
    p.add_argument("--save", default=None, type=_args.path, metavar="FILE",
                   help="where to save the worst case as a replayable experiment file "
                        "(default: the file's falsify.out, taken from FILE's folder, else "
                        "FILE_worst.toml beside FILE; a relative --save is taken from the "
                        "working folder, as every other option's path)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def check(args: argparse.Namespace):
    """Check the arguments and the file before the search.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (counts and the seed already checked by their types).

    Returns
    -------
    Experiment
        The loaded experiment file.

    Raises
    ------
    UsageError
        For an unknown objective, a missing or unreadable file, a file without a
        ``[falsify]`` table or a replay file into a missing folder or onto FILE itself.
    ParameterError
        For an invalid experiment file.
    """
    from fvsafc.experiments.schema import OBJECTIVES

    if args.objective is not None and args.objective not in OBJECTIVES:
        raise _args.UsageError(f"--objective must be one of {', '.join(OBJECTIVES)}, "
                               f"got {args.objective!r}")
    exp = _args.experiment_file("FILE", args.file)
    if exp.falsify is None:
        raise _args.UsageError(f"FILE {args.file!r}: the file has no [falsify] table")
    # The replay file as fvsafc.experiments.falsify resolves it: a relative falsify.out is
    # taken from the experiment file's folder; --save, as any path of the command line, from
    # the working folder (made absolute here, before the library joins it to the file's).
    option, out = ("falsify.out", exp.falsify["out"]) if args.save is None else ("--save",
                                                                               args.save)
    if out is None:
        # The default replay beside FILE is checked too: a folder there of that name, or a
        # folder taking no file, failed only after the whole search.
        option, out = "the replay file (FILE_worst.toml beside FILE)", os.fspath(
            Path(exp.file).parent / f"{Path(exp.file).stem}_worst.toml")
    if out is not None:
        if not str(out).strip():
            # Refused before it is joined to the file's folder, which would make it that folder.
            raise _args.UsageError(f"{option} {out!r}: give a file name (the path is empty)")
        path = Path(out)
        if not path.is_absolute():
            path = (Path.cwd() if option == "--save" else Path(exp.file).parent) / path
        if option == "--save":
            args.save = os.fspath(path)
        _args.output_file(option, path)
        # The replay, which has no [falsify] table, was written over the file searched.
        _args.not_an_input(option, path, "the replay", {"the experiment file FILE": exp.file},
                           given=str(out))
        # A write that fails after the search (a folder the checks cannot tell is unwritable,
        # such as /proc) names the option or key too (fvsafc.cli._os_error_line).
        args._path_names = {os.fspath(path): option}
    return exp


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc falsify`` and print the worst case found (or one JSON object).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0 (ok) or 2 (invalid file or option).
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.common.jsonsafe import json_safe
    from fvsafc.experiments.falsify import falsify

    exp = check(args)
    try:
        # The library's progress bar (fvsafc.common.progress) shows generations and the worst.
        res = falsify(exp, maxiter=args.maxiter, popsize=args.popsize, seed=args.seed,
                      out=args.save, objective=args.objective)
    except ParameterError as exc:
        print(f"fvsafc falsify: {exc}", file=sys.stderr)
        return 2
    if args.json:
        # Strict JSON: a diverged worst case scores inf, written as null (json_safe).
        print(json.dumps(json_safe(res.as_dict())))
        return 0
    print(file=sys.stderr)
    ev = res.evaluation
    print(f"{res.experiment}: {res.evaluations} runs in {res.seconds:.1f} s ({res.objective})")
    print("worst case: " + ", ".join(f"{k} = {v:.4g}" for k, v in ev.scores.items())
          + (" (diverged)" if ev.diverged else ""))
    if res.objective == "theta_ratio" and ev.theta_reading():
        print(f"  {ev.theta_reading()}")
    for path, value in res.best.items():
        print(f"  {path} = {value:.6g}")
    print(f"wrote {res.replay_file} (replay: fvsafc simulate {res.replay_file})")
    return 0
