"""Design of the linear sliding surface ``s = e' + c e`` of the baselines (python-control).

The slope ``c`` is designed on the error double integrator ``x = [e, e']``, ``x' = A x + B v``,
``A = [[0, 1], [0, 0]]``, ``B = [[0], [1]]`` (``v = e''``, what the controller commands once the
feed-forward ``xd''`` and the estimates are in). :func:`surface_design` computes a state-feedback
row ``k = [k1, k2]`` with :func:`control.place` or :func:`control.lqr`; the closed loop
``A - B k`` has the characteristic polynomial ``p^2 + k2 p + k1 = (p + c)(p + lam)`` and, for real
poles ``0 < c <= lam``, the row ``w = [c, 1]`` is the left eigenvector of the fast pole:
``w (A - B k) = -lam w``. So along the closed loop ``s = w x = e' + c e`` obeys ``s' = -lam s``
(the reaching motion, fast) and on ``s = 0`` the motion is ``e' = -c e`` (the sliding motion,
slow): ``c`` is the slow pole, ``c = (k2 - sqrt(k2^2 - 4 k1)) / 2 = k1 / lam``. Conversely the
linear SMC inside its layer, ``u = xd'' - c e' - (K/Phi) s``, is the state feedback
``k = [c K/Phi, c + K/Phi]``: the layer gain is the fast pole, ``K/Phi = lam``. Complex poles give
no real invariant line and are refused. Every real pole pair is LQR-optimal for the diagonal
weight ``Q = diag((c lam)^2, c^2 + lam^2)``, ``R = 1`` (:func:`lqr_weights_for`).

The tuning grids of :mod:`fvsafc.control.registry` place ``c`` this way for the boundary-layer
baselines; :mod:`fvsafc.design.margins` checks the resulting loops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from fvsafc.common.errors import ParameterError

__all__ = ["SurfaceDesign", "surface_design", "design_surface", "lqr_weights_for"]

#: Error double integrator x = [e, e'], x' = A x + B v.
A_DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])
B_DOUBLE_INTEGRATOR = np.array([[0.0], [1.0]])


@dataclass(frozen=True)
class SurfaceDesign:
    """A linear sliding surface ``s = e' + c e`` from a state-feedback design.

    Attributes
    ----------
    c : float
        Slope of the surface; the sliding motion is ``e' = -c e`` (slow pole).
    lam : float
        Fast pole: ``s' = -lam s`` under the state feedback; the boundary-layer gain ``K/Phi``
        of the linear SMC that reproduces the design inside its layer.
    gain : tuple of float
        State-feedback row ``[k1, k2]`` of ``v = -k1 e - k2 e'``.
    poles : tuple of float
        Closed-loop poles of ``A - B k`` (``-c``, ``-lam``).
    method : str
        ``"place"`` or ``"lqr"``.
    """

    c: float
    lam: float
    gain: tuple[float, float]
    poles: tuple[float, float]
    method: str

    def boundary_layer(self, K: float) -> float:
        """Layer width that makes the linear SMC equal the design inside its layer.

        Parameters
        ----------
        K : float
            Robust gain of the linear SMC, > 0.

        Returns
        -------
        float
            ``Phi = K / lam``.
        """
        if not K > 0:
            raise ParameterError(f"K must be > 0, got {K}")
        return float(K) / self.lam


def _surface_from_gain(gain: np.ndarray, method: str) -> SurfaceDesign:
    k1, k2 = (float(v) for v in np.ravel(gain))
    disc = k2 * k2 - 4.0 * k1
    if not (k1 > 0 and k2 > 0):
        raise ParameterError(f"state feedback [k1, k2] = [{k1:g}, {k2:g}] does not stabilise the "
                             f"double integrator (need k1 > 0, k2 > 0)")
    if disc < -1e-9 * k2 * k2:
        raise ParameterError(
            f"closed-loop poles of [k1, k2] = [{k1:g}, {k2:g}] are complex (k2^2 - 4 k1 = "
            f"{disc:g} < 0): no real invariant line, so no surface s = e' + c e")
    root = math.sqrt(max(disc, 0.0))
    lam = 0.5 * (k2 + root)
    c = k1 / lam  # = (k2 - root) / 2 without the cancellation
    return SurfaceDesign(c=c, lam=lam, gain=(k1, k2), poles=(-c, -lam), method=method)


def surface_design(method: str = "place", *, poles: Sequence[float] = (-10.0, -500.0),
                   Q=None, R=1.0) -> SurfaceDesign:
    """Design ``s = e' + c e`` on the error double integrator with python-control.

    Parameters
    ----------
    method : {"place", "lqr"}
        ``"place"``: :func:`control.place` with the two real closed-loop ``poles``;
        ``"lqr"``: :func:`control.lqr` with state weight ``Q`` (2 x 2) and input weight ``R``.
    poles : sequence of two negative floats
        For ``"place"``; the slower one becomes ``-c``, the faster ``-lam``.
    Q : array_like (2, 2)
        For ``"lqr"``; weight of ``[e, e']``. Required.
    R : float
        For ``"lqr"``; weight of ``v = e''``.

    Returns
    -------
    SurfaceDesign
        ``c`` from the feedback row by the mapping in the module docstring.
    """
    if method == "place":
        p = np.asarray(poles, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not np.all(p < 0):
            raise ParameterError(f"poles must be two finite negative reals, got {poles}")
        if p[0] == p[1]:
            # place() needs distinct poles; a double pole is (p + c)^2: k = [c^2, 2c].
            gain = np.array([[p[0] ** 2, -2.0 * p[0]]])
        else:
            gain = control.place(A_DOUBLE_INTEGRATOR, B_DOUBLE_INTEGRATOR, p)
        return _surface_from_gain(gain, "place")
    if method == "lqr":
        if Q is None:
            raise ParameterError("method 'lqr' needs the state weight Q (2 x 2)")
        Q = np.asarray(Q, dtype=float)
        if Q.shape != (2, 2) or not np.all(np.isfinite(Q)):
            raise ParameterError(f"Q must be a finite 2 x 2 array, got shape {Q.shape}")
        if not (np.isfinite(R) and R > 0):
            raise ParameterError(f"R must be > 0, got {R}")
        gain, _, _ = control.lqr(A_DOUBLE_INTEGRATOR, B_DOUBLE_INTEGRATOR, Q, np.array([[R]]))
        return _surface_from_gain(gain, "lqr")
    raise ParameterError(f"method must be 'place' or 'lqr', got {method!r}")


def design_surface(method: str = "place", **kw) -> float:
    """Slope of ``s = e' + c e`` designed by :func:`surface_design`.

    Parameters
    ----------
    method : {"place", "lqr"}
        As :func:`surface_design`.
    **kw
        ``poles``, ``Q``, ``R`` as :func:`surface_design` takes them.

    Returns
    -------
    float
        ``c``.
    """
    return surface_design(method, **kw).c


def lqr_weights_for(c: float, lam: float) -> tuple[np.ndarray, float]:
    """``(Q, R)`` whose LQR closed loop has the poles ``-c``, ``-lam`` on the double integrator.

    For ``Q = diag(q1, q2)``, ``R = 1`` the Riccati equation gives ``k1 = sqrt(q1)``,
    ``k2 = sqrt(q2 + 2 sqrt(q1))``; matching ``k = [c lam, c + lam]`` gives
    ``q1 = (c lam)^2``, ``q2 = c^2 + lam^2``.

    Parameters
    ----------
    c, lam : float
        Slow and fast pole magnitudes, both > 0.

    Returns
    -------
    Q : ndarray (2, 2)
        Diagonal state weight.
    R : float
        Input weight, 1.
    """
    if not (c > 0 and lam > 0):
        raise ParameterError(f"c and lam must be > 0, got c = {c}, lam = {lam}")
    return np.diag([(c * lam) ** 2, c * c + lam * lam]), 1.0
