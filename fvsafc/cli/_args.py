"""Checks of command-line arguments, shared by the commands of :mod:`fvsafc.cli`.

Every command checks its arguments before any work (tuning, compiling, simulating): numbers
through the ``type=`` functions of this module (finite, in range; argparse reports a bad value
as ``argument --seeds: must be an integer >= 1, got '0'``), files and output paths through
:func:`input_file`, :func:`output_file` and :func:`output_dir`, which raise :class:`UsageError`.
:func:`fvsafc.cli.main` turns a :class:`UsageError` into the one line
``fvsafc COMMAND: error: MESSAGE`` and exit status 2, as argparse's own errors
(:class:`ArgumentParser`, which raises ``SystemExit(2)``).

This module imports nothing of the other command modules (it is not a command: its name starts
with ``_``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from fvsafc.common.errors import ParameterError

__all__ = ["ArgumentParser", "UsageError", "usage_exit", "integer", "number", "count", "seed",
           "non_negative", "positive", "finite", "input_file", "output_file", "output_dir",
           "horizon", "experiment_file", "add_subject", "study_subject", "subject_help",
           "SUBJECT_METAVAR", "add_plot"]


class UsageError(ParameterError):
    """A command-line argument outside its admissible set; the message names option and value."""


def one_line(text: str) -> str:
    """``text`` on one line: its lines joined by ``"; "``, blank lines dropped.

    Parameters
    ----------
    text : str
        A message, possibly over several lines.

    Returns
    -------
    str
    """
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


def usage_exit(prog: str, message: str) -> NoReturn:
    """Print ``PROG: error: MESSAGE`` as one line on stderr and exit with status 2.

    The :class:`SystemExit` raised carries the line as its text and 2 as its ``code``, so an
    uncaught one exits 2 without printing anything more.

    Parameters
    ----------
    prog : str
        ``fvsafc`` or ``fvsafc COMMAND``.
    message : str
        What is wrong, naming the option and the value.

    Raises
    ------
    SystemExit
        Always, with ``code`` 2.
    """
    line = f"{prog}: error: {one_line(message)}"
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
    exc = SystemExit(line)
    exc.code = 2
    raise exc


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with one-line errors (no usage block), exit status 2.

    Subparsers made by :meth:`add_subparsers` are of this class too.
    """

    def _print_message(self, message: str, file=None) -> None:
        # argparse drops an error writing --help or --version: into a full stdout (> /dev/full)
        # they exited 0 with nothing written. A reader gone (| head) stays quiet, as there.
        if not message:
            return
        file = sys.stderr if file is None else file
        try:
            file.write(message)
            file.flush()
        except BrokenPipeError:
            pass
        except OSError as exc:
            usage_exit(self.prog, f"cannot write the standard output: {exc.strerror or exc}")

    def error(self, message: str) -> NoReturn:
        """Report a malformed command line as one line and exit 2.

        Parameters
        ----------
        message : str
            argparse's message (``argument --seeds: ...``).

        Raises
        ------
        SystemExit
            Always, with ``code`` 2.
        """
        usage_exit(self.prog, message)


# ----------------------------------------------------------------------------- numbers
def integer(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=`` for integers in ``[low, high]``.

    Parameters
    ----------
    low, high : int, optional
        Bounds, inclusive; None: unbounded.

    Returns
    -------
    callable
        ``str -> int``, raising :class:`argparse.ArgumentTypeError` with a message that names
        the constraint and the value.
    """
    if low is not None and high is not None:
        want = f"an integer in [{low}, {high}]"
    elif low is not None:
        want = f"an integer >= {low}"
    elif high is not None:
        want = f"an integer <= {high}"
    else:
        want = "an integer"

    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
        if (low is not None and value < low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return value

    parse.__name__ = "integer"
    return parse


def number(low: float | None = None, *, strict: bool = True) -> Callable[[str], float]:
    """An argparse ``type=`` for finite floats, optionally bounded below.

    Parameters
    ----------
    low : float, optional
        Lower bound; None: any finite number.
    strict : bool
        ``value > low`` (True) or ``value >= low`` (False).

    Returns
    -------
    callable
        ``str -> float``, raising :class:`argparse.ArgumentTypeError` for text that is not a
        number, for nan and infinities, and for values below the bound.
    """
    if low is None:
        want = "a finite number"
    else:
        want = f"a finite number {'>' if strict else '>='} {low:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
        if not math.isfinite(value) or (
                low is not None and (value <= low if strict else value < low)):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return value

    parse.__name__ = "number"
    return parse


#: Counts (cases, seeds, repetitions, generations): integers >= 1.
count = integer(1)
#: Sizes that may be zero: integers >= 0.
non_negative = integer(0)
#: Seeds: integers in [0, 2^63), the seed range of a run and of an experiment file.
seed = integer(0, 2 ** 63 - 1)
#: Times, periods, horizons: finite numbers > 0.
positive = number(0.0)
#: Any finite number.
finite = number()


def horizon(option: str, t_final: float, dt: float, dt_option: str | None = None) -> None:
    """Check that ``t_final`` is a whole number of control periods ``dt`` (as the simulator will).

    Parameters
    ----------
    option : str
        The option(s) to name in the message, e.g. ``"--t-final"``.
    t_final, dt : float
        Horizon and control period (s).
    dt_option : str, optional
        Where ``dt`` came from (``"--dt"``), named too when the user gave it: the one changed
        may be either.

    Raises
    ------
    UsageError
        Naming the option and the value.
    """
    from fvsafc.simulation.setup import control_grid

    try:
        control_grid(t_final, dt, 1)
    except ParameterError as exc:
        given = f" with {dt_option} {dt:g}" if dt_option else ""
        raise UsageError(f"{option} {t_final:g}{given}: {exc}") from None


# ----------------------------------------------------------------------------- paths
def path(text: str) -> str:
    """An argparse ``type=`` for a path option: any text but an empty one.

    An empty ``--plot ""`` or ``--save ""`` would otherwise read as the option not given (or
    as the current folder) and be ignored without a word.

    Parameters
    ----------
    text : str
        The value given.

    Returns
    -------
    str
        ``text`` unchanged.

    Raises
    ------
    argparse.ArgumentTypeError
        If ``text`` is empty or only blanks.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must be a path, got {text!r}")
    return text


def input_file(option: str, value: str | os.PathLike) -> Path:
    """A file that must exist and be a regular file (or a readable stream such as a FIFO).

    Parameters
    ----------
    option : str
        The option or positional argument to name (``--store``, ``FILE``).
    value : str or path-like
        The path given.

    Returns
    -------
    Path

    Raises
    ------
    UsageError
        If the path does not exist, is a directory or cannot be read.
    """
    path = Path(value)
    if not path.exists():
        raise UsageError(f"{option} {str(value)!r}: no such file")
    if path.is_dir():
        raise UsageError(f"{option} {str(value)!r}: is a directory, not a file")
    if not os.access(path, os.R_OK):
        raise UsageError(f"{option} {str(value)!r}: not readable")
    return path


def output_file(option: str, value: str | os.PathLike, *, what: str = "") -> Path:
    """A file to be written: its folder must exist, and it must be a regular file if it exists.

    A missing folder is an error (not created), so that a mistyped path is not silently made.

    Parameters
    ----------
    option : str
        The option to name.
    value : str or path-like
        The path given.
    what : str, optional
        Prefix of the message (``cannot write plot``).

    Returns
    -------
    Path

    Raises
    ------
    UsageError
        If the path is empty, a directory or another file than a regular one, or its folder
        is missing or not a folder.
    """
    path = Path(value)
    head = f"{option} {str(value)!r}: " + (f"{what}: " if what else "")
    if not str(value).strip():
        raise UsageError(f"{head}give a file name (the path is empty)")
    if path.is_dir():
        raise UsageError(f"{head}is a directory, not a file")
    if path.exists() and not path.is_file():
        # The atomic write renames a new file onto the path: a device or a pipe (/dev/null,
        # as root) would be replaced by a regular file, not written to.
        raise UsageError(f"{head}is not a regular file (a device, a pipe or a socket), which "
                         f"writing would replace: give the path of a file")
    parent = path.parent
    if not parent.exists():
        raise UsageError(f"{head}folder {str(parent)!r} does not exist (a file's folder is "
                         f"not created, so that a mistyped path is not made: create it first)")
    if not parent.is_dir():
        raise UsageError(f"{head}{str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{head}folder {str(parent)!r} is not writable")
    if reason := _refuses_new_files(parent):
        raise UsageError(f"{head}folder {str(parent)!r} takes no new file ({reason})")
    return path


def _refuses_new_files(folder: Path) -> str:
    """Why a file cannot be created in ``folder`` ("" if it can), found by creating one.

    The permission bits do not tell it all: as root every folder passes ``os.access``, yet
    /proc or /sys take no file, and a read-only mount fails only at the write. Checked here, it
    fails before the work instead of after it.
    """
    import tempfile

    try:
        fd, probe = tempfile.mkstemp(prefix=".fvsafc-probe-", dir=folder)
    except OSError as exc:
        return f"creating one there failed: {exc.strerror or exc}"
    os.close(fd)
    os.unlink(probe)
    return ""


def not_an_input(option: str, value: str | os.PathLike, what: str,
                 inputs: dict[str, str | os.PathLike], given: str | None = None) -> None:
    """Refuse an output that is one of the command's inputs: writing it would replace them.

    Parameters
    ----------
    option : str
        The option (or key) to name.
    value : str or path-like
        The output path.
    what : str
        What would be written there (``the table``).
    inputs : dict
        The inputs by description (``{"the result store": path}``).
    given : str, optional
        The text the user gave, if ``value`` was resolved from it (named in the message).

    Raises
    ------
    UsageError
        Naming the option, the path and the input it is.
    """
    for name, other in inputs.items():
        if Path(value).resolve() == Path(other).resolve():
            shown = str(value) if given is None else given
            raise UsageError(f"{option} {shown!r}: is {name}, which {what} would replace: "
                             f"give another file")


def output_dir(option: str, value: str | os.PathLike) -> Path:
    """A folder to write into: created later (with its parents) if missing.

    Checked now: it is not an existing file, and its nearest existing ancestor is a writable
    folder.

    Parameters
    ----------
    option : str
        The option to name.
    value : str or path-like
        The path given.

    Returns
    -------
    Path

    Raises
    ------
    UsageError
        If the path or an ancestor is a file, or the folder cannot be created or written.
    """
    head = f"{option} {str(value)!r}: "
    if not str(value).strip():
        raise UsageError(f"{head}give a folder (an empty path would write into the current one)")
    path = Path(value)
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        where = "is a file" if probe == path else f"{str(probe)!r} is a file"
        raise UsageError(f"{head}{where}, not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(f"{head}folder {str(probe)!r} is not writable")
    if probe.exists() and (reason := _refuses_new_files(probe)):
        raise UsageError(f"{head}folder {str(probe)!r} takes no new file ({reason})")
    return path


def experiment_file(option: str, value: str, *, first_case: bool = True):
    """Load the experiment file of a command: it must exist, be a text file and valid.

    Parameters
    ----------
    option : str
        The argument to name (``FILE``).
    value : str
        The path given.
    first_case : bool
        The command runs the file's first case (every command but ``sweep``, which stores a
        refused case as invalid): a first case whose random draws are refused is an error
        naming the file, the case and the draws.

    Returns
    -------
    Experiment
        As :func:`fvsafc.experiments.experiment.load_experiment` returns it.

    Raises
    ------
    UsageError
        If the file is missing, a directory or not UTF-8 text.
    ParameterError
        If its content is not a valid experiment (the message names file, key and reason).

    Notes
    -----
    A basis of more than :data:`fvsafc.cli._rules.RULE_WARNING` rules per estimator prints
    one warning line on stderr (rules, expected time, the fix ``basis = "loop"``).
    """
    from fvsafc.experiments.experiment import load_experiment

    input_file(option, value)
    try:
        exp = load_experiment(value)
    except UnicodeDecodeError as exc:
        raise UsageError(f"{option} {str(value)!r}: not a text file ({exc.reason} at byte "
                         f"{exc.start}); an experiment file is TOML") from None
    _warn_rule_growth(exp)
    if first_case and exp.random:
        _check_first_draws(exp)
    return exp


def _check_first_draws(exp) -> None:
    """Refuse a first case whose [sweep.random] draws give a configuration no run can take.

    Grid points and the ends of bounded draws are checked when the file is read; a normal
    draw has no ends, so its first case is checked here, naming what it drew.
    """
    from fvsafc.common.errors import ParameterError
    from fvsafc.experiments.build import build

    case = next(exp.cases(limit=1))
    try:
        build(exp.resolve(case.params, case.seed))
    except ParameterError as exc:
        drawn = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                          for k, v in exp.draw(case.seed).items())
        raise ParameterError(f"{exp.file}: sweep.random: the first case (case seed "
                             f"{case.seed}: {drawn}) is refused: {one_line(str(exc))}; "
                             "fvsafc sweep stores such a case as invalid, a single run needs "
                             "another [sweep.seeds] start or narrower draws") from None


def _warn_rule_growth(exp) -> None:
    """Print :func:`fvsafc.cli._rules.rule_warning` of a file once, to stderr, when it applies."""
    from fvsafc.cli._rules import rule_warning
    from fvsafc.experiments.build import build

    built = build(exp.config)     # cached: the command's own build reuses it
    sim = exp.config["simulation"]
    line = rule_warning(built.plant, built.controllers, n_steps=round(sim["t_final"] / sim["dt"]),
                        substeps=sim["substeps"], dt=sim["dt"], where=exp.file)
    if line:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()


# ----------------------------------------------------------------------------- subjects
#: Metavar and help of the positional argument of every command that studies a plant.
SUBJECT_METAVAR = "EXAMPLE|FILE"


def subject_help() -> str:
    """Help of the positional ``EXAMPLE|FILE`` argument.

    Returns
    -------
    str
        Names the built-in examples and the experiment-file alternative.
    """
    from fvsafc.examples.registry import EXAMPLE_NAMES

    return (f"a built-in example ({', '.join(EXAMPLE_NAMES)}) or an experiment file FILE.toml "
            f"(docs/experiment-files.md; `fvsafc show example1` prints a template)")


def add_subject(p: argparse.ArgumentParser) -> None:
    """Add the positional ``EXAMPLE|FILE`` argument (dest ``subject``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    """
    p.add_argument("subject", metavar=SUBJECT_METAVAR, help=subject_help())


def study_subject(value: str):
    """The study subject named by a command's ``EXAMPLE|FILE`` argument.

    Parameters
    ----------
    value : str
        An example name or the path of an experiment file.

    Returns
    -------
    Example
        :func:`fvsafc.experiments.subject.study_subject` of the example or the file.

    Raises
    ------
    UsageError
        For a value that is neither an example nor an existing, readable text file.
    ParameterError
        For an invalid file (naming file, key and reason).
    """
    from fvsafc.examples.registry import EXAMPLE_NAMES, EXAMPLES
    from fvsafc.experiments.subject import is_example_name, subject_from_experiment

    if is_example_name(value):
        return EXAMPLES[value]
    if not os.path.exists(value) and not value.endswith(".toml"):
        raise UsageError(f"{SUBJECT_METAVAR} {value!r}: neither a built-in example "
                         f"({', '.join(EXAMPLE_NAMES)}) nor an experiment file FILE.toml")
    return subject_from_experiment(experiment_file(SUBJECT_METAVAR, value))


def add_plot(p: argparse.ArgumentParser, what: str) -> None:
    """Add ``--plot DIR`` and ``--format`` (png, svg, pdf) of a command's figures.

    Parameters
    ----------
    p : argparse.ArgumentParser
        A command's parser.
    what : str
        The figures, for the help text.
    """
    p.add_argument("--plot", type=path, metavar="DIR", help=f"write {what} into DIR")
    # No default here: main tells a --format given without --plot (nothing to write) from
    # none given, then takes png.
    p.add_argument("--format", dest="fig_format", default=None, choices=("png", "svg", "pdf"),
                   help="figure format of --plot (vector: svg, pdf; default png)")
