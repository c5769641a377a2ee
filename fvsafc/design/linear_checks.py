"""Baselines and ablations of the comparison, their surface design and linear analysis.

Every controller of the comparison is selectable by name (:data:`CONTROLLERS`) and built for an
example, one :class:`~fvsafc.control.controller.LoopController` per loop, by :func:`controllers_for`:

==========================  ===================================================================
``fvsafc``                  the paper's controller (15) with the paper's gains
``fvsafc-tuned``            (15) with k1, k2, sigma1, sigma2 chosen by :mod:`fvsafc.studies.tuning`
``linear-smc``              ``s = e' + c e``, ``u = xd'' - c e' - K sat(s/Phi)``, no model
``linear-smc-sgn``          the same with ``K sgn(s)`` (the chattering reference)
``gd-fuzzy``                ref. [19] style: linear surface, fuzzy ``f_hat``, ``g_hat`` on the
                            example's basis, gradient law ``v' = gamma s Phi``, ``K sat(s/Phi)``
``fvsafc-gd``               ablation: (15) with the gradient law in place of (14)
``fvsafc-linear-reach``     ablation: (15) with the linear reaching law ``k s``
==========================  ===================================================================

Surface design (python-control)
-------------------------------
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

Linear checks (python-control)
------------------------------
:func:`linearise_closed_loop` linearises the delay-free linear-SMC loop (the plant with
``x(t - tau) := x(t)``) around the reference with :func:`control.linearize` of a
:func:`control.nlsys` at frozen times. :func:`delay_margin_check` gives gain and phase margins of
the boundary-layer loop with and without a Pade-approximated delay (see its docstring for what
loop is checked).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import sympy as sp

from fvsafc.model.plant import Plant, delayed, state, t as t_sym
from fvsafc.control.registry import _take, per_loop_gains
from fvsafc.examples.setup import example_setup

__all__ = ["closed_loop_nlsys", "Linearisation", "linearise_closed_loop", "delayed_coupling"]


# ----------------------------------------------------------------------------- linearisation
def _delay_free(plant: Plant, i: int) -> sp.Expr:
    """f_i + g_i with the delayed state replaced by the current one, coefficients substituted."""
    f_i, g_i, _ = plant.lumped(i)
    n = plant.n_loops
    expr = f_i + g_i.xreplace(dict(zip(delayed(n), state(n))))
    coef = {sp.Symbol(k, real=True): v for k, v in plant.coefficients.items()}
    return expr.xreplace(coef)


def _linear_smc_gains(gains, n_loops: int) -> list[tuple[float, float, float]]:
    per_loop = per_loop_gains(gains, n_loops, "linear-smc")
    return [tuple(_take(g, ("c", "K", "Phi"), (), "linear-smc")[k] for k in ("c", "K", "Phi"))
            for g in per_loop]


def _reference_functions(refs):
    out = []
    for ref in refs:
        exprs = (ref, sp.diff(ref, t_sym), sp.diff(ref, t_sym, 2))
        out.append(sp.lambdify(t_sym, exprs, "math"))
    return out


def closed_loop_nlsys(example: str, gains, *, plant: Plant | None = None) -> control.NonlinearIOSystem:
    """Delay-free closed loop of the linear SMC on ``example`` as a :func:`control.nlsys`.

    State: the plant state ``[q1, q1', q2, q2']``; inputs: the disturbances ``d_i`` (added to
    each loop's acceleration); outputs: the tracking errors ``e_i``. The plant's delayed states
    are replaced by the current ones (``tau = 0``) and ``d`` is the input, so the system is the
    model on which a linear analysis of the linear SMC loop is exact.

    Parameters
    ----------
    example : {"example1", "example2"}
    gains : mapping or sequence of mappings with ``c, K, Phi``
    plant : Plant, optional
        The example's nominal plant by default (e.g. pass ``example2(spring_k=...)``).
    """
    setup = example_setup(example)
    plant = plant or setup.plant()
    n = plant.n_loops
    loop_gains = _linear_smc_gains(gains, n)
    acc = sp.lambdify((t_sym, state(n)), [_delay_free(plant, i) for i in range(n)], "math")
    refs = _reference_functions(setup.references)

    def updfcn(t, x, u, params):
        a = acc(t, x)
        dx = np.empty(2 * n)
        for i, (c, K, Phi) in enumerate(loop_gains):
            xd, xdd1, xdd2 = refs[i](t)
            e, ed = x[2 * i] - xd, x[2 * i + 1] - xdd1
            s = ed + c * e
            ui = xdd2 - c * ed - K * min(1.0, max(-1.0, s / Phi))
            dx[2 * i] = x[2 * i + 1]
            dx[2 * i + 1] = a[i] + ui + u[i]
        return dx

    def outfcn(t, x, u, params):
        return np.array([x[2 * i] - refs[i](t)[0] for i in range(n)])

    names = [str(s) for s in state(n)]
    return control.nlsys(updfcn, outfcn, states=names, inputs=[f"d{i + 1}" for i in range(n)],
                         outputs=[f"e{i + 1}" for i in range(n)],
                         name=f"{plant.name}-linear-smc-delay-free")


@dataclass(frozen=True)
class Linearisation:
    """Frozen-time linearisations of the delay-free linear-SMC loop around the reference.

    Attributes
    ----------
    times : ndarray (n_times,)
    systems : tuple of control.StateSpace
        ``e`` from ``d`` at each frozen time (A: n_x x n_x).
    poles : ndarray (n_times, n_x), complex
    design_poles : ndarray (n_loops, 2)
        ``(-c, -K/Phi)`` per loop: the poles on the bare double integrator.
    max_real_part : float
        Largest real part over all frozen times (< 0: every frozen loop is stable).
    """

    times: np.ndarray
    systems: tuple
    poles: np.ndarray
    design_poles: np.ndarray
    max_real_part: float

    def as_dict(self) -> dict:
        return {"times": self.times.tolist(),
                "poles": [[[p.real, p.imag] for p in row] for row in self.poles],
                "design_poles": self.design_poles.tolist(), "max_real_part": self.max_real_part}


def linearise_closed_loop(example: str, gains, *, times: Sequence[float] = tuple(range(11)),
                          plant: Plant | None = None) -> Linearisation:
    """:func:`control.linearize` of :func:`closed_loop_nlsys` at ``x = x_ref(t)``, ``d = 0``.

    At each frozen time the operating point is the reference state ``[xd_i(t), xd_i'(t)]``
    (``e = e' = s = 0``: inside every boundary layer, where the loop is smooth). The reference
    is not an equilibrium (the plant's ``f + g`` acts there as a forcing term); the Jacobian is
    the frozen-time error dynamics ``[[0, 1], [-k1 + df/dq, -k2 + df/dq']]`` per loop plus the
    couplings, so its poles show how far the plant moves the design poles ``-c``, ``-K/Phi``.
    Frozen-time stability is a heuristic for a time-varying loop, not a proof.
    """
    setup = example_setup(example)
    plant = plant or setup.plant()
    sys = closed_loop_nlsys(example, gains, plant=plant)
    refs = _reference_functions(setup.references)
    times = np.asarray(times, dtype=float)
    systems, poles = [], []
    for tk in times:
        xeq = np.concatenate([refs[i](tk)[:2] for i in range(plant.n_loops)])
        lin = control.linearize(sys, xeq, np.zeros(plant.n_loops), t=float(tk))
        systems.append(lin)
        poles.append(np.linalg.eigvals(lin.A))
    design = np.array([(-c, -K / Phi) for c, K, Phi in _linear_smc_gains(gains, plant.n_loops)])
    poles = np.array(poles)
    return Linearisation(times, tuple(systems), poles, design, float(poles.real.max()))


def delayed_coupling(example: str, *, times: Sequence[float] | None = None,
                     plant: Plant | None = None) -> np.ndarray:
    """Largest own-loop delayed-state gains ``(|dg_i/dq_i(t-tau)|, |dg_i/dq_i'(t-tau)|)``.

    Evaluated along the reference (``q = xd``, ``q' = xd'`` for the current and the delayed
    state) on ``times`` (default 0..10 s in steps of 10 ms); shape (n_loops, 2). These are the
    ``a``, ``b`` of the plant path of :func:`delay_margin_check`.
    """
    setup = example_setup(example)
    plant = plant or setup.plant()
    n = plant.n_loops
    times = np.arange(0.0, 10.0 + 1e-9, 0.01) if times is None else np.asarray(times, float)
    xts = delayed(n)
    coef = {sp.Symbol(k, real=True): v for k, v in plant.coefficients.items()}
    refs = _reference_functions(setup.references)
    ref_state = np.array([[v for i in range(n) for v in refs[i](tk)[:2]] for tk in times])
    out = np.zeros((n, 2))
    for i in range(n):
        g_i = plant.lumped(i)[1].xreplace(coef)
        for j, var in enumerate((xts[2 * i], xts[2 * i + 1])):
            fn = sp.lambdify((t_sym, xts), sp.diff(g_i, var), "numpy")
            vals = np.array([fn(tk, row) for tk, row in zip(times, ref_state)], dtype=float)
            out[i, j] = float(np.max(np.abs(np.broadcast_to(vals, times.shape))))
    return out
