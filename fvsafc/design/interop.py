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
from functools import lru_cache

import numpy as np
import sympy as sp

from fvsafc.codegen.printer import exact_lambdify
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.design.controller_io import (
    check_period,
    controller_initial_state,
    controller_nlsys,
    gain_names,
    with_gains,
)
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.reference_sim import (
    LoopControl,
    LoopState,
    NodeHistory,
    ReferenceLoop,
    rk4_step,
)

__all__ = ["to_nlsys", "ClosedLoopNlsys", "StateLayout", "plant_nlsys", "controller_nlsys",
           "controller_initial_state", "output_names", "gain_names", "with_gains"]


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


#: Labels :func:`print` shows of a long signal list (the closed loop has ~10^4 states).
_SHOWN_LABELS = 8


@lru_cache(maxsize=1)
def _closed_loop_class():
    """``control.NonlinearIOSystem`` whose ``str`` abbreviates long label lists.

    The delay history makes the closed loop's state tens of thousands of named entries
    (:class:`StateLayout`); they stay in ``state_labels`` and ``find_state``, but printing the
    system shows the first few and the block layout instead of every name.
    """
    import control

    class ClosedLoopSystem(control.NonlinearIOSystem):
        def __str__(self) -> str:
            lines = []
            for line in super().__str__().split("\n"):
                head, sep, rest = line.partition(": [")
                if sep and rest.count(",") >= _SHOWN_LABELS:
                    labels = rest.rstrip("]").split(", ")
                    line = (f"{head}: [{', '.join(labels[:_SHOWN_LABELS])}, ... "
                            f"({len(labels) - _SHOWN_LABELS} more: .state_labels, "
                            f".find_state(name))]")
                lines.append(line)
            return "\n".join(lines)

    return ClosedLoopSystem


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
        Its ``params`` set gains at run time (``{"k1": 120}``, ``{"k1[2]": 40}`` for loop 2
        only; :func:`fvsafc.design.controller_io.with_gains`); ``print(sys)`` shows the first
        state names and how many more there are.

    Notes
    -----
    The state vector holds the plant state, the weights, the filter states and the delay history
    (:class:`StateLayout`): with Example 1's 2.7 s delay at 1 ms that is about 33 000 states,
    and ``input_output_response`` stores all of them at every step, so keep horizons short.
    """

    options = {"dt": dt, "substeps": substeps, "seed": seed, "weights": weights,
               "history": history}
    loop = ReferenceLoop(plant, controllers, t_final, **options)
    gains_of = lambda ctrls: tuple((c.surface_params, c.reaching_params, c.adaptation_params)
                                   for c in ctrls)
    loops = {gains_of(controllers): loop}

    def loop_for(params) -> ReferenceLoop:
        # python-control's params set the gains at run time ("k1", or "k1[2]" for loop 2);
        # the same seed gives the same scenario tables and initial weights.
        ctrls = [with_gains(c, params, loop=i, n_loops=len(controllers))
                 for i, c in enumerate(controllers)]
        key = gains_of(ctrls)
        if key not in loops:
            loops[key] = ReferenceLoop(plant, ctrls, t_final, **options)
        return loops[key]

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

    def control_at(t: float, x: np.ndarray, params) -> tuple[LoopState, LoopControl]:
        # input_output_response evaluates the output and then the update at the same (t, x):
        # the controllers run once per step.
        run = loop_for(params)
        if cache.get("t") == t and cache.get("loop") is run and np.array_equal(cache["x"], x):
            return cache["st"], cache["ctl"]
        st = layout.unpack(x, step_of(t))
        ctl = run.control(st)
        cache.update(t=t, x=np.array(x, dtype=float), st=st, ctl=ctl, loop=run)
        return st, ctl

    def updfcn(t, x, u, params):
        st, ctl = control_at(t, x, params)
        cache.clear()  # advance() changes st in place
        loop_for(params).advance(st, ctl)
        return layout.pack(st)

    def outfcn(t, x, u, params):
        st, ctl = control_at(t, x, params)
        per_loop = [[getattr(o, name) for o in ctl.loops]
                    for name in ("u", "s", "e", "edot", "eps", "v_norm")]
        return np.concatenate([st.x, np.ravel(per_loop)])

    sys = _closed_loop_class()(updfcn, outfcn, inputs=0, outputs=output_names(plant.n_loops),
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
    if not isinstance(plant, Plant):
        raise ParameterError(f"plant must be a Plant, got {type(plant).__name__}")
    dt = check_period(dt)
    n = plant.n_loops
    xs, coef = state(n), plant.coefficient_symbols
    p = list(plant.coefficients.values())
    funcs = [tuple(exact_lambdify((t_sym, xs, coef), expr, "math") for expr in part)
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
