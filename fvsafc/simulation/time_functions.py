"""Functions of time from sympy expressions (delays, disturbances, references), on grids.

Delays tau_i(t), deterministic disturbances d_i(t) and references xd(t) depend on time only, so
the simulator tabulates them (exact values at the half-step times, no interpolation); these
helpers lambdify them once (cached) and evaluate them on a grid.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.model.plant import t as t_sym

__all__ = ["time_function", "on_grid"]


@lru_cache(maxsize=256)
def time_function(expr: sp.Expr):
    """numpy function of t for a sympy expression (cached: lambdify costs milliseconds).

    Parameters
    ----------
    expr : sympy.Expr
        An expression of the time symbol ``t`` only.

    Returns
    -------
    callable
        ``f(t)`` on numpy arrays.
    """
    # Its Floats with every digit: a drawn parameter runs as the double the store records.
    return exact_lambdify(t_sym, expr, "numpy")


def on_grid(fn, grid: np.ndarray) -> np.ndarray:
    """``fn`` on ``grid`` as a float array of the grid's shape (a constant is broadcast).

    Parameters
    ----------
    fn : callable
        A function of time from :func:`time_function`.
    grid : ndarray
        Times.

    Returns
    -------
    ndarray
        ``fn(grid)``, shape ``grid.shape``; NaN where it is not a real float (out of range, a
        negative square root ...), which every caller refuses by name as not finite.
    """
    with np.errstate(all="ignore"):
        try:
            values = np.asarray(fn(grid), dtype=float)
        except (OverflowError, ZeroDivisionError, ValueError, TypeError):
            # A constant beyond float range (1e308**2 printed as an integer) fails as a whole.
            return np.full(grid.shape, np.nan)
    return np.broadcast_to(values, grid.shape)
