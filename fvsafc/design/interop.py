"""python-control interoperability: the project's loops as ``control.nlsys`` systems.

Three constructors, all with python-control's signature ``updfcn(t, x, u, params)``:

- :func:`to_nlsys` -- the whole sampled-data closed loop of
  :func:`fvsafc.simulation.simulator.simulate` (any plant, delays included) as one discrete-time
  system with ``dt`` set, so that
  ``control.input_output_response`` reproduces the simulator run step by step. Its update is
  :meth:`fvsafc.simulation.reference_sim.ReferenceLoop.advance`, its output
  :meth:`~fvsafc.simulation.reference_sim.ReferenceLoop.control`: the code is shared, not copied.
- :func:`plant_nlsys` -- a delay-free plant of class (1) with named signals, continuous-time
  (or, with ``dt``, its RK4 zero-order-hold discretisation).
- :func:`controller_nlsys` -- one loop's controller with named signals, continuous-time (or, with
  ``dt``, the sampled controller of the simulator: Euler step of the adaptive law).

Plant and controllers join by signal name with ``control.interconnect``:

>>> loop = control.interconnect([plant_nlsys(p), controller_nlsys(c)], inputs=[],
...                             outputs=["x1", "x1dot", "u1", "s1"])   # doctest: +SKIP

Signal names: plant states and outputs ``x1, x1dot, x2, x2dot, ...`` (the symbols of
:func:`fvsafc.model.plant.state`) and ``lumped1, ...`` (the true ``f_i + g_i + d_i``, which the
``oracle`` eps of (9) reads); plant inputs ``u1, ...``; controller outputs ``u<i>, s<i>, e<i>,
e<i>dot`` and, with adaptation, ``eps<i>``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.reference_sim import (
    LoopControl,
    LoopState,
    NodeHistory,
    ReferenceController,
    ReferenceLoop,
    rk4_step,
)

__all__ = ["to_nlsys", "ClosedLoopNlsys", "StateLayout", "plant_nlsys", "controller_nlsys",
           "controller_initial_state", "output_names"]


# ----------------------------------------------------------------------------- closed loop
@dataclass(frozen=True)
class StateLayout:
    """Layout of the state vector of :func:`to_nlsys`, in this order.

    ====================  ======================  ==============================================
    block                 length                  content
    ====================  ======================  ==============================================
    ``x``                 ``n_x``                 plant state at ``t_k``
    ``v``                 ``n_loops * 2 * N``     weights ``[v1; v2]`` per loop (C order)
    ``z``                 ``n_loops``             dirty-derivative filter states
    ``u_prev``            ``n_loops``             control held over the previous period
    ``xs``, ``dr``, ``dl``  ``W * n_x`` each        delay history: node states, right and left
                                                  derivatives (row-major ``(W, n_x)``)
    ====================  ======================  ==============================================

    The history is a window of the ``W = n_hist + 1`` most recent nodes of the grid
    ``t_j = (j - n_hist) h``, the newest at ``t_k``; it covers the largest delay (``n_hist``
    as in :func:`fvsafc.simulation.simulator.simulate`). Each step appends ``substeps`` nodes and
    drops as many of the oldest.
    """

    n_x: int
    n_loops: int
    n_rules: int
    n_window: int
    substeps: int
    n_hist: int
    h: float

    @property
    def blocks(self) -> dict[str, tuple[int, int]]:
        """Where each block lies in the state vector.

        Returns
        -------
        dict of str to (int, int)
            Block name -> (start, stop), in the order of the table above.
        """
        sizes = [("x", self.n_x), ("v", self.n_loops * 2 * self.n_rules), ("z", self.n_loops),
                 ("u_prev", self.n_loops), ("xs", self.n_window * self.n_x),
                 ("dr", self.n_window * self.n_x), ("dl", self.n_window * self.n_x)]
        out, start = {}, 0
        for name, size in sizes:
            out[name] = (start, start + size)
            start += size
        return out

    @property
    def size(self) -> int:
        """Length of the state vector.

        Returns
        -------
        int
            The end of the last block.
        """
        return self.blocks["dl"][1]

    def state_names(self, plant: Plant) -> list[str]:
        """Names of every state, e.g. ``x1``, ``v1f[0]``, ``z1``, ``xs[3,x1dot]``.

        Parameters
        ----------
        plant : Plant
            The plant of the loop.

        Returns
        -------
        list of str
            One name per state, in vector order.
        """
        xnames = [sym.name for sym in state(self.n_loops)]
        names = list(xnames)
        for i in range(self.n_loops):
            for part in "fg":
                names += [f"v{i + 1}{part}[{r}]" for r in range(self.n_rules)]
        names += [f"z{i + 1}" for i in range(self.n_loops)]
        names += [f"u{i + 1}prev" for i in range(self.n_loops)]
        for block in ("xs", "dr", "dl"):
            names += [f"{block}[{j},{m}]" for j in range(self.n_window) for m in xnames]
        return names

    def pack(self, st: LoopState) -> np.ndarray:
        """State vector of a :class:`~fvsafc.simulation.reference_sim.LoopState`.

        Parameters
        ----------
        st : LoopState
            The loop's state at step ``st.k``.

        Returns
        -------
        ndarray (size,)
            The blocks concatenated, the history window ending at ``t_k``.
        """
        r0 = st.history.row(st.k * self.substeps)
        window = slice(r0, r0 + self.n_window)
        return np.concatenate([st.x, st.v.ravel(), st.z, st.u_prev,
                               st.history.xs[window].ravel(), st.history.dr[window].ravel(),
                               st.history.dl[window].ravel()])

    def unpack(self, vec: np.ndarray, k: int) -> LoopState:
        """A fresh :class:`~fvsafc.simulation.reference_sim.LoopState` at step ``k``.

        Parameters
        ----------
        vec : ndarray (size,)
            A state vector of :meth:`pack`.
        k : int
            The control step.

        Returns
        -------
        LoopState
            With room in the history for the nodes of one step.
        """
        b = self.blocks
        get = lambda name: np.array(vec[b[name][0]:b[name][1]], dtype=float)  # noqa: E731
        rows = self.n_window + self.substeps
        hist = []
        for name in ("xs", "dr", "dl"):
            arr = np.zeros((rows, self.n_x))
            arr[:self.n_window] = get(name).reshape(self.n_window, self.n_x)
            hist.append(arr)
        first = k * self.substeps
        history = NodeHistory(*hist, first, first + self.n_window, self.n_hist, self.h)
        return LoopState(k, get("x"), get("v").reshape(self.n_loops, 2, self.n_rules),
                         get("z"), get("u_prev"), history)


def output_names(n_loops: int) -> list[str]:
    """Outputs of :func:`to_nlsys`.

    Parameters
    ----------
    n_loops : int
        Number of loops.

    Returns
    -------
    list of str
        The state, then ``u, s, e, edot, eps, vnorm`` per loop.
    """
    names = [sym.name for sym in state(n_loops)]
    for sig in ("u", "s", "e", "edot", "eps", "vnorm"):
        names += [f"e{i + 1}dot" if sig == "edot" else f"{sig}{i + 1}" for i in range(n_loops)]
    return names


@dataclass(frozen=True)
class ClosedLoopNlsys:
    """The closed loop as a discrete-time ``control.nlsys`` (:func:`to_nlsys`).

    Attributes
    ----------
    sys : control.NonlinearIOSystem
        No inputs; outputs :func:`output_names`; states :class:`StateLayout`.
    x0 : ndarray (layout.size,)
        Initial state (the simulator's initial state, weights and history).
    timepts : ndarray (n_steps,)
        The control instants ``k dt``.
    layout : StateLayout
    loop : ReferenceLoop
    """

    sys: object
    x0: np.ndarray
    timepts: np.ndarray
    layout: StateLayout
    loop: ReferenceLoop

    def response(self, **kwargs):
        """``control.input_output_response`` over the whole horizon.

        Parameters
        ----------
        **kwargs
            Passed to :func:`control.input_output_response`.

        Returns
        -------
        control.TimeResponseData
            From :attr:`x0` at the control instants :attr:`timepts`.
        """
        import control

        return control.input_output_response(self.sys, self.timepts, 0.0, self.x0, **kwargs)

    def traces(self, response) -> dict[str, np.ndarray]:
        """Traces of a response, as :func:`fvsafc.simulation.reference_sim.reference_simulate`.

        Parameters
        ----------
        response : control.TimeResponseData
            From :meth:`response`.

        Returns
        -------
        dict of str to ndarray
            ``t``, ``x`` (n_steps, n_x) and ``u, s, e, edot, eps, v_norm`` (n_steps, n_loops).
        """
        y = np.asarray(response.outputs).reshape(-1, np.size(response.time))
        n_x, n = self.layout.n_x, self.layout.n_loops
        out = {"t": np.asarray(response.time), "x": y[:n_x].T.copy()}
        for j, name in enumerate(("u", "s", "e", "edot", "eps", "v_norm")):
            out[name] = y[n_x + j * n:n_x + (j + 1) * n].T.copy()
        return out


def to_nlsys(plant: Plant, controllers: Sequence[LoopController], t_final: float = 10.0, *,
             dt: float = 1e-3, substeps: int = 1, seed: int = 0,
             weights: np.ndarray | None = None,
             history: str | Callable[[np.ndarray], np.ndarray] = "constant",
             name: str = "fvsafc-loop") -> ClosedLoopNlsys:
    """The sampled-data closed loop of :func:`fvsafc.simulation.simulator.simulate` as an nlsys.

    Parameters
    ----------
    plant, controllers, t_final, dt, substeps, seed, weights, history
        As in :func:`fvsafc.simulation.simulator.simulate`; ``t_final`` sizes the seeded
        scenario tables.
    name : str
        System name.

    Returns
    -------
    ClosedLoopNlsys
        ``sys`` with ``dt`` set; ``input_output_response(sys, timepts, 0, x0)`` gives the
        simulator's traces at the control instants (outputs at ``t_k`` are the state at ``t_k``
        and the controls computed from it, as in :class:`fvsafc.simulation.simulator.SimResult`).

    Notes
    -----
    The state vector holds the plant state, the weights, the filter states and the delay history
    (:class:`StateLayout`): with Example 1's 2.7 s delay at 1 ms that is about 33 000 states,
    and ``input_output_response`` stores all of them at every step, so keep horizons short.
    """
    import control

    loop = ReferenceLoop(plant, controllers, t_final, dt=dt, substeps=substeps, seed=seed,
                         weights=weights, history=history)
    layout = StateLayout(plant.n_states, plant.n_loops, loop.n_rules, loop.n_hist + 1,
                         loop.substeps, loop.n_hist, loop.h)
    x0 = layout.pack(loop.initial_state(rows=layout.n_window))
    cache: dict = {}

    def step_of(t: float) -> int:
        k = int(round(t / dt))
        if not 0 <= k < loop.n_steps or abs(k * dt - t) > 1e-9 * max(1.0, abs(t)):
            raise ParameterError(f"t = {t} is not a control instant k dt with 0 <= k < "
                                 f"{loop.n_steps} (the horizon t_final = {t_final})")
        return k

    def control_at(t: float, x: np.ndarray) -> tuple[LoopState, LoopControl]:
        # input_output_response evaluates the output and then the update at the same (t, x):
        # the controllers run once per step.
        if cache.get("t") == t and np.array_equal(cache["x"], x):
            return cache["st"], cache["ctl"]
        st = layout.unpack(x, step_of(t))
        ctl = loop.control(st)
        cache.update(t=t, x=np.array(x, dtype=float), st=st, ctl=ctl)
        return st, ctl

    def updfcn(t, x, u, params):
        st, ctl = control_at(t, x)
        cache.clear()  # advance() changes st in place
        loop.advance(st, ctl)
        return layout.pack(st)

    def outfcn(t, x, u, params):
        st, ctl = control_at(t, x)
        per_loop = [[getattr(o, name) for o in ctl.loops]
                    for name in ("u", "s", "e", "edot", "eps", "v_norm")]
        return np.concatenate([st.x, np.ravel(per_loop)])

    sys = control.nlsys(updfcn, outfcn, inputs=0, outputs=output_names(plant.n_loops),
                        states=layout.state_names(plant), dt=dt, name=name)
    return ClosedLoopNlsys(sys, x0, np.arange(loop.n_steps) * dt, layout, loop)


# ----------------------------------------------------------------------------- plant
def _delay_free_parts(plant: Plant) -> list[tuple[sp.Expr, sp.Expr, sp.Expr]]:
    """``(f_i, g_i, d_i)`` with delayed symbols replaced by current ones where tau_i = 0.

    Raises ParameterError if some g_i reads the delayed state with a nonzero delay.
    """
    n = plant.n_loops
    current = dict(zip(delayed(n), state(n)))
    parts = []
    for i in range(n):
        f_i, g_i, d_i = plant.lumped(i)
        uses = sorted(s.name for s in g_i.free_symbols & set(current))
        if uses:
            tau = plant.delay(i)
            if sp.simplify(tau) != 0:
                raise ParameterError(
                    f"plant_nlsys needs a delay-free plant: g[{i}] reads the delayed state "
                    f"{uses} with tau_{i + 1}(t) = {tau} != 0 (use to_nlsys for delayed plants)")
            g_i = g_i.xreplace(current)
        parts.append((f_i, g_i, d_i))
    return parts


def plant_nlsys(plant: Plant, *, dt: float | None = None, substeps: int = 1,
                name: str = "plant"):
    """A delay-free plant of class (1) as a ``control.nlsys`` with named signals.

    A plant is delay-free when no ``g_i`` reads the delayed state (or its delay is
    identically 0, and the delayed state is the current one).

    Parameters
    ----------
    plant : Plant
        Nominal coefficients; scenarios with coefficient variation or disturbance noise are
        random tables of the simulator and are refused here.
    dt : float, optional
        None: continuous time, ``x' = F(t, x, u)``. A period: the discrete system
        ``x[k+1] = RK4(x[k], u[k])`` with ``substeps`` RK4 steps per period and ``u`` held
        (the simulator's integrator).
    substeps : int
    name : str

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``u1, ...``; states ``x1, x1dot, ...``; outputs the states and ``lumped1, ...``
        (``f_i + g_i + d_i`` at ``(t, x)``).
    """
    import control

    if plant.variation is not None or plant.noise is not None:
        raise ParameterError(f"plant_nlsys takes a deterministic plant; {plant.name!r} has "
                             f"coefficient variation or disturbance noise (use to_nlsys)")
    n = plant.n_loops
    xs, coef = state(n), plant.coefficient_symbols
    p = list(plant.coefficients.values())
    funcs = [tuple(sp.lambdify((t_sym, xs, coef), expr, "math") for expr in part)
             for part in _delay_free_parts(plant)]

    def lumped(t: float, x) -> np.ndarray:
        xl = [float(v) for v in x]
        return np.array([float(f(t, xl, p)) + (float(g(t, xl, p)) + float(d(t, xl, p)))
                         for f, g, d in funcs])

    def rhs(t: float, x, u) -> np.ndarray:
        dx = np.empty(2 * n)
        acc = lumped(t, x)
        for i in range(n):
            dx[2 * i] = x[2 * i + 1]
            dx[2 * i + 1] = acc[i] + u[i]
        return dx

    if dt is None:
        def updfcn(t, x, u, params):
            return rhs(t, x, u)
    else:
        if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
            raise ParameterError(f"substeps must be a positive integer, got {substeps}")
        h = dt / substeps

        def updfcn(t, x, u, params):
            x = np.array(x, dtype=float)
            u = np.array(u, dtype=float)
            for j in range(substeps):
                t0 = t + j * h
                x = rk4_step(x, h, rhs(t0, x, u), lambda z, t0=t0: rhs(t0 + 0.5 * h, z, u),
                             lambda z, t0=t0: rhs(t0 + h, z, u))
            return x

    def outfcn(t, x, u, params):
        return np.concatenate([np.asarray(x, dtype=float), lumped(t, x)])

    names = [sym.name for sym in xs]
    return control.nlsys(updfcn, outfcn, inputs=[f"u{i + 1}" for i in range(n)],
                         outputs=names + [f"lumped{i + 1}" for i in range(n)], states=names,
                         dt=0 if dt is None else dt, name=name)


# ----------------------------------------------------------------------------- controller
def _controller_states(controller: LoopController, loop: int, n_rules: int,
                       discrete: bool) -> list[str]:
    names = []
    if controller.uses_fuzzy:
        names += [f"v{loop + 1}{part}[{r}]" for part in "fg" for r in range(n_rules)]
    if controller.eps_source == "measured":
        names.append(f"z{loop + 1}")
        if discrete:
            names.append(f"u{loop + 1}prev")
    return names


def controller_initial_state(controller: LoopController, x0: Sequence[float], *, loop: int = 0,
                             weights: np.ndarray | None = None, dt: float | None = None,
                             seed: int = 0) -> np.ndarray:
    """Initial state of :func:`controller_nlsys`.

    Parameters
    ----------
    controller : LoopController
        The loop's controller.
    x0 : sequence of float
        Initial plant state.
    loop : int
        Index of the loop.
    weights : ndarray (2, n_rules), optional
        Initial weights ``[v1; v2]``; default U[0, 1] from ``seed``.
    dt : float, optional
        A period for the discrete controller (adds ``u_prev = 0``).
    seed : int
        Seed of the default weights.

    Returns
    -------
    ndarray
        The weights, the filter at the initial velocity ``x0[2 loop + 1]`` and, in discrete
        time, ``u_prev``.
    """
    parts = []
    if controller.uses_fuzzy:
        n_rules = controller.basis_f.n_rules
        if weights is None:
            weights = np.random.default_rng(seed).uniform(0.0, 1.0, (2, n_rules))
        weights = np.asarray(weights, dtype=float)
        if weights.shape != (2, n_rules):
            raise ParameterError(f"weights must have shape (2, {n_rules}), got {weights.shape}")
        parts.append(weights.ravel())
    if controller.eps_source == "measured":
        parts.append([float(x0[2 * loop + 1])])
        if dt is not None:
            parts.append([0.0])
    return np.concatenate(parts) if parts else np.zeros(0)


def controller_nlsys(controller: LoopController, *, loop: int = 0, n_loops: int = 1,
                     dt: float | None = None, name: str | None = None):
    """One loop's controller as a ``control.nlsys`` with named signals (delay-free plants).

    The g-estimator reads the current state (delay-free: ``x_tau = x``).

    Parameters
    ----------
    controller : LoopController
    loop : int
        Index i of the loop: the controller tracks ``x<i+1>`` and drives ``u<i+1>``.
    n_loops : int
        Loops of the plant: the inputs are the whole state ``x1, x1dot, ..., xn, xndot``
        (the estimators may read any state) and, for the ``oracle`` eps of an adaptive
        controller, ``lumped<i+1>``.
    dt : float, optional
        None: continuous time, states the weights (``v' = r Phi``, (14) or the gradient law)
        and the filter (``z' = (x' - z)/T_f``). A period: the sampled controller of the
        simulator, ``v[k+1] = v[k] + dt r Phi`` and ``u`` held (state ``u<i>prev`` for the
        ``measured`` eps).
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``u<i>, s<i>, e<i>, e<i>dot`` (and ``eps<i>`` with adaptation); initial state
        from :func:`controller_initial_state`.
    """
    import control

    if not 0 <= loop < n_loops:
        raise ParameterError(f"loop must lie in 0..{n_loops - 1}, got {loop}")
    rc = ReferenceController(controller, loop)
    n_x, tag = 2 * n_loops, loop + 1
    n_rules = controller.basis_f.n_rules if controller.uses_fuzzy else 0
    fuzzy, measured = controller.uses_fuzzy, controller.eps_source == "measured"
    oracle = fuzzy and not measured
    inputs = [sym.name for sym in state(n_loops)] + ([f"lumped{tag}"] if oracle else [])
    outputs = [f"u{tag}", f"s{tag}", f"e{tag}", f"e{tag}dot"] + ([f"eps{tag}"] if fuzzy else [])
    states = _controller_states(controller, loop, n_rules, dt is not None)

    def split(xc, uin):
        v = np.asarray(xc[:2 * n_rules], dtype=float).reshape(2, n_rules) if fuzzy else None
        z = float(xc[2 * n_rules]) if measured else 0.0
        u_prev = float(xc[2 * n_rules + 1]) if measured and dt is not None else 0.0
        x = np.asarray(uin[:n_x], dtype=float)
        lumped = float(uin[n_x]) if oracle else 0.0
        return x, v, z, u_prev, lumped

    if dt is not None:
        def evaluate(t, xc, uin):
            x, v, z, u_prev, lumped = split(xc, uin)
            return rc.step(t, x, x, v, z, u_prev, lumped, dt)

        def updfcn(t, xc, uin, params):
            out = evaluate(t, xc, uin)
            return np.concatenate([out.v.ravel() if fuzzy else [],
                                   [out.z, out.u] if measured else []])

        def outfcn(t, xc, uin, params):
            out = evaluate(t, xc, uin)
            return [out.u, out.s, out.e, out.edot] + ([out.eps] if fuzzy else [])
    else:
        def evaluate(t, xc, uin):
            x, v, z, _, lumped = split(xc, uin)
            lv = rc.evaluate(t, x, x, v)
            zdot = 0.0
            if measured:
                zdot = (float(x[2 * loop + 1]) - z) / controller.filter_time
                lumped = zdot - lv.u
            return lv, lv.fhat + lv.ghat - lumped, zdot, v

        def updfcn(t, xc, uin, params):
            lv, eps, zdot, v = evaluate(t, xc, uin)
            parts = []
            if fuzzy:
                r = rc.weight_rate(eps, lv.s)
                parts += [r * lv.phi_f, r * lv.phi_g]
            if measured:
                parts.append([zdot])
            return np.concatenate(parts) if parts else np.zeros(0)

        def outfcn(t, xc, uin, params):
            lv, eps, _, _ = evaluate(t, xc, uin)
            return [lv.u, lv.s, lv.e, lv.edot] + ([eps] if fuzzy else [])

    return control.nlsys(updfcn, outfcn, inputs=inputs, outputs=outputs, states=states,
                         dt=0 if dt is None else dt, name=name or f"{controller.name}{tag}")
