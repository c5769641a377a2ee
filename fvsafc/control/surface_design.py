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

On a plant the error dynamics are not a bare double integrator. Linearising the lumped term
``F_i = f_i + g_i`` of plant (1) in the loop's own error (delay-free: ``x(t - tau) := x(t)``,
averaged along the reference, :func:`linearised_error_dynamics`) gives
``e'' ~ a e + b e' + v``, i.e. ``A = [[0, 1], [a, b]]``. The linear SMC inside its layer feeds back
``k = [c lam, c + lam]`` whatever the plant, so placing the poles of ``A - B k`` fixes
``c lam = k1`` and ``c + lam = k2``: the same mapping from ``k`` to ``(c, lam)`` as above, with the
poles of the linearised loop (not the double integrator's ``-c``, ``-lam``) at the placed values.
``a = b = 0`` is the double-integrator design. (With ``a, b != 0`` the row ``[c, 1]`` is no longer
an exact left eigenvector; the sliding motion on ``s = 0`` is still ``e' = -c e``.)

The tuning grids of :mod:`fvsafc.control.registry` place ``c`` this way for the boundary-layer
baselines (the paper's examples on the double integrator, other plants on their linearised
loops, :mod:`fvsafc.studies.tuning`); :mod:`fvsafc.design.margins` checks the resulting loops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import sympy as sp

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym

__all__ = ["SurfaceDesign", "surface_design", "design_surface", "lqr_weights_for",
           "error_dynamics_matrix", "linearised_error_dynamics"]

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
        Closed-loop poles of ``A - B k`` (``-c``, ``-lam`` on the double integrator, the
        placed poles on linearised error dynamics).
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


def error_dynamics_matrix(error_dynamics: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """``A = [[0, 1], [a, b]]`` of the linearised error dynamics ``e'' = a e + b e' + v``.

    Parameters
    ----------
    error_dynamics : (float, float)
        ``(a, b)``; ``(0, 0)`` is the double integrator.

    Returns
    -------
    ndarray (2, 2)
        The state matrix on ``x = [e, e']``.
    """
    a, b = (float(v) for v in error_dynamics)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ParameterError(f"error dynamics (a, b) must be finite, got ({a}, {b})")
    return np.array([[0.0, 1.0], [a, b]])


def _surface_from_gain(gain: np.ndarray, method: str, A: np.ndarray = A_DOUBLE_INTEGRATOR
                       ) -> SurfaceDesign:
    k1, k2 = (float(v) for v in np.ravel(gain))
    disc = k2 * k2 - 4.0 * k1
    if not (k1 > 0 and k2 > 0):
        raise ParameterError(f"state feedback [k1, k2] = [{k1:g}, {k2:g}] is not [c lam, c + lam] "
                             f"of a linear surface with c, lam > 0 (need k1 > 0, k2 > 0)")
    if disc < -1e-9 * k2 * k2:
        raise ParameterError(
            f"c and lam of [k1, k2] = [{k1:g}, {k2:g}] = [c lam, c + lam] are complex (k2^2 - "
            f"4 k1 = {disc:g} < 0): no real invariant line, so no surface s = e' + c e")
    root = math.sqrt(max(disc, 0.0))
    lam = 0.5 * (k2 + root)
    c = k1 / lam  # = (k2 - root) / 2 without the cancellation
    if A is A_DOUBLE_INTEGRATOR:
        poles = (-c, -lam)
    else:
        closed = np.linalg.eigvals(A - B_DOUBLE_INTEGRATOR @ np.array([[k1, k2]]))
        poles = tuple(float(p) for p in sorted(closed.real, reverse=True))
    return SurfaceDesign(c=c, lam=lam, gain=(k1, k2), poles=poles, method=method)


def surface_design(method: str = "place", *, poles: Sequence[float] = (-10.0, -500.0),
                   Q=None, R=1.0, error_dynamics: Sequence[float] | None = None
                   ) -> SurfaceDesign:
    """Design ``s = e' + c e`` on the error dynamics with python-control.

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
    error_dynamics : (float, float), optional
        ``(a, b)`` of the linearised error dynamics ``e'' = a e + b e' + v``
        (:func:`linearised_error_dynamics`); default the double integrator ``(0, 0)``.

    Returns
    -------
    SurfaceDesign
        ``c`` from the feedback row by the mapping in the module docstring.
    """
    A = A_DOUBLE_INTEGRATOR if error_dynamics is None else error_dynamics_matrix(error_dynamics)
    if method == "place":
        p = np.asarray(poles, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not np.all(p < 0):
            raise ParameterError(f"poles must be two finite negative reals, got {poles}")
        if p[0] == p[1]:
            # place() needs distinct poles; a double pole: p^2 + (k2 - b) p + (k1 - a) = (p + c)^2.
            gain = np.array([[p[0] ** 2 + A[1, 0], -2.0 * p[0] + A[1, 1]]])
        else:
            gain = control.place(A, B_DOUBLE_INTEGRATOR, p)
        return _surface_from_gain(gain, "place", A)
    if method == "lqr":
        if Q is None:
            raise ParameterError("method 'lqr' needs the state weight Q (2 x 2)")
        Q = np.asarray(Q, dtype=float)
        if Q.shape != (2, 2) or not np.all(np.isfinite(Q)):
            raise ParameterError(f"Q must be a finite 2 x 2 array, got shape {Q.shape}")
        if not (np.isfinite(R) and R > 0):
            raise ParameterError(f"R must be > 0, got {R}")
        gain, _, _ = control.lqr(A, B_DOUBLE_INTEGRATOR, Q, np.array([[R]]))
        return _surface_from_gain(gain, "lqr", A)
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


def linearised_error_dynamics(plant: Plant, references: Sequence[sp.Expr],
                              times: Sequence[float]) -> tuple[tuple[float, float], ...]:
    """``(a_i, b_i)`` per loop: the plant's own-loop Jacobian along the reference.

    For loop ``i`` of plant (1), ``F_i = f_i(x, t) + g_i(x, t)`` with the delayed state replaced by
    the current one (the delay-free approximation ``x(t - tau) := x(t)``) and the nominal
    coefficients; ``a_i = dF_i/dq_i``, ``b_i = dF_i/dq_i'``, each the mean over ``times`` at
    ``x = x_ref(t)`` (every loop on its reference ``[xd_j, xd_j']``). The error dynamics of the
    loop are then ``e_i'' ~ a_i e_i + b_i e_i' + v_i``; the other loops and ``d`` act on it as
    disturbances, as in the paper's decentralised design. Samples where a derivative is not
    finite (a kink on the reference) are left out of the mean.

    Parameters
    ----------
    plant : Plant
        Plant (1).
    references : sequence of sympy.Expr
        ``xd_i(t)`` per loop.
    times : sequence of float
        Times (s) along the reference.

    Returns
    -------
    tuple of (float, float)
        ``(a_i, b_i)`` per loop, for ``surface_design(error_dynamics=...)``.

    Raises
    ------
    ParameterError
        If the number of references is not the number of loops, or a derivative is not finite
        at any of ``times``.
    """
    n = plant.n_loops
    if len(references) != n:
        raise ParameterError(f"need one reference per loop ({n}), got {len(references)}")
    times = np.asarray(times, dtype=float)
    xs = state(n)
    coef = {sp.Symbol(k, real=True): v for k, v in plant.coefficients.items()}
    ref_state = []
    for ref in references:
        ref = sp.sympify(ref).xreplace({s: t_sym for s in sp.sympify(ref).free_symbols
                                        if s.name == "t"})
        fn = exact_lambdify(t_sym, (ref, sp.diff(ref, t_sym)), "numpy")
        ref_state += [np.broadcast_to(np.asarray(v, dtype=float), times.shape)
                      for v in fn(times)]
    out = []
    for i in range(n):
        f_i, g_i, _ = plant.lumped(i)
        lumped = (f_i + g_i.xreplace(dict(zip(delayed(n), xs)))).xreplace(coef)
        row = []
        for var in (xs[2 * i], xs[2 * i + 1]):
            fn = exact_lambdify((t_sym, xs), sp.diff(lumped, var), "numpy")
            with np.errstate(all="ignore"):
                vals = np.broadcast_to(np.asarray(fn(times, ref_state), dtype=float),
                                       times.shape)
            finite = vals[np.isfinite(vals)]
            if finite.size == 0:
                raise ParameterError(f"dF_{i + 1}/d{var.name} of the plant is not finite along "
                                     f"the reference")
            row.append(float(finite.mean()))
        out.append((row[0], row[1]))
    return tuple(out)
