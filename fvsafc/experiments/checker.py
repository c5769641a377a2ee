"""Type and range checks of experiment-file values, each failure naming ``file: key``.

:class:`Checker` is the base of the schema's checker (:mod:`fvsafc.experiments.schema`):
strings, numbers, integers, seeds, arrays and tables, each refused with an
:class:`~fvsafc.experiments.config.ExperimentError` that names the file, the key and the
reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from fvsafc.experiments.config import ExperimentError
from fvsafc.simulation.setup import MAX_SEED

__all__ = ["Checker"]


class Checker:
    """Type and range checks that raise :class:`ExperimentError` naming ``file: key``.

    Parameters
    ----------
    file : str
        The file named in every message.
    """

    def __init__(self, file: str):
        self.file = file

    def fail(self, key: str, reason: str) -> ExperimentError:
        """The error naming the file and ``key``.

        Parameters
        ----------
        key : str
            The dotted key.
        reason : str
            What is wrong, with the value.

        Returns
        -------
        ExperimentError
        """
        return ExperimentError(f"{self.file}: {key}: {reason}")

    def table(self, value, key: str) -> dict:
        """Check ``value`` at ``key`` (a table).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {type(value).__name__} {value!r}")
        return value

    def string(self, value, key: str, choices: Sequence[str] | None = None) -> str:
        """Check ``value`` at ``key`` (a string, optionally one of choices).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.
        choices : sequence of str, optional
            The allowed values.

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {type(value).__name__} {value!r}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"must be one of {list(choices)}, got {value!r}")
        return value

    def boolean(self, value, key: str) -> bool:
        """Check ``value`` at ``key`` (``true`` or ``false``).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.

        Returns
        -------
        bool

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason (a number or string is refused).
        """
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, got {type(value).__name__} {value!r}")
        return value

    def number(self, value, key: str, *, low: float | None = None, high: float | None = None,
               strict_low: bool = False) -> float:
        """Check ``value`` at ``key`` (a finite number within bounds).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.
        low, high : float, optional
            Bounds (None: unbounded).
        strict_low : bool
            ``value > low`` instead of ``>= low``.

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {type(value).__name__} {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(key, f"must be finite, got {v}")
        if low is not None and (v <= low if strict_low else v < low):
            raise self.fail(key, f"must be {'>' if strict_low else '>='} {low:g}, got {v:g}")
        if high is not None and v > high:
            raise self.fail(key, f"must be <= {high:g}, got {v:g}")
        return v

    def integer(self, value, key: str, *, low: int | None = None,
                high: int | None = None) -> int:
        """Check ``value`` at ``key`` (an integer within bounds).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.
        low, high : int, optional
            Bounds, inclusive (None: unbounded).

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {type(value).__name__} {value!r}")
        if low is not None and value < low:
            raise self.fail(key, f"must be >= {low}, got {value}")
        if high is not None and value > high:
            raise self.fail(key, f"must be <= {high}, got {value}")
        return value

    def seed(self, value, key: str) -> int:
        """Check ``value`` at ``key`` (an integer in [0, 2^63)).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        return self.integer(value, key, low=0, high=MAX_SEED - 1)

    def numbers(self, value, key: str, length: int | None = None) -> list[float]:
        """Check ``value`` at ``key`` (an array of numbers).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.
        length : int, optional
            The required number of entries.

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of numbers, got {type(value).__name__} "
                                 f"{value!r}")
        if length is not None and len(value) != length:
            raise self.fail(key, f"must have {length} entries, got {len(value)}")
        return [self.number(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def strings(self, value, key: str, length: int | None = None) -> list[str]:
        """Check ``value`` at ``key`` (an array of strings).

        Parameters
        ----------
        value : object
            The value read from the file.
        key : str
            The dotted key, named in the error.
        length : int, optional
            The required number of entries (one per loop).

        Returns
        -------
        object
            ``value`` as its checked type.

        Raises
        ------
        ExperimentError
            Naming the file, the key and the reason.
        """
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of strings, got {type(value).__name__} "
                                 f"{value!r}")
        if length is not None and len(value) != length:
            raise self.fail(key, f"must have one entry per loop ({length}), got {len(value)}")
        return [self.string(v, f"{key}[{i}]") for i, v in enumerate(value)]


# ----------------------------------------------------------------------------- the file
