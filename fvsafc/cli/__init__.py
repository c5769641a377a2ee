"""The ``fvsafc`` command line.

Each subcommand lives in its own module of this package exposing ``NAME``, ``HELP``,
``register(parser)`` and ``run(args) -> int``; modules are discovered, so adding a command never
touches this file (modules whose names start with ``_``, such as :mod:`fvsafc.cli._args`, are
helpers, not commands).

No command prints a Python traceback for a bad argument or a bad file: every error reaches the
user as one line on stderr (:func:`main`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from fvsafc import __version__
from fvsafc.cli._args import ArgumentParser, UsageError, one_line
from fvsafc.common import progress
from fvsafc.common.errors import ParameterError

__all__ = ["main", "build_parser"]

#: Exit status of a command interrupted by Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130

#: Exit status of a command whose output reader went away (``| head``): 128 + SIGPIPE.
EXIT_BROKEN_PIPE = 141

#: Exit status of a command ended by SIGTERM (128 + SIGTERM), as the shell reports one.
EXIT_TERMINATED = 143


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as Ctrl-C is: the same cleanups run."""


def _on_sigterm(signum, frame) -> None:
    raise _Terminated()


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`_Terminated` in the block (main thread only), as SIGINT raises
    KeyboardInterrupt: by default it ended the process at once, leaving a report's stage
    folder and the temporary file of a write behind, without a word."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class StdoutError(OSError):
    """A write to stdout failed (a full disk, ``> /dev/full``): not a file of the command's."""


class _NamedStdout:
    """stdout whose write errors are :class:`StdoutError` (a broken pipe stays itself).

    Such an error names no file, so it reached the user as a traceback.
    """

    def __init__(self, stream) -> None:
        self._stream = stream

    def _call(self, name: str, *args):
        try:
            return getattr(self._stream, name)(*args)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc.errno, exc.strerror or str(exc)) from exc

    def write(self, text: str) -> int:
        return self._call("write", text)

    def flush(self) -> None:
        self._call("flush")

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


@contextmanager
def _stdout_named() -> Iterator[None]:
    """In the block, stdout's write errors are :class:`StdoutError`; it is flushed at the end,
    so that an error of the last buffered lines is raised here too, not at the exit."""
    stream = sys.stdout
    sys.stdout = _NamedStdout(stream)
    try:
        yield
        sys.stdout.flush()
    finally:
        sys.stdout = stream


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the exit's flush cannot fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _command_modules():
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            yield importlib.import_module(f"{__name__}.{info.name}")


class _DefaultsFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, unless the help already says it or it has none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if ("default" in text or action.default in (None, False, argparse.SUPPRESS)
                or not action.option_strings):
            return text
        return f"{text} (default: %(default)s)"


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    """The parser of ``fvsafc`` with one subparser per command module.

    Returns
    -------
    parser : argparse.ArgumentParser
        With one-line errors (exit status 2) for the command and every subcommand.
    runners : dict
        Command name -> its ``run(args) -> int``.
    """
    parser = ArgumentParser(
        prog="fvsafc",
        description="Fast variable-structure adaptive fuzzy control: derive, prove, simulate, "
                    "audit.")
    parser.add_argument("--version", action="version", version=f"fvsafc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    runners = {}
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP,
                           formatter_class=_DefaultsFormatter)
        mod.register(p)
        # Its own parser reports what it does not know, under its own name.
        p.set_defaults(_command_parser=p)
        runners[mod.NAME] = mod.run
    return parser, runners


def _os_error_line(exc: OSError, args: argparse.Namespace | None = None) -> str:
    """``cannot access [OPTION] 'PATH': REASON`` for an OSError on a file (both paths if two).

    The option is named where the path is the value the command line gave one (``--save
    /proc/x.csv``), so that the user knows which argument to change, and so is the option or
    file key a command's checks resolved a path from (``args._path_names``: path -> name, for
    ``falsify.out`` taken from the experiment file's folder, a ``--save`` made absolute).
    """
    reason = exc.strerror or str(exc)
    paths = " -> ".join(repr(str(f)) for f in (exc.filename, exc.filename2) if f is not None)
    named = getattr(args, "_path_names", None) or {}
    if isinstance(exc.filename, str | os.PathLike) and os.fspath(exc.filename) in named:
        return f"cannot access {named[os.fspath(exc.filename)]} {paths}: {reason}"
    parser = getattr(args, "_command_parser", None)
    for action in getattr(parser, "_actions", ()):
        value = getattr(args, action.dest, None)
        if (action.option_strings and isinstance(value, str | os.PathLike)
                and isinstance(exc.filename, str | os.PathLike)
                and os.fspath(value) == os.fspath(exc.filename)):
            return f"cannot access {action.option_strings[-1]} {paths}: {reason}"
    return f"cannot access {paths}: {reason}"


def main(argv: list[str] | None = None) -> int:
    """Run ``fvsafc COMMAND ...``.

    Errors reach the user as one line on stderr, without a traceback:

    - a malformed command line or a number outside its range (argparse):
      ``fvsafc COMMAND: error: MESSAGE``, :class:`SystemExit` with code 2;
    - an argument refused by a command's own checks before any work (a missing file, an
      output folder that does not exist: :class:`~fvsafc.cli._args.UsageError`):
      ``fvsafc COMMAND: error: MESSAGE``, exit status 2;
    - a :class:`~fvsafc.common.errors.ParameterError` escaping a command (an inadmissible
      gain, a malformed experiment file...): ``fvsafc COMMAND: MESSAGE``, exit status 2;
    - a run the command needs that diverges
      (:class:`~fvsafc.simulation.result.SimulationFailed`): ``fvsafc COMMAND: MESSAGE``
      (when and where), exit status 1;
    - an :class:`OSError` on a file (it names a path: an unreadable input, a full disk):
      ``fvsafc COMMAND: error: cannot access [OPTION] 'PATH': REASON`` (the option whose
      value the path is, if any), exit status 2;
    - Ctrl-C: ``fvsafc COMMAND: interrupted``, exit status 130; SIGTERM, after the same
      cleanups (a store's open transaction rolled back, temporary files and stages removed):
      ``fvsafc COMMAND: terminated``, exit status 143;
    - stdout closed by its reader (``fvsafc ... | head``): nothing more, exit status 141;
    - stdout that takes no more (a full disk, ``> /dev/full``):
      ``fvsafc COMMAND: error: cannot write the standard output: REASON``, exit status 2.

    Any other exception is a bug and keeps its traceback.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``fvsafc``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The command's exit status: 0 (ok), 1 (a finding: a diverged run, a failed proof), 2
        (an error above, or no command: the help is printed), 3 (``export c --check``: the C
        agrees with the simulator, its closed loop amplifies round-off), 130 (interrupted),
        141 (stdout closed by its reader), 143 (terminated by SIGTERM).

    Raises
    ------
    SystemExit
        With code 2 for usage errors, 0 for ``--help`` and ``--version``.
    """
    # Figures are files here: no window, whatever the platform's default backend. A backend
    # the user chose (MPLBACKEND) wins; the library itself never picks one.
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser, runners = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # ``fvsafc verify --seeds 2``: "fvsafc verify: error: ...", not "fvsafc: error: ...".
        getattr(args, "_command_parser", parser).error(
            f"unrecognized arguments: {' '.join(unknown)}")
    if args.command is None:
        parser.print_help()
        return 2
    if hasattr(args, "fig_format"):
        if args.fig_format is not None and getattr(args, "plot", None) is None:
            # The format of figures no option asked for: nothing would be written.
            getattr(args, "_command_parser", parser).error(
                f"--format {args.fig_format} is the format of the figures of --plot DIR: "
                "give --plot DIR too")
        args.fig_format = args.fig_format or "png"
    prog = f"fvsafc {args.command}"
    try:
        # --json prints one JSON object and nothing else: no progress bars either.
        with (_sigterm_as_interrupt(), progress.quiet(bool(getattr(args, "json", False))),
              _stdout_named()):
            status = int(runners[args.command](args) or 0)
        return status
    except StdoutError as exc:
        _say(f"{prog}: error: cannot write the standard output: {exc.strerror}")
        _silence_stdout()
        return 2
    except UsageError as exc:
        _say(f"{prog}: error: {one_line(str(exc))}")
        return 2
    except ParameterError as exc:
        _say(f"{prog}: {one_line(str(exc))}")
        return 2
    except BrokenPipeError:
        # The reader of stdout stopped early (``fvsafc ... | head``): nothing is wrong with
        # the command. Point stdout at /dev/null so that the exit's flush cannot fail again.
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        if exc.filename is None:
            raise
        _say(f"{prog}: error: {one_line(_os_error_line(exc, args))}")
        return 2
    except Exception as exc:
        # A run the command needs diverged (the gains, not a bug): its message, as simulate
        # gives it. Only a loaded simulator raises one (the CLI imports it lazily).
        result = sys.modules.get("fvsafc.simulation.result")
        if result is None or not isinstance(exc, result.SimulationFailed):
            raise
        _say(f"{prog}: {one_line(str(exc))}")
        return 1
    except _Terminated:
        _say(f"{prog}: terminated")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _say(f"{prog}: interrupted")
        return EXIT_INTERRUPTED


def _say(line: str) -> None:
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


if __name__ == "__main__":
    sys.exit(main())
