"""Reference simulator: the sampled-data loop of :mod:`fvsafc.simulation.simulator` in plain Python.

The compiled loop (:mod:`fvsafc.simulation.loop_template`) is fast and hard to read; this module
states the same algorithm slowly and plainly, as the oracle it is tested against:

- every control period ``dt`` each loop's controller reads the state at ``t_k = k dt`` (and the
  delayed state for its g-estimator), evaluates its surface and control law, holds ``u`` for the
  period (zero-order hold) and takes one explicit-Euler step of its adaptive law;
- the plant (1) is integrated by classical RK4 with ``substeps`` steps of ``h = dt / substeps``;
- the state at each node ``t_j = (j - n_hist) h`` is stored with its right and left derivatives
  (they differ at control instants, where ``u`` switches); a delayed state ``x(t - tau(t))`` is
  the cubic Hermite interpolant of the interval holding ``t - tau(t)``
  (:mod:`fvsafc.simulation.delay_history`).

Nothing is retyped: the plant's f, g, d and tau come from
:meth:`fvsafc.model.plant.Plant.lumped` and :meth:`~fvsafc.model.plant.Plant.delay`, the surfaces
and laws from :func:`fvsafc.derive.symbolic.derive_control_law`, the rate of (14) from
:func:`fvsafc.derive.symbolic.adaptive_law_rate`, all through :func:`sympy.lambdify`; the basis
is :meth:`fvsafc.control.fuzzy_basis.FuzzyBasis.evaluate` (numpy), not the numba kernel. Seeds,
scenario tables and the history grid are those of :func:`fvsafc.simulation.simulator.simulate`
(:mod:`fvsafc.simulation.setup`), so the same seed gives the same run.

The pieces are reusable: :class:`ReferenceController` is one loop's controller,
:class:`ReferenceLoop` the closed loop with :meth:`~ReferenceLoop.control` (outputs at ``t_k``,
no side effects) and :meth:`~ReferenceLoop.advance` (one control period), and :func:`rk4_step`
the integrator. :mod:`fvsafc.design.interop` builds its python-control systems from them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.checks import sequence
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.delay_history import history_buffers
from fvsafc.simulation.delay_tables import time_tables
from fvsafc.simulation.reference_controller import ControlOutput, LawValues, ReferenceController
from fvsafc.simulation.result import DelayTooShort, SimulationDiverged
from fvsafc.simulation.setup import (
    checked_weights,
    control_grid,
    loop_arrays,
    random_streams,
    scenario_tables,
)

__all__ = ["reference_simulate", "ReferenceLoop", "ReferenceController", "ControlOutput",
           "LawValues", "LoopState", "LoopControl", "NodeHistory", "rk4_step"]

#: A query this close (in units of h) past the newest node reads that node: the last stage of an
#: RK4 step asks for ``t0 + h - tau`` with ``tau = h`` exactly, up to rounding.
NODE_SNAP = 1e-12


# ----------------------------------------------------------------------------- integrator
def rk4_step(x: np.ndarray, h: float, k1: np.ndarray, rhs_mid: Callable[[np.ndarray], np.ndarray],
             rhs_end: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """One classical RK4 step of ``x' = F(t, x)`` from ``t0`` to ``t0 + h``.

    Parameters
    ----------
    x : ndarray (n_x,)
        State at ``t0``.
    h : float
        Step.
    k1 : ndarray (n_x,)
        ``F(t0, x)``; the simulator stores it as the node's right derivative.
    rhs_mid, rhs_end : callable, ndarray (n_x,) -> ndarray (n_x,)
        ``F(t0 + h/2, .)`` and ``F(t0 + h, .)`` (the input is held over the step).

    Returns
    -------
    ndarray (n_x,)
        State at ``t0 + h``.
    """
    k2 = rhs_mid(x + 0.5 * h * k1)
    k3 = rhs_mid(x + 0.5 * h * k2)
    k4 = rhs_end(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _with_coefficients(fn: Callable, n_coef: int) -> Callable:
    """``fn(t, x, p)`` called with the first ``n_coef`` entries of ``p``.

    Python's ``math`` raises where the compiled plant (numpy's error model) gives NaN or inf:
    ``sqrt`` or ``log`` of a negative state combination, ``exp`` overflowing. Those return NaN
    (inf for an overflow), so that the run stops as the compiled one does, naming the f_i or
    g_i, instead of raising "math domain error" from inside the step.
    """
    def call(tq, x, p):
        try:
            return fn(tq, x, list(p[:n_coef]))
        except OverflowError:
            return math.inf
        except (ValueError, ZeroDivisionError):
            return math.nan

    return call


# ----------------------------------------------------------------------------- history
@dataclass
class NodeHistory:
    """Stored states and one-sided derivatives on the node grid ``t_j = (j - n_hist) h``.

    Row ``r`` of the arrays holds global node ``first + r``, so the same object serves the full
    run (``first = 0``) and a sliding window of the recent past (:mod:`fvsafc.design.interop`).

    Attributes
    ----------
    xs, dr, dl : ndarray (n_rows, n_x)
        State, right derivative and left derivative at the nodes.
    first : int
        Global index of row 0.
    n_valid : int
        Global nodes ``0 .. n_valid - 1`` are filled (``dl`` of the newest is not read).
    n_hist : int
        Node ``n_hist`` is ``t = 0``.
    h : float
        Node spacing.
    """

    xs: np.ndarray
    dr: np.ndarray
    dl: np.ndarray
    first: int
    n_valid: int
    n_hist: int
    h: float

    def row(self, node: int) -> int:
        """Row of global node ``node``.

        Parameters
        ----------
        node : int
            Global node index.

        Returns
        -------
        int

        Raises
        ------
        DelayTooShort
            If the node is not stored.
        """
        r = node - self.first
        if not 0 <= r < self.xs.shape[0]:
            raise DelayTooShort(f"node {node} is outside the stored rows "
                                f"{self.first}..{self.first + self.xs.shape[0] - 1}")
        return r

    def lookup(self, tq: float) -> np.ndarray:
        """State at ``tq`` by cubic Hermite interpolation of its interval.

        Parameters
        ----------
        tq : float
            Query time, within the stored nodes.

        Returns
        -------
        ndarray (n_x,)
        """
        pos = (tq + self.n_hist * self.h) / self.h
        k = math.floor(pos)
        theta = pos - k
        if k >= self.n_valid - 1:
            if k == self.n_valid - 1 and theta <= NODE_SNAP:
                return self.xs[self.row(k)].copy()
            raise DelayTooShort(f"delayed query t = {tq:.6g} s is past the newest stored node")
        if k < self.first:
            raise DelayTooShort(f"delayed query t = {tq:.6g} s is before the stored history")
        r = self.row(k)
        t2 = theta * theta
        o2 = (1.0 - theta) * (1.0 - theta)
        h00 = (1.0 + 2.0 * theta) * o2
        h10 = theta * o2 * self.h
        h01 = t2 * (3.0 - 2.0 * theta)
        h11 = t2 * (theta - 1.0) * self.h
        return h00 * self.xs[r] + h10 * self.dr[r] + h01 * self.xs[r + 1] + h11 * self.dl[r + 1]

    def append(self, x: np.ndarray, derivative: np.ndarray) -> None:
        """Store the next node with equal left and right derivative (u unchanged).

        Parameters
        ----------
        x : ndarray (n_x,)
            State at the node.
        derivative : ndarray (n_x,)
            Its derivative.

        Returns
        -------
        None
        """
        r = self.row(self.n_valid)
        self.xs[r] = x
        self.dl[r] = derivative
        self.dr[r] = derivative
        self.n_valid += 1


# ----------------------------------------------------------------------------- closed loop
@dataclass
class LoopState:
    """Everything of the closed loop that evolves, at the control instant ``t_k``.

    Attributes
    ----------
    k : int
        Control step.
    x : ndarray (n_x,)
        Plant state.
    v : ndarray (n_loops, 2, N)
        Fuzzy weights ``[v1; v2]`` per loop.
    z : ndarray (n_loops,)
        Dirty-derivative filter states.
    u_prev : ndarray (n_loops,)
        Control held over the previous period.
    history : NodeHistory
        Stored past for the delayed states.
    """

    k: int
    x: np.ndarray
    v: np.ndarray
    z: np.ndarray
    u_prev: np.ndarray
    history: NodeHistory


@dataclass(frozen=True)
class LoopControl:
    """All loops' controllers at ``t_k`` (:meth:`ReferenceLoop.control`).

    ``loops`` holds one :class:`ControlOutput` per loop; ``u`` the held controls (n_loops,);
    ``gd`` the delayed part ``g_i + d_i`` and ``lumped`` the true ``f_i + g_i + d_i`` at ``t_k``.
    """

    loops: tuple[ControlOutput, ...]
    u: np.ndarray
    gd: np.ndarray
    lumped: np.ndarray


class ReferenceLoop:
    """The closed loop of :func:`fvsafc.simulation.simulator.simulate`, one plain-Python step at
    a time.

    Parameters
    ----------
    plant : Plant
    controllers : sequence of LoopController, one per loop
    t_final : float
        Horizon: sizes the scenario tables and checks the delays, as in ``simulate``.
    dt, substeps, seed, weights, history
        As in :func:`fvsafc.simulation.simulator.simulate`.
    """

    def __init__(self, plant: Plant, controllers: Sequence[LoopController], t_final: float, *,
                 dt: float = 1e-3, substeps: int = 1, seed: int = 0,
                 weights: np.ndarray | None = None,
                 history: str | Callable[[np.ndarray], np.ndarray] = "constant"):
        if not isinstance(plant, Plant):
            raise ParameterError(f"plant must be a Plant, got {type(plant).__name__}")
        self.controllers = sequence("controllers", controllers)
        self.n_steps, self.h = control_grid(t_final, dt, substeps)
        # As the compiled simulator: a delay-free loop is an ordinary ODE term, and its
        # g-estimator reads the current state.
        self._g_now = plant.delay_free
        self.plant = plant = plant.sampled_data_form(self.h)
        self.t_final, self.dt, self.substeps = float(t_final), float(dt), int(substeps)
        self.n_rules = loop_arrays(plant, self.controllers)["n_rules"]
        _, _, self.n_hist = time_tables(plant, t_final, self.h,
                                         2 * self.n_steps * self.substeps + 1)
        n, xs, xts = plant.n_loops, state(plant.n_loops), delayed(plant.n_loops)
        coef = plant.coefficient_symbols
        self._f, self._g, self._d, self._tau = [], [], [], []
        for i in range(n):
            f_i, g_i, d_i = plant.lumped(i)
            # The coefficient row of the scenario table holds a placeholder for a plant
            # without coefficients: the functions take the leading len(coef) entries.
            self._f.append(_with_coefficients(exact_lambdify((t_sym, xs, coef), f_i, "math"),
                                              len(coef)))
            self._g.append(_with_coefficients(exact_lambdify((t_sym, xts, coef), g_i, "math"),
                                              len(coef)))
            self._d.append(exact_lambdify(t_sym, d_i, "math"))
            self._tau.append(exact_lambdify(t_sym, plant.delay(i), "math"))
        self.loops = tuple(ReferenceController(c, i) for i, c in enumerate(self.controllers))
        rng_w, rng_var, rng_noise = random_streams(seed)
        shape = (n, 2, self.n_rules)
        if weights is None:
            self.v0 = rng_w.uniform(0.0, 1.0, size=shape)
        else:
            self.v0 = checked_weights(weights, shape)
        self._ptab, self._p_stride, self._dntab, self._dn_stride = scenario_tables(
            plant, self.n_steps, dt, rng_var, rng_noise)
        self.history_kind = history
        # (function, loop, time, value) of the first f_i or g_i + d_i of the current period
        # that was not finite, in the compiled loop's order of evaluation.
        self._culprit: tuple[str, int, float, float] | None = None

    def _watch(self, function: str, values: np.ndarray, t: float) -> None:
        """Keep the first non-finite value of ``values`` (f_i or g_i + d_i at ``t``)."""
        bad = np.flatnonzero(~np.isfinite(values))
        if self._culprit is None and bad.size:
            self._culprit = (function, int(bad[0]), t, float(values[bad[0]]))

    # ------------------------------------------------------------------ state
    def initial_state(self, *, rows: int | None = None) -> LoopState:
        """State at ``t = 0``.

        Parameters
        ----------
        rows : int, optional
            Limits the history to the first ``rows`` nodes (default: room for the whole run).

        Returns
        -------
        LoopState
        """
        n_nodes = self.n_hist + self.n_steps * self.substeps + 1
        xs, dr, dl, x = history_buffers(self.history_kind, np.array(self.plant.x0), self.h,
                                        self.n_hist, n_nodes if rows is None else rows)
        hist = NodeHistory(xs, dr, dl, 0, self.n_hist + 1, self.n_hist, self.h)
        z = np.array([x[2 * i + 1] for i in range(self.plant.n_loops)])
        return LoopState(0, x.copy(), self.v0.copy(), z, np.zeros(self.plant.n_loops), hist)

    def scenario(self, k: int) -> tuple[list[float], np.ndarray]:
        """Plant coefficients and disturbance noise held over control period ``k``.

        Parameters
        ----------
        k : int
            Control step.

        Returns
        -------
        tuple
            Coefficient values (list of float) and the noise per loop (ndarray).
        """
        return (self._ptab[k * self._p_stride].tolist(),
                self._dntab[k * self._dn_stride])

    # ------------------------------------------------------------------ plant
    def delayed_part(self, tq: float, history: NodeHistory, p: list[float],
                     dn: np.ndarray, *, watch: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Delayed states and the delayed part of (1) at ``tq``.

        Parameters
        ----------
        tq : float
            Stage time.
        history : NodeHistory
            Stored past.
        p : list of float
            Plant coefficients.
        dn : ndarray (n_loops,)
            Disturbance noise.
        watch : bool
            Record a non-finite g_i + d_i as the period's culprit (False: the caller does).

        Returns
        -------
        xt : ndarray (n_loops, n_x)
            ``x(tq - tau_i(tq))`` per loop.
        gd : ndarray (n_loops,)
            ``g_i + d_i``.
        """
        n = self.plant.n_loops
        xt = np.array([history.lookup(tq - float(self._tau[i](tq))) for i in range(n)])
        gd = np.array([float(self._g[i](tq, xt[i].tolist(), p)) + float(self._d[i](tq))
                       + dn[i] for i in range(n)])
        if watch:
            self._watch("g", gd, tq)
        return xt, gd

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray, p: list[float],
            gd: np.ndarray) -> np.ndarray:
        """Plant (1): ``x_2i' = x_2i+1``, ``x_2i+1' = f_i(x, t) + [g_i + d_i] + u_i``.

        Parameters
        ----------
        t : float
            Time.
        x : ndarray (n_x,)
            State.
        u : ndarray (n_loops,)
            Held controls.
        p : list of float
            Plant coefficients.
        gd : ndarray (n_loops,)
            Delayed part ``g_i + d_i``.

        Returns
        -------
        ndarray (n_x,)
        """
        xl = x.tolist()
        f = np.array([float(self._f[i](t, xl, p)) for i in range(self.plant.n_loops)])
        self._watch("f", f, t)
        dx = np.empty_like(x)
        for i in range(self.plant.n_loops):
            dx[2 * i] = x[2 * i + 1]
            dx[2 * i + 1] = f[i] + gd[i] + u[i]
        return dx

    # ------------------------------------------------------------------ one period
    def control(self, st: LoopState) -> LoopControl:
        """Every loop's controller at ``t_k`` (reads ``st``, changes nothing).

        Parameters
        ----------
        st : LoopState
            The closed loop at ``t_k``.

        Returns
        -------
        LoopControl
        """
        tk = st.k * self.dt
        p, dn = self.scenario(st.k)
        self._culprit = None
        xt, gd = self.delayed_part(tk, st.history, p, dn)
        xl = st.x.tolist()
        f = np.array([float(self._f[i](tk, xl, p)) for i in range(self.plant.n_loops)])
        self._watch("f", f, tk)
        lumped = f + gd
        outs = tuple(c.step(tk, st.x, st.x if self._g_now[i] else xt[i],
                            st.v[i] if c.controller.uses_fuzzy else None,
                            float(st.z[i]), float(st.u_prev[i]), float(lumped[i]), self.dt)
                     for i, c in enumerate(self.loops))
        return LoopControl(outs, np.array([o.u for o in outs]), gd, lumped)

    def advance(self, st: LoopState, ctl: LoopControl, *,
                divergence_bound: float = 1e6) -> None:
        """Apply ``ctl`` over one control period: weights, filters, RK4 substeps, history.

        Parameters
        ----------
        st : LoopState
            The closed loop at ``t_k``, advanced in place to ``t_{k+1}``.
        ctl : LoopControl
            The controls of :meth:`control`.
        divergence_bound : float
            As in :func:`fvsafc.simulation.simulator.simulate`.

        Returns
        -------
        None

        Raises
        ------
        SimulationDiverged
            If a control is non-finite or a state leaves the bound.
        """
        k, h, u = st.k, self.h, ctl.u
        for i, out in enumerate(ctl.loops):
            if not math.isfinite(out.u):
                raise SimulationDiverged(k * self.dt, i, -1, out.u, divergence_bound)
            if out.v is not None:
                st.v[i] = out.v
            st.z[i] = out.z
        p, dn = self.scenario(k)
        hist = st.history
        idx = self.n_hist + k * self.substeps
        # The hold switches at t_k: a new right derivative at the node.
        hist.dr[hist.row(idx)] = self.rhs(k * self.dt, st.x, u, p, ctl.gd)
        x = st.x
        for j in range(self.substeps):
            t0 = k * self.dt + j * h
            _, gd_mid = self.delayed_part(t0 + 0.5 * h, hist, p, dn)
            _, gd_end = self.delayed_part(t0 + h, hist, p, dn, watch=False)

            def rhs_end(z, t0=t0, gd=gd_end):
                # As the compiled loop: g at t0 + h is watched after the midpoint's f.
                self._watch("g", gd, t0 + h)
                return self.rhs(t0 + h, z, u, p, gd)

            x = rk4_step(x, h, hist.dr[hist.row(idx + j)],
                         lambda z, t0=t0, gd=gd_mid: self.rhs(t0 + 0.5 * h, z, u, p, gd),
                         rhs_end)
            hist.append(x, self.rhs(t0 + h, x, u, p, gd_end))
        bad = np.flatnonzero(~(np.abs(x) <= divergence_bound))
        if bad.size:
            m = int(bad[0])
            if not math.isfinite(x[m]) and self._culprit is not None:
                # As the compiled loop: the function that produced the NaN or inf, not the
                # first state it spread to.
                function, loop, at, value = self._culprit
                if function == "f" and self._g_now[loop]:
                    function = "f+g"   # no delay: its g is evaluated with its f
                raise SimulationDiverged((k + 1) * self.dt, loop, -1, value, divergence_bound,
                                         function=function, at=at)
            raise SimulationDiverged((k + 1) * self.dt, m // 2, m, float(x[m]), divergence_bound,
                                     state(self.plant.n_loops)[m].name)
        st.x = x
        st.u_prev = u.copy()
        st.k = k + 1
        self._culprit = None   # a caller may advance without this loop's control()

    def step(self, st: LoopState, *, divergence_bound: float = 1e6) -> LoopControl:
        """:meth:`control` then :meth:`advance`.

        Parameters
        ----------
        st : LoopState
            Advanced in place.
        divergence_bound : float
            As in :func:`fvsafc.simulation.simulator.simulate`.

        Returns
        -------
        LoopControl
            The controls applied.
        """
        ctl = self.control(st)
        self.advance(st, ctl, divergence_bound=divergence_bound)
        return ctl


TRACES = ("u", "s", "e", "edot", "eps", "fhat", "ghat", "v_norm")


def reference_simulate(
    plant: Plant,
    controllers: Sequence[LoopController],
    t_final: float = 10.0,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    seed: int = 0,
    weights: np.ndarray | None = None,
    history: str | Callable[[np.ndarray], np.ndarray] = "constant",
    divergence_bound: float = 1e6,
) -> dict[str, np.ndarray]:
    """Run the loop of :func:`fvsafc.simulation.simulator.simulate` in plain Python (slow; for
    tests).

    Parameters
    ----------
    plant, controllers, t_final, dt, substeps, seed, weights, history, divergence_bound
        As in :func:`fvsafc.simulation.simulator.simulate`; the same seed draws the same initial
        weights and scenario tables.

    Returns
    -------
    dict of ndarray
        ``t`` (n_steps,); ``x`` (n_steps, n_x), the state at each control instant; ``u``, ``s``,
        ``e``, ``edot``, ``eps``, ``fhat``, ``ghat``, ``v_norm`` (n_steps, n_loops);
        ``x_final`` (n_x,) and ``v_final`` (n_loops, 2, N).
    """
    loop = ReferenceLoop(plant, controllers, t_final, dt=dt, substeps=substeps, seed=seed,
                         weights=weights, history=history)
    st = loop.initial_state()
    n_steps, n_loops = loop.n_steps, plant.n_loops
    bad = np.flatnonzero(~(np.abs(st.x) <= divergence_bound))
    if bad.size:   # as the compiled loop: beyond the bound at t = 0
        m = int(bad[0])
        raise SimulationDiverged(0.0, m // 2, m, float(st.x[m]), divergence_bound,
                                 state(plant.n_loops)[m].name)
    out = {name: np.zeros((n_steps, n_loops)) for name in TRACES}
    out["x"] = np.zeros((n_steps, plant.n_states))
    for k in range(n_steps):
        out["x"][k] = st.x
        ctl = loop.step(st, divergence_bound=divergence_bound)
        for i, o in enumerate(ctl.loops):
            for name in TRACES:
                out[name][k, i] = getattr(o, name)
    out["t"] = np.arange(n_steps) * dt
    out["x_final"] = st.x.copy()
    out["v_final"] = st.v.copy()
    return out
