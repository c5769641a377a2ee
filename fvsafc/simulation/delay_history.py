"""Delay history: the stored past of the state and its cubic Hermite interpolation.

The simulator keeps every state it computes on the integration grid ``t_j = t_start + j h``
(``t_start = -n_hist h`` covers the largest delay), together with the one-sided derivatives at
each node: ``dr[j]`` from the right and ``dl[j]`` from the left. They differ at control instants,
where the zero-order hold switches ``u``; on each interval the plant is smooth, so the cubic
Hermite interpolant of ``(x_j, dr_j, x_{j+1}, dl_{j+1})`` is fourth-order accurate and the delayed
state ``x(t - tau(t))`` costs one lookup. Nodes with ``t_j <= 0`` hold the history for t <= 0:
constant (the default, equal to the initial state) or user-given.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from fvsafc.common.errors import ParameterError

__all__ = ["hermite_into", "history_buffers"]


@njit(cache=True, inline="always")
def hermite_into(tq, t_start, h, xs, dr, dl, n_valid, out):
    """Cubic Hermite interpolation of the stored state at time ``tq``.

    Parameters
    ----------
    tq : float
        Query time; must lie in ``[t_start, t_start + (n_valid - 1) h]``.
    t_start, h : float
        Time of node 0 and the node spacing.
    xs, dr, dl : ndarray, shape (n_nodes, n_x)
        States and right/left derivatives at the nodes.
    n_valid : int
        Nodes ``0 .. n_valid - 1`` are filled (``dl`` of the last one is not needed).
    out : ndarray, shape (n_x,)
        Receives the interpolated state.

    Returns
    -------
    bool
        False if ``tq`` is outside the filled range (the delay is shorter than a step).
    """
    pos = (tq - t_start) / h
    k = int(math.floor(pos))
    theta = pos - k
    if k < 0:
        return False
    if k >= n_valid - 1:
        if k == n_valid - 1 and theta <= 1e-12:
            for j in range(out.shape[0]):
                out[j] = xs[k, j]
            return True
        return False
    t2 = theta * theta
    one = 1.0 - theta
    o2 = one * one
    h00 = (1.0 + 2.0 * theta) * o2
    h10 = theta * o2 * h
    h01 = t2 * (3.0 - 2.0 * theta)
    h11 = t2 * (theta - 1.0) * h
    for j in range(out.shape[0]):
        out[j] = h00 * xs[k, j] + h10 * dr[k, j] + h01 * xs[k + 1, j] + h11 * dl[k + 1, j]
    return True


def history_buffers(
    history: str | Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    h: float,
    n_hist: int,
    n_nodes: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Allocate node buffers and fill the history nodes ``t_j = (j - n_hist) h``, j <= n_hist.

    Parameters
    ----------
    history : "constant" or callable
        ``"constant"``: ``x(t) = x0`` for t <= 0. A callable maps an array of times (t <= 0) to
        states of shape (len(t), n_x), ending at ``x0`` (within 1e-9 relative); its
        derivative is taken by second-order differences.
    x0 : ndarray, shape (n_x,)
    h : float
        Node spacing.
    n_hist, n_nodes : int
        Number of history intervals and total nodes.

    Returns
    -------
    xs, dr, dl : ndarray, shape (n_nodes, n_x)
    x_init : ndarray, shape (n_x,)
        The state at t = 0 (``x0`` or ``history(0)``).

    Raises
    ------
    ParameterError
        For a ``history`` that is neither ``"constant"`` nor a callable, values that are not
        numbers of the shape (len(t), n_x) or not finite, or ``history(0) != x0``.
    """
    x0 = np.asarray(x0, dtype=float)
    n_x = x0.size
    xs = np.zeros((n_nodes, n_x))
    dr = np.zeros((n_nodes, n_x))
    dl = np.zeros((n_nodes, n_x))
    if isinstance(history, str):
        if history != "constant":
            raise ParameterError(f"history must be 'constant' or a callable, got {history!r}")
        xs[: n_hist + 1] = x0
        return xs, dr, dl, x0.copy()
    if not callable(history):
        raise ParameterError(f"history must be 'constant' or a callable, got "
                             f"{type(history).__name__} {history!r}")
    times = (np.arange(n_hist + 1) - n_hist) * h
    out = history(times)
    try:
        values = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"history(t) must return an array of numbers of shape (len(t), "
                             f"{n_x}), got {type(out).__name__}") from None
    if values.shape != (n_hist + 1, n_x):
        raise ParameterError(
            f"history(t) must return shape (len(t), {n_x}), got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ParameterError("history(t) returned non-finite values")
    if not np.allclose(values[-1], x0, rtol=1e-9, atol=1e-12):
        # The run starts from history(0): one that is not the plant's x0 would silently
        # replace the initial state the plant states (and its result would not show which).
        j = int(np.argmax(np.abs(values[-1] - x0)))
        raise ParameterError(f"history(0) must equal the plant's initial state x0 (the history "
                             f"ends where the run starts), got history(0)[{j}] = "
                             f"{values[-1, j]:.6g} against x0[{j}] = {x0[j]:.6g}")
    deriv = np.gradient(values, h, axis=0, edge_order=2) if n_hist >= 2 else np.zeros_like(values)
    xs[: n_hist + 1] = values
    dr[: n_hist + 1] = deriv
    dl[: n_hist + 1] = deriv
    return xs, dr, dl, values[-1].copy()
