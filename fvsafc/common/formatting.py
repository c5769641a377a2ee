"""Numbers as text for tables, evidence lines and reports: the one formatter they share."""

from __future__ import annotations

import math

__all__ = ["fmt"]


def fmt(x, digits: int = 4, *, inf: str = "never", none: str = "never") -> str:
    """``x`` with ``digits`` significant digits.

    Parameters
    ----------
    x : float, int, str or None
        The value; anything that is not a number is printed with ``str``.
    digits : int
        Significant digits (``%g`` style).
    inf : str
        Text for ``+inf`` (a time never reached, a bound that is infinite); ``-inf`` prints
        as ``-inf``.
    none : str
        Text for ``None`` and NaN (no value).

    Returns
    -------
    str
        The formatted value.
    """
    if x is None:
        return none
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        try:
            x = float(x)  # numpy scalars
        except (TypeError, ValueError):
            return str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return none
        if math.isinf(x):
            return inf if x > 0 else "-inf"
    return f"{x:.{digits}g}"
