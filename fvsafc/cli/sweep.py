"""``fvsafc sweep FILE.toml``: run every case of an experiment file into its result store."""

from __future__ import annotations

import argparse
import json
import socket
import sys
from pathlib import Path

from fvsafc.cli import _args

NAME = "sweep"
HELP = "run the cases of an experiment file (grids, random draws, seeds) into a result store"

#: Seconds to wait for the scheduler of ``--scheduler`` before giving up (dask's default is 30).
CONNECT_TIMEOUT_S = 5.0


def register(p: argparse.ArgumentParser) -> None:
    """Add the arguments of ``fvsafc sweep``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    p.add_argument("file", metavar="FILE", help="experiment file (TOML) with its [sweep]")
    p.add_argument("--workers", type=_args.count, default=None,
                   help="threads of the embedded local pool (default: all cores); not with "
                        "--scheduler")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on this dask.distributed scheduler instead (tcp://host:8786); an "
                        f"unreachable one fails after {CONNECT_TIMEOUT_S:g} s")
    p.add_argument("--store", metavar="PATH", default=None, type=_args.path,
                   help="SQLite result store (default: FILE with the suffix .sqlite); its folder "
                        "must exist")
    p.add_argument("--limit", type=_args.non_negative, default=None, metavar="N",
                   help="only the first N cases")
    p.add_argument("--summary", metavar="DIR", default=None, type=_args.path,
                   help="write heatmaps, the reaching-time distribution, the worst cases and "
                        "(with [sweep] reaching = true) the N-time reaching distributions into "
                        "DIR")
    p.add_argument("--export", metavar="FILE", default=None, type=_args.path,
                   help="also write the store's cases as a table to FILE (.parquet with "
                        "pyarrow, or .csv)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: cases_total, cases_done, cases_run_now, "
                        "cases_per_s, statuses (of the cases run now), statuses_stored (of "
                        "the whole store), ...")


def check(args: argparse.Namespace):
    """Check the file and the output paths before any case runs.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``--workers`` and ``--limit`` already checked by their types).

    Returns
    -------
    Experiment
        The loaded experiment file.

    Raises
    ------
    UsageError
        For ``--workers`` with ``--scheduler``, a missing or unreadable file, a ``--store``
        into a missing folder (or onto a directory), a ``--summary`` folder that cannot be
        made and an ``--export`` onto the store or the experiment file or without its suffix.
    ParameterError
        For an invalid experiment file.
    """
    # A case a draw makes invalid is stored as such: the first one too.
    if args.workers is not None and args.scheduler is not None:
        # The cluster's worker threads are the parallelism there: the count had been ignored.
        raise _args.UsageError(f"--workers {args.workers} sets the threads of the embedded "
                               f"local pool, which --scheduler replaces (a cluster runs on its "
                               f"workers' threads): give one of the two")
    exp = _args.experiment_file("FILE", args.file, first_case=False)
    if args.store is not None:
        _args.output_file("--store", args.store)
    if args.summary:
        _args.output_dir("--summary", args.summary)
    if args.export:
        _args.output_file("--export", args.export)
        # The suffix export_store reads: ".csv" alone is a name without one (a dot file),
        # which had passed here and been refused only after the whole sweep ran.
        suffix = Path(args.export).suffix.lower()
        if suffix not in (".parquet", ".csv"):
            raise _args.UsageError(f"--export {args.export!r}: the suffix must be .parquet or "
                                   f".csv, got {suffix or 'none'!r}")
        # The table replaced the store it was read from: every stored case was lost.
        store = args.store if args.store is not None else Path(args.file).with_suffix(".sqlite")
        _args.not_an_input("--export", args.export, "the table",
                           {"the result store": store, "the experiment file": args.file})
    return exp


def _host_port(address: str) -> tuple[str, tuple[str, int]] | None:
    """``(scheme, (host, port))`` of a ``tcp://``, ``tls://`` or schemeless address, else None.

    Raises
    ------
    UsageError
        For a tcp/tls address without a numeric port in 1..65535.
    """
    scheme, sep, location = address.partition("://")
    if not sep:
        scheme, location = "tcp", address
    if scheme not in ("tcp", "tls"):
        return None
    host, colon, port = location.rpartition(":")
    if not colon or not port.isdigit() or not host:
        raise _args.UsageError(f"--scheduler {address!r}: not an address of the form "
                               f"tcp://HOST:PORT")
    if not 1 <= int(port) <= 65535:
        # The resolver's own answer to port 99999 read "Connection refused".
        raise _args.UsageError(f"--scheduler {address!r}: port {int(port)} is not in "
                               f"1..65535")
    return scheme, (host.strip("[]"), int(port))


def connect(address: str, timeout: float | None = None):
    """A dask.distributed client of the scheduler at ``address``, or a one-line error, fast.

    A tcp/tls address is first probed with a plain socket: a refused connection fails at once,
    and on plain tcp a listener that does not send dask's handshake within ``timeout`` seconds
    is refused too; then the client waits at most ``timeout`` seconds for the scheduler.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or any address dask.distributed accepts).
    timeout : float, optional
        Seconds to wait for the connection; default :data:`CONNECT_TIMEOUT_S`.

    Returns
    -------
    distributed.Client
        Connected; the caller closes it.

    Raises
    ------
    UsageError
        If the address is malformed, inproc (unreachable from another process), one dask
        cannot use, or nothing answers there within ``timeout``.
    """
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    if address.partition("://")[0] == "inproc":
        # dask read it as host and port and failed with "not enough values to unpack".
        raise _args.UsageError(f"--scheduler {address!r}: an inproc address is reachable only "
                               f"inside the process that made it: give tcp://HOST:PORT")
    scheme_port = _host_port(address)
    if scheme_port is not None:
        scheme, hp = scheme_port
        try:
            with socket.create_connection(hp, timeout=timeout) as sock:
                # A dask server writes its handshake as soon as it accepts a plain-tcp
                # connection; silence means something else listens there.
                if scheme == "tcp" and not sock.recv(1, socket.MSG_PEEK):
                    raise _args.UsageError(f"--scheduler {address!r}: the connection was "
                                           f"closed: not a dask scheduler")
        except TimeoutError:
            raise _args.UsageError(f"--scheduler {address!r}: no dask scheduler answered "
                                   f"within {timeout:g} s") from None
        except OSError as exc:
            raise _args.UsageError(f"--scheduler {address!r}: cannot connect: "
                                   f"{exc.strerror or exc}") from None
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the optional extra
        raise _args.UsageError("--scheduler needs dask.distributed: "
                               "pip install 'fvsafc[distributed]'") from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, ValueError) as exc:
        raise _args.UsageError(f"--scheduler {address!r}: cannot connect: "
                               f"{_args.one_line(str(exc))}") from None
    except Exception as exc:
        # A transport dask lists but cannot load here (ucx:// without its package raised a
        # TypeError with its traceback): the address cannot be used, whatever the cause.
        raise _args.UsageError(f"--scheduler {address!r}: cannot connect: dask.distributed "
                               f"failed to use this address ({type(exc).__name__}: "
                               f"{_args.one_line(str(exc))})") from None


def run(args: argparse.Namespace) -> int:
    """Run ``fvsafc sweep`` and print the report (or one JSON object).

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
    from fvsafc.experiments.store import StoreEmpty
    from fvsafc.experiments.sweep import run_sweep, summarize
    from fvsafc.experiments.sweep_units import units_info

    exp = check(args)
    client = connect(args.scheduler) if args.scheduler else None
    try:
        # The library's progress bar (fvsafc.common.progress) shows cases/s and the ETA.
        report = run_sweep(exp, store=args.store, workers=args.workers,
                           scheduler=client, limit=args.limit)
        out = report.as_dict()
        if args.summary and not Path(report.store).exists():
            # --limit 0 on a sweep never run: no store was made, so nothing to summarise.
            out["summary"] = {"dir": args.summary, "figures": [],
                              "note": f"no cases: {report.store} does not exist (--limit 0 "
                                      "runs nothing and makes no store)"}
        elif args.summary:
            try:
                # The file's units, not those recorded when the store was made: a label
                # edited since then leaves the cases valid and must not go stale.
                summary = summarize(report.store, args.summary, units=units_info(exp))
                out["summary"] = {"dir": args.summary, "figures": summary.get("figures", []),
                                  "reaching_n_time": summary.get("reaching_n_time")}
            except StoreEmpty as exc:   # the sweep itself succeeded: say so, not an error
                out["summary"] = {"dir": args.summary, "figures": [], "note": str(exc)}
        if args.export:
            from fvsafc.experiments.store_export import export_store

            out["export"] = str(export_store(report.store, args.export))
    except ParameterError as exc:
        print(f"fvsafc sweep: {exc}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
    if args.json:
        print(json.dumps(out))
        return 0
    # With --limit the count is of the first cases only; the summary reads the whole store.
    of = (f" (the first {report.cases_total} of the file's {exp.n_cases}, --limit)"
          if args.limit is not None else "")
    stored = ", ".join(f"{n} {status}" for status, n in report.statuses_stored.items())
    if args.limit == 0:
        # Nothing asked to run (the summary of a store as it is): "0/0 cases" told nothing.
        print(f"{report.experiment}: --limit 0, nothing run; {report.store} holds "
              f"{stored or 'no case'} of the file's {exp.n_cases} "
              f"case{'s' if exp.n_cases != 1 else ''}")
    else:
        print(f"{report.experiment}: {report.cases_done}/{report.cases_total} cases{of} in "
              f"{report.store}; ran {report.cases_run_now} now in {report.seconds:.1f} s "
              f"({report.cases_per_s:.3g} cases/s, {report.executor}), of which "
              f"{report.diverged} diverged and {report.invalid} invalid; the store holds "
              f"{stored or 'no case'}")
    if args.summary and "note" in out["summary"]:
        print(f"summary: none written: {out['summary']['note']}")
    elif args.summary:
        from fvsafc.experiments.sweep_reaching import format_reaching_summary

        for line in format_reaching_summary(out["summary"]["reaching_n_time"]):
            print(line)
        for path in [f"{args.summary}/summary.json", f"{args.summary}/worst_cases.md",
                     *out["summary"]["figures"]]:
            print(f"wrote {path}")
    if args.export:
        print(f"wrote {out['export']}")
    return 0
