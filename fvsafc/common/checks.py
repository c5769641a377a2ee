"""Argument checks every layer shares: a number is a number, not a boolean or a string."""

from __future__ import annotations

import numpy as np

from fvsafc.common.errors import ParameterError

__all__ = ["real_number"]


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
