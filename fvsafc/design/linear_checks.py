"""Linear views of the linear-SMC baseline on an example: delay-free loop, linearisation.

:func:`closed_loop_nlsys` writes the delay-free closed loop of the linear SMC (the plant with
``x(t - tau) := x(t)``, the disturbance as input) as a python-control :func:`control.nlsys`;
:func:`linearise_closed_loop` linearises it around the reference with :func:`control.linearize`
at frozen times, showing how far the plant moves the design poles ``-c`` and ``-K/Phi``.
:func:`delayed_coupling` measures the delayed-state gains of the plant along the reference, the
``(a, b)`` of the plant path of :func:`fvsafc.design.margins.delay_margin_check`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
import sympy as sp

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.control.registry import loop_gains, per_loop_gains
from fvsafc.examples.setup import example_setup
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym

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
    """``(c, K, Phi)`` per loop, checked by the registry entry of ``linear-smc``."""
    per_loop = per_loop_gains(gains, n_loops, "linear-smc")
    return [tuple(loop_gains("linear-smc", g)[k] for k in ("c", "K", "Phi")) for g in per_loop]


def _reference_functions(refs):
    out = []
    for ref in refs:
        exprs = (ref, sp.diff(ref, t_sym), sp.diff(ref, t_sym, 2))
        out.append(exact_lambdify(t_sym, exprs, "math"))
    return out


def closed_loop_nlsys(example: str, gains, *, plant: Plant | None = None
                      ) -> control.NonlinearIOSystem:
    """Delay-free closed loop of the linear SMC on ``example`` as a :func:`control.nlsys`.

    State: the plant state ``[q1, q1', q2, q2']``; inputs: the disturbances ``d_i`` (added to
    each loop's acceleration); outputs: the tracking errors ``e_i``. The plant's delayed states
    are replaced by the current ones (``tau = 0``) and ``d`` is the input, so the system is the
    model on which a linear analysis of the linear SMC loop is exact.

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example (its references).
    gains : mapping or sequence of mappings
        ``c, K, Phi`` for every loop or per loop.
    plant : Plant, optional
        The example's nominal plant by default (e.g. pass ``example2(spring_k=...)``).

    Returns
    -------
    control.NonlinearIOSystem
        Continuous time; states ``x1, x1dot, ...``, inputs ``d1, ...``, outputs ``e1, ...``.
    """
    setup = example_setup(example)
    plant = plant or setup.plant()
    n = plant.n_loops
    loop_gains = _linear_smc_gains(gains, n)
    acc = exact_lambdify((t_sym, state(n)), [_delay_free(plant, i) for i in range(n)],
                         "math")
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
        The frozen times (s).
    systems : tuple of control.StateSpace
        ``e`` from ``d`` at each frozen time (A: n_x x n_x).
    poles : ndarray (n_times, n_x), complex
        Eigenvalues of each system's A.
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
        """The linearisation as plain values (the systems left out).

        Returns
        -------
        dict
            Times, poles as ``[re, im]`` pairs, design poles and the largest real part.
        """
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

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example.
    gains : mapping or sequence of mappings
        ``c, K, Phi`` for every loop or per loop.
    times : sequence of float
        Frozen times (s).
    plant : Plant, optional
        Default the example's nominal plant.

    Returns
    -------
    Linearisation
        One system per frozen time.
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
    state) on ``times`` (default 0..10 s in steps of 10 ms). These are the ``a``, ``b`` of the
    plant path of :func:`fvsafc.design.margins.delay_margin_check`.

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example (its references).
    times : sequence of float, optional
        Evaluation times (s).
    plant : Plant, optional
        Default the example's nominal plant.

    Returns
    -------
    ndarray (n_loops, 2)
        Per loop, the largest ``|dg_i/dq_i(t - tau)|`` and ``|dg_i/dq_i'(t - tau)|``.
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
            fn = exact_lambdify((t_sym, xts), sp.diff(g_i, var), "numpy")
            vals = np.array([fn(tk, row) for tk, row in zip(times, ref_state)], dtype=float)
            out[i, j] = float(np.max(np.abs(np.broadcast_to(vals, times.shape))))
    return out
