"""jitcdde peer of the compiled loop: the plant (1) as a compiled DDE, the controller sampled.

The same sampled-data closed loop as the simulator (control held over each period, not its
continuous counterpart). The plant's f, g, d and tau(t) go to jitcdde as they are (the plant's
sympy expressions, delayed symbols as ``y(j, t - tau_i(t))``) with the held controls as control
parameters. At every control instant the project's numpy controller
(:class:`fvsafc.simulation.reference_sim.ReferenceLoop`) computes the controls from the state and
from jitcdde's own Hermite history (the delayed states); then, as jitcdde's documentation asks
after a parameter change, a zero-amplitude backward ``jump`` (what ``adjust_diff`` does, without
its copy of the past) restarts the derivative, and ``integrate_blindly`` takes :data:`SUBSTEPS`
fixed steps to the next instant (the adaptive ``integrate`` would let the control switch at the
integrator's own step times, not at the samples).

The history read copies jitcdde's whole stored past (up to the largest delay) through its only
public accessor, ``get_state``; it is needed once t - tau(t) > 0, so the time per step is flat
before the delay has passed and grows after it. The benchmark measures a short horizon and
scales it per step, which understates a full run.
"""

from __future__ import annotations

import contextlib
import logging
import time
import warnings

import numpy as np
import sympy as sp

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.model.plant import delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.reference_sim import ReferenceLoop

__all__ = ["run_jitcdde", "SUBSTEPS"]

#: Fixed integration steps per control period (Bogacki-Shampine, jitcdde's method).
SUBSTEPS = 10


class _JitcddeHistory:
    """The delayed-state lookup of :class:`ReferenceLoop` served from jitcdde's past.

    ``get_state`` copies jitcdde's whole stored past into a spline, so it is called only when a
    lookup of the step needs it (a query after t = 0), once per step: before the delay has
    passed, every query is on the constant past and nothing is copied.
    """

    def __init__(self, x0: np.ndarray):
        self.x0 = x0
        self.dde = None
        self.spline = None

    def new_step(self, dde) -> None:
        """The integrator of the step; its past is copied at the step's first query after 0."""
        self.dde, self.spline = dde, None

    def lookup(self, tq: float) -> np.ndarray:
        """State at ``tq``: the constant history before 0, jitcdde's Hermite spline after.

        Parameters
        ----------
        tq : float
            Query time.

        Returns
        -------
        ndarray (n_x,)
        """
        if tq <= 0.0 or self.dde is None:
            return self.x0.copy()
        if self.spline is None:
            self.spline = self.dde.get_state()
        return np.asarray(self.spline.get_state(tq), dtype=float).ravel()


@contextlib.contextmanager
def _root_logging_kept():
    """Undo what the C build does to the root logger on the way out.

    setuptools, which jitcdde compiles with, configures the root logger for its own use: level
    DEBUG and a handler printing to stdout. Left in place, every library's INFO messages reach
    stdout afterwards (the sweep benchmark's dask cluster printed 33 lines of its start-up
    and shutdown into the figures).
    """
    root = logging.getLogger()
    level, handlers = root.level, list(root.handlers)
    try:
        yield
    finally:
        root.setLevel(level)
        for handler in list(root.handlers):
            if handler not in handlers:
                root.removeHandler(handler)


def run_jitcdde(plant, controllers, t_final: float, *, dt: float = 1e-3, seed: int = 0) -> dict:
    """Run the sampled-data closed loop with jitcdde over ``t_final``; time the loop.

    Parameters
    ----------
    plant : Plant
        The plant, with the coefficients of its first control period (the nominal scenario).
    controllers : sequence of LoopController
        One per loop.
    t_final : float
        Horizon (s).
    dt : float, optional
        Control period (s); 1 ms by default.
    seed : int, optional
        Seed of the initial weights, as in ``simulate``; 0 by default.

    Returns
    -------
    dict
        ``seconds`` (the time loop), ``build_s`` (code generation and C compilation),
        ``steps``, ``e`` (steps, n_loops) and ``note``.
    """
    import jitcdde

    n = plant.n_loops
    loop = ReferenceLoop(plant, controllers, t_final, dt=dt, seed=seed)
    coefficients, _ = loop.scenario(0)
    values = dict(zip(plant.coefficient_symbols, coefficients))
    xs, xts = state(n), delayed(n)
    u_hold = [sp.Symbol(f"u_hold_{i}") for i in range(n)]
    current = {x: jitcdde.y(j) for j, x in enumerate(xs)}
    rhs = []
    for i in range(n):
        f_i, g_i, d_i = plant.lumped(i)
        tau = plant.delay(i).subs(t_sym, jitcdde.t)
        lagged = {x: jitcdde.y(j, jitcdde.t - tau) for j, x in enumerate(xts)}
        acc = (f_i.xreplace(current) + g_i.xreplace(lagged)
               + d_i.subs(t_sym, jitcdde.t)).xreplace(values)
        rhs += [jitcdde.y(2 * i + 1), acc + u_hold[i]]
    grid = np.linspace(0.0, t_final, 201)
    taus = [exact_lambdify(t_sym, plant.delay(i), "numpy") for i in range(n)]
    max_delay = max(float(np.max(np.broadcast_to(tau(grid), grid.shape))) for tau in taus) + dt
    start = time.perf_counter()
    dde = jitcdde.jitcdde(rhs, control_pars=u_hold, max_delay=max_delay, verbose=False)
    with warnings.catch_warnings(), _root_logging_kept():
        # The C build's setuptools chatter is not the benchmark's business.
        warnings.simplefilter("ignore")
        dde.compile_C(verbose=False)
    build = time.perf_counter() - start
    # integrate_blindly takes fixed steps: no tolerance applies, only the step dt / SUBSTEPS.
    dde.set_integration_parameters(first_step=dt / SUBSTEPS, max_step=dt)
    x = np.array(plant.x0, dtype=float)
    dde.constant_past(x, time=0.0)
    st = loop.initial_state()
    st.history = _JitcddeHistory(x.copy())
    e = np.zeros((loop.n_steps, n))
    start = time.perf_counter()
    for k in range(loop.n_steps):
        if k > 0:
            st.history.new_step(dde)
        st.k, st.x = k, x
        ctl = loop.control(st)
        for i, out in enumerate(ctl.loops):
            e[k, i] = out.e
            if out.v is not None:
                st.v[i] = out.v
            st.z[i] = out.z
        dde.set_parameters(*ctl.u)
        # adjust_diff() is this zero-amplitude backward jump, after a get_state() (a copy of
        # the whole past) that only reads the last step's length, known here.
        dde.jump(0.0, k * dt, 1e-4 * (dt / SUBSTEPS), forward=False)
        x = np.array(dde.integrate_blindly((k + 1) * dt, step=dt / SUBSTEPS), dtype=float)
        st.u_prev = ctl.u.copy()
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "build_s": build, "steps": loop.n_steps, "e": e,
            "note": (f"jitcdde: sampled-data loop (control held, a zero-amplitude backward "
                     f"jump at every sample, {SUBSTEPS} fixed Bogacki-Shampine steps per "
                     f"period), measured over {t_final:g} s; once t passes the delay every "
                     "step copies jitcdde's stored past for its delayed lookups, so the scaled "
                     "time of a short horizon is a lower bound")}
