"""Argument checks every layer shares: a number is a number, not a boolean or a string."""

from __future__ import annotations

import numpy as np

from fvsafc.common.errors import ParameterError

__all__ = ["real_number", "positive_number", "boolean", "sequence"]


def real_number(name: str, value) -> float:
    """``value`` as a float; booleans, strings and non-numbers refused in one line.

    ``float()`` alone would take ``True`` as 1 and ``'3'`` as 3: only numbers are numbers here.
    Finiteness and ranges are the caller's to check.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value given.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ParameterError
        ``"<name> must be a real number, got <type> <value>"``.
    """
    if not isinstance(value, (bool, np.bool_, str, bytes)):
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    raise ParameterError(f"{name} must be a real number, got {type(value).__name__} {value!r}")


def positive_number(name: str, value) -> float:
    """``value`` as a finite float > 0 (a band, a width): :func:`real_number`, then the range.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value given.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ParameterError
        ``"<name> must be a finite number > 0, got <value>"``.
    """
    number = real_number(name, value)
    if not (np.isfinite(number) and number > 0):
        raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def boolean(name: str, value) -> bool:
    """``value`` as a bool; only ``True`` and ``False`` (or numpy's) are flags here.

    ``bool()`` would take ``"no"`` and ``"false"`` as true.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value given.

    Returns
    -------
    bool
        The value.

    Raises
    ------
    ParameterError
        ``"<name> must be True or False, got <type> <value>"``.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ParameterError(f"{name} must be True or False, got {type(value).__name__} {value!r}")


def sequence(name: str, value) -> tuple:
    """``value`` as a tuple of its items; a string, a mapping or a non-iterable is refused.

    Iterating a string would take its characters as items, and ``None`` would fail inside
    the caller with a message about ``NoneType``.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        The value given.

    Returns
    -------
    tuple
        The items.

    Raises
    ------
    ParameterError
        ``"<name> must be a sequence (list or tuple), got <type> <value>"``.
    """
    if not isinstance(value, (str, bytes, dict)):
        try:
            return tuple(value)
        except TypeError:
            pass
    shown = repr(value)
    shown = f" {shown}" if len(shown) <= 60 else ""   # not a whole controller's repr
    raise ParameterError(
        f"{name} must be a sequence (list or tuple), got {type(value).__name__}{shown}")
