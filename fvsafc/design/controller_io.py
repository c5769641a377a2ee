"""One loop's controller as a ``control.nlsys`` whose gains are python-control parameters.

:func:`controller_nlsys` (re-exported by :mod:`fvsafc.design.interop`) reads its gains from
python-control's ``params`` at every call: ``input_output_response(sys, T, U, X0,
params={"k1": 120.0})`` runs control law (15) with ``k1 = 120`` instead of the gain it was built
with. The names are those of the derivation (:func:`gain_names`: ``sigma1, sigma2, mu1, mu2`` of
surface (2), ``k1, k2, omega1, omega2`` of the reaching law, ``lambda1, lambda2, alpha1,
alpha2`` of adaptive law (14)); ``name[i]`` (``"k1[2]"``) sets the gain of loop ``i`` only, for
an interconnection of several controllers, which all receive the same ``params``. Names no
controller has are ignored, as python-control does, since the plant's parameters travel in the
same dictionary.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from fvsafc.common.checks import real_number, sequence
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController, check_admissible, gain_names
from fvsafc.model.plant import state
from fvsafc.simulation.reference_sim import ReferenceController
from fvsafc.simulation.setup import check_seed, checked_weights

__all__ = ["gain_names", "with_gains", "check_admissible", "check_period",
           "controller_initial_state", "controller_nlsys"]

def with_gains(controller: LoopController, params: Mapping[str, float] | None, *,
               loop: int = 0, n_loops: int | None = None) -> LoopController:
    """The controller with the gains named in ``params`` replaced.

    Parameters
    ----------
    controller : LoopController
        The loop's controller.
    params : mapping of str to float, optional
        ``name`` (every loop) or ``name[i]`` (loop ``i``, 1-based; wins over ``name``); other
        keys are ignored.
    loop : int
        Index (0-based) of the controller's loop.
    n_loops : int, optional
        Loops of the interconnection: ``name[i]`` of a gain of this controller with ``i``
        outside ``1..n_loops`` is refused (it would set nothing).

    Returns
    -------
    LoopController
        ``controller`` itself when no gain of it is named.

    Raises
    ------
    ParameterError
        For a gain that is not a real number or lies outside its admissible set
        (:func:`check_admissible`).
    """
    if not params:
        return controller
    if n_loops is not None:
        _check_loop_indices(controller, params, n_loops)
    changes = {}
    for field, names in gain_names(controller).items():
        values = list(getattr(controller, field))
        hit = False
        for j, name in enumerate(names):
            for key in (name, f"{name}[{loop + 1}]"):
                if key in params:
                    values[j] = real_number(f"params[{key!r}]", params[key])
                    hit = True
        if hit:
            changes[field] = tuple(values)
    if not changes:
        return controller
    changed = replace(controller, **changes)
    try:
        check_admissible(changed)
    except ParameterError as exc:
        raise ParameterError(f"params: {exc}") from None
    return changed


def _check_loop_indices(controller: LoopController, params, n_loops: int) -> None:
    # "k1[3]" on a plant of two loops sets no gain: refused, not ignored as an unknown name.
    if not params:
        return
    names = {n for group in gain_names(controller).values() for n in group}
    for key in params:
        name, _, rest = str(key).partition("[")
        if name in names and rest.endswith("]"):
            index = rest[:-1]
            if not (index.isdigit() and 1 <= int(index) <= n_loops):
                raise ParameterError(f"params[{key!r}]: the loop index must lie in "
                                     f"1..{n_loops}, got {index!r}")


def check_period(dt) -> float | None:
    """A sampled system's period, or None for continuous time.

    Parameters
    ----------
    dt : float or None
        The period (s).

    Returns
    -------
    float or None
        ``dt`` as a float.

    Raises
    ------
    ParameterError
        Unless None or a finite real number > 0 (python-control's timebase would take
        ``True`` as "discrete, unspecified" and refuse -1e-3 with its own message).
    """
    if dt is None:
        return None
    value = real_number("dt", dt)
    if not (np.isfinite(value) and value > 0):
        raise ParameterError(f"dt must be a finite number > 0 (or None: continuous time), "
                             f"got {dt!r}")
    return value


def _index(name: str, value, low: int) -> int:
    # A loop index or count: an integer >= low (python-control's names would take 0.5 or
    # True as "fvsafc1.5" and "fvsafcTrue").
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or value < low:
        raise ParameterError(f"{name} must be an integer >= {low}, got "
                             f"{type(value).__name__} {value!r}")
    return int(value)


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
    if not isinstance(controller, LoopController):
        raise ParameterError(f"controller must be a LoopController, got "
                             f"{type(controller).__name__}")
    loop = _index("loop", loop, 0)
    seed = check_seed(seed)
    x0 = tuple(real_number(f"x0[{j}]", v) for j, v in enumerate(sequence("x0", x0)))
    if len(x0) < 2 * loop + 2:
        raise ParameterError(f"x0 must hold the plant state (at least x{loop + 1}, "
                             f"x{loop + 1}dot: {2 * loop + 2} numbers), got {len(x0)}")
    dt = check_period(dt)
    parts = []
    if controller.uses_fuzzy:
        n_rules = controller.basis_f.n_rules
        if weights is None:
            weights = np.random.default_rng(seed).uniform(0.0, 1.0, (2, n_rules))
        parts.append(checked_weights(weights, (2, n_rules)).ravel())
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

    if not isinstance(controller, LoopController):
        raise ParameterError(f"controller must be a LoopController, got "
                             f"{type(controller).__name__}")
    dt = check_period(dt)
    n_loops = _index("n_loops", n_loops, 1)
    loop = _index("loop", loop, 0)
    if not loop < n_loops:
        raise ParameterError(f"loop must lie in 0..{n_loops - 1}, got {loop}")
    built: dict[tuple, ReferenceController] = {}

    def controller_for(params) -> ReferenceController:
        # Gains from python-control's params at each call (the lambdified laws are cached
        # per set of gains).
        ctrl = with_gains(controller, params, loop=loop, n_loops=n_loops)
        key = (ctrl.surface_params, ctrl.reaching_params, ctrl.adaptation_params)
        if key not in built:
            built[key] = ReferenceController(ctrl, loop)
        return built[key]

    controller_for({})  # the built gains: a bad controller fails here, not mid-simulation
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
        def evaluate(t, xc, uin, params):
            x, v, z, u_prev, lumped = split(xc, uin)
            return controller_for(params).step(t, x, x, v, z, u_prev, lumped, dt)

        def updfcn(t, xc, uin, params):
            out = evaluate(t, xc, uin, params)
            return np.concatenate([out.v.ravel() if fuzzy else [],
                                   [out.z, out.u] if measured else []])

        def outfcn(t, xc, uin, params):
            out = evaluate(t, xc, uin, params)
            return [out.u, out.s, out.e, out.edot] + ([out.eps] if fuzzy else [])
    else:
        def evaluate(t, xc, uin, params):
            rc = controller_for(params)
            x, v, z, _, lumped = split(xc, uin)
            lv = rc.evaluate(t, x, x, v)
            zdot = 0.0
            if measured:
                zdot = (float(x[2 * loop + 1]) - z) / controller.filter_time
                lumped = zdot - lv.u
            return lv, lv.fhat + lv.ghat - lumped, zdot, v

        def updfcn(t, xc, uin, params):
            lv, eps, zdot, v = evaluate(t, xc, uin, params)
            parts = []
            if fuzzy:
                r = controller_for(params).weight_rate(eps, lv.s)
                parts += [r * lv.phi_f, r * lv.phi_g]
            if measured:
                parts.append([zdot])
            return np.concatenate(parts) if parts else np.zeros(0)

        def outfcn(t, xc, uin, params):
            lv, eps, _, _ = evaluate(t, xc, uin, params)
            return [lv.u, lv.s, lv.e, lv.edot] + ([eps] if fuzzy else [])

    return control.nlsys(updfcn, outfcn, inputs=inputs, outputs=outputs, states=states,
                         dt=0 if dt is None else dt, name=name or f"{controller.name}{tag}")
