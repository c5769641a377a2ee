"""Numbers as text for tables, evidence lines and reports: the one formatter they share."""

from __future__ import annotations

import math

__all__ = ["fmt", "band_text", "grouped", "unit_of", "in_unit", "loop_units", "shared_unit"]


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


def band_text(band) -> str:
    """A settle band as given: ``0.005``, or ``[0.005, 0.01]`` for one per loop.

    Parameters
    ----------
    band : float or sequence of float
        Shared, or one per loop.

    Returns
    -------
    str
    """
    if isinstance(band, (int, float)):
        return f"{float(band):g}"
    return "[" + ", ".join(f"{float(b):g}" for b in band) + "]"


def grouped(unit: str) -> str:
    """``unit`` parenthesised unless it is letters and digits only: what a power or a
    division may bind to whole (``(N m)^2``, ``1/(m/s)``).

    Parameters
    ----------
    unit : str
        A unit; empty when not stated.

    Returns
    -------
    str
    """
    return f"({unit})" if unit and not unit.isalnum() else unit


def unit_of(unit: str, per_s: int = 0, power: int = 1) -> str:
    """The unit of ``unit^power / s^per_s``: ``rad``, ``rad/s``, ``rad/s^2``, ``rad^2/s^3``.

    Parameters
    ----------
    unit : str
        Unit of the output ``q_i``; empty when not stated.
    per_s : int
        Power of the second in the denominator: 0 for ``q_i`` (and e), 1 for ``q_i'``, 2 for
        ``q_i''`` and the control u_i of (1), 3 for u's total variation per second, and 3
        with ``power=2`` for the control energy ``int u^2 dt``; negative for a product with
        seconds (-1: ``rad s``, an integral of e over time).
    power : int
        Power of ``unit``; a unit of more than letters and digits is put in parentheses, and
        so is a quotient divided further (``(m/s)/s^2``).

    Returns
    -------
    str
        Empty when ``unit`` is.
    """
    if not unit:
        return ""
    # Parenthesised where the power or the division would bind to part of it: (N m)^2,
    # (m/s)/s^2 (not m/s/s^2).
    wrap = power != 1 or (per_s != 0 and "/" in unit) or (per_s < 0 and " " in unit)
    base = (grouped(unit) if wrap else unit) + ("" if power == 1 else f"^{power}")
    if per_s < 0:
        return base + (" s" if per_s == -1 else f" s^{-per_s}")
    return base + ("" if per_s == 0 else "/s" if per_s == 1 else f"/s^{per_s}")


def in_unit(label: str, unit: str, per_s: int = 0, *, power: int = 1,
            brackets: str = "[]") -> str:
    """``label [unit]`` (:func:`unit_of`), or ``label`` alone when no unit is stated.

    Parameters
    ----------
    label : str
        What is measured.
    unit : str
        Unit of the output; empty when not stated.
    per_s, power : int
        As in :func:`unit_of`.
    brackets : str
        The two characters around the unit.

    Returns
    -------
    str
    """
    u = unit_of(unit, per_s, power)
    return f"{label} {brackets[0]}{u}{brackets[1]}" if u else label


def loop_units(units, n_loops: int) -> list[str]:
    """One unit per loop: ``units`` as given (a plant's or a result's), or empty texts.

    Parameters
    ----------
    units : str, sequence of str or None
        One unit for every loop, one per loop, or nothing (not stated).
    n_loops : int
        Number of loops.

    Returns
    -------
    list of str
    """
    if isinstance(units, str):
        return [units] * n_loops
    units = list(units or ())
    return units if len(units) == n_loops else [""] * n_loops


def shared_unit(units: list[str]) -> str:
    """The unit every loop shares, for a row's name; ``""`` when the loops differ (or state none).

    Parameters
    ----------
    units : list of str
        One unit per loop (:func:`loop_units`).

    Returns
    -------
    str
    """
    return units[0] if len(set(units)) == 1 else ""
