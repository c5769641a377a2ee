"""The simulator's plant with the compiled C controller in the loop.

:func:`plant_stepper` compiles the simulator's loop module
(:func:`fvsafc.simulation.compiled.loop_source`: plant (1) through its callbacks, delay history,
RK4) with the text of :mod:`fvsafc.deploy.plant_template` appended, which splits the simulator's
control step at the controller. :func:`run_closed_loop` then steps the plant under the C library's
``fvsafc_step``, called once per control period with what the simulator's controller reads
(measured state, delayed states, references, lumped f + g + d), and records the traces the
simulator records. The tables (delays, disturbances, coefficient variation and noise, history)
come from the simulator's own setup functions with the same seed. Without a controller, under
the simulator's recorded u, the same run only records those inputs (:func:`harness_inputs`):
what the simulator's controller read at every step, for a harness of one's own.
:func:`mirror` steps the simulator's controllers, in plain Python, on the inputs a C closed
loop recorded: the two controllers compared on the C's own trajectory.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from fvsafc.codegen import loader
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.deploy.c_build import CController
from fvsafc.model.plant import Plant
from fvsafc.simulation.compiled import loop_source, plant_module
from fvsafc.simulation.delay_history import history_buffers
from fvsafc.simulation.delay_tables import time_tables
from fvsafc.simulation.reference_controller import ReferenceController
from fvsafc.simulation.setup import (
    control_grid,
    random_streams,
    reference_table,
    scenario_tables,
)

__all__ = ["TEMPLATE_PATH", "plant_stepper", "run_closed_loop", "harness_inputs", "mirror",
           "TRACES", "INPUTS", "MIRRORED"]

#: The plant half of the control step, read as text (never imported).
TEMPLATE_PATH = Path(__file__).with_name("plant_template.py")

#: Traces recorded per control step and loop (``x`` is per state).
TRACES = ("u", "s", "e", "edot", "fhat", "ghat", "eps", "v_norm")
#: The arguments of ``fvsafc_step`` that carry the plant's signals, per control step.
INPUTS = ("x", "x_tau", "ref", "lumped")
#: Traces :func:`mirror` gives per control step and loop.
MIRRORED = ("u", "s", "fhat", "ghat", "eps", "v_norm")

_MODULES: dict[str, object] = {}


def plant_stepper(plant: Plant):
    """:func:`controller_inputs` and :func:`plant_period` on ``plant``.

    The two functions are appended to the simulator's loop module, which is the same for every
    plant (generated once per content, cached on disk); the plant enters as its callbacks
    (:func:`fvsafc.simulation.compiled.plant_module`), so a new plant compiles only its f and g.

    Parameters
    ----------
    plant : Plant
        The plant (1).

    Returns
    -------
    object
        With ``controller_inputs`` and ``plant_period`` of :mod:`fvsafc.deploy.plant_template`,
        taking their arguments after the callbacks.
    """
    source = loop_source() + "\n\n" + TEMPLATE_PATH.read_text(encoding="utf-8")
    if source not in _MODULES:
        _MODULES[source] = loader.load_module("deploy", source)
    loop = plant_module(plant)
    return SimpleNamespace(controller_inputs=loop.bind(_MODULES[source].controller_inputs),
                           plant_period=loop.bind(_MODULES[source].plant_period))


def run_closed_loop(plant: Plant, controllers: Sequence[LoopController],
                    ctrl: CController | None, weights: np.ndarray, *, t_final: float,
                    dt: float = 1e-3, substeps: int = 1, seed: int = 0,
                    divergence_bound: float = 1e6, drive: np.ndarray | None = None) -> dict:
    """Run the plant under the C controller, with the tables of :func:`simulate` for ``seed``.

    With ``drive`` (the simulator's u trace) the plant receives those controls instead of the
    C controller's: the plant then retraces the simulator's run and the C controller, still
    stepped every period, sees exactly the simulator controller's inputs (a shadow run, which
    compares the two controllers without the closed loop's amplification of round-off).
    Without ``ctrl`` (``drive`` then required) nothing is stepped: the run records those
    inputs alone, in double precision.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        The loops the library was generated from (their references are tabulated here).
    ctrl : CController or None
        The compiled library (double or float build), or None to record the inputs only.
    weights : ndarray (n_loops, 2, N)
        Initial weights, as passed to :func:`fvsafc.simulation.simulator.simulate`.
    t_final, dt, substeps, seed, divergence_bound
        As in :func:`fvsafc.simulation.simulator.simulate` (constant history).
    drive : ndarray (n_steps, n_loops), optional
        Controls applied to the plant instead of the C controller's (shadow run); the run
        stops where ``drive`` ends.

    Returns
    -------
    dict
        ``code`` (0 ok, 1 diverged or non-finite u, 2 delay lookup failed), ``steps`` (control
        steps recorded), the traces of :data:`TRACES` (n_steps, n_loops; zeros without
        ``ctrl``) and ``x`` (n_steps, n_states), and the recorded controller inputs
        ``inputs`` (:data:`INPUTS` per step, in the build's dtype) for the timing harness.

    Raises
    ------
    ValueError
        Without ``ctrl`` and without ``drive``.
    """
    if ctrl is None and drive is None:
        raise ValueError("run_closed_loop: without a controller, drive (the u to apply) is "
                         "required")
    n_steps, h = control_grid(t_final, dt, substeps)
    # As the simulator: tau = 0 is an ordinary ODE term, and the loop's g-estimator reads the
    # current state, as the header asks of x_tau (x(t_k - 0)).
    g_now = plant.delay_free
    plant = plant.sampled_data_form(h)
    tautab, dtab, n_hist = time_tables(plant, t_final, h, 2 * n_steps * substeps + 1)
    _, rng_var, rng_noise = random_streams(seed)
    ref = reference_table(controllers, n_steps, dt)
    ptab, p_stride, dntab, dn_stride = scenario_tables(plant, n_steps, dt, rng_var, rng_noise)
    n_nodes = n_hist + n_steps * substeps + 1
    xs, dr, dl, x_init = history_buffers("constant", np.array(plant.x0), h, n_hist, n_nodes)
    x = x_init.copy()
    n_loops, n_x = plant.n_loops, plant.n_states
    mod = plant_stepper(plant)
    xt, xt_mid = np.zeros((n_loops, n_x)), np.zeros((n_loops, n_x))
    gd, gd_mid, acc = np.zeros(n_loops), np.zeros(n_loops), np.zeros(n_loops)
    fail = np.full(4, -1, np.int64)
    fail_value = np.full(2, np.nan)
    tables = (tautab, dtab, ptab, p_stride, dntab, dn_stride)
    dtype = ctrl.dtype if ctrl is not None else np.float64
    rec = {name: np.zeros((n_steps, n_loops)) for name in TRACES}
    rec["x"] = np.zeros((n_steps, n_x))
    inputs = {"x": np.zeros((n_steps, n_x), dtype),
              "x_tau": np.zeros((n_steps, n_loops, n_x), dtype),
              "ref": np.ascontiguousarray(ref, dtype),
              "lumped": np.zeros((n_steps, n_loops), dtype)}
    u_c = np.zeros(n_loops, dtype)
    u = np.zeros(n_loops)
    if ctrl is not None:
        ctrl.init(weights, x)
    code, k = 0, 0
    for k in range(n_steps):
        code = mod.controller_inputs(k, x, substeps, n_hist, h, xs, dr, dl, *tables, xt, gd,
                                     acc, fail, fail_value)
        if code:
            break
        inputs["x"][k] = x
        inputs["x_tau"][k] = xt
        for i in range(n_loops):
            if g_now[i]:
                inputs["x_tau"][k, i] = x
        inputs["lumped"][k] = acc
        rec["x"][k] = x
        if ctrl is not None:
            code = ctrl.step(inputs["x"][k].ctypes.data, inputs["x_tau"][k].ctypes.data,
                             inputs["ref"][k].ctypes.data, inputs["lumped"][k].ctypes.data,
                             u_c.ctypes.data)
            for name in TRACES:
                rec[name][k] = ctrl.views[name]
        if code:
            code = 1    # the controller's failure: a non-finite control (2: input, the same)
            k += 1
            break
        if drive is None:
            u[:] = u_c
        elif k < len(drive):
            u[:] = drive[k]
        else:
            k += 1
            break
        code = mod.plant_period(k, x, u, substeps, n_hist, h, xs, dr, dl, *tables, xt, gd,
                                xt_mid, gd_mid, acc, divergence_bound, fail, fail_value)
        if code:
            k += 1
            break
    else:
        k = n_steps
    return {"code": int(code), "steps": int(k), **rec, "inputs": inputs}


def harness_inputs(plant: Plant, controllers: Sequence[LoopController], result, *,
                   t_final: float | None = None,
                   divergence_bound: float = 1e6) -> dict[str, np.ndarray]:
    """The arguments of ``fvsafc_init`` and ``fvsafc_step`` at every step of a simulator run.

    The check's shadow run without a controller (:func:`run_closed_loop` with ``drive`` the
    run's u and no ``ctrl``): the plant under the recorded u retraces the run, and the signals
    the simulator's controller read are recorded as the check passes them to the C library.

    Parameters
    ----------
    plant : Plant
        The plant (1) of the run.
    controllers : sequence of LoopController
        The run's loops (their references are tabulated).
    result : SimResult
        The run, of :func:`fvsafc.simulation.simulator.simulate` with the constant history
        (its ``dt``, ``substeps``, ``seed`` and initial weights are used).
    t_final : float, optional
        The horizon the run was asked for (s), which sets its tables; by default the run's
        own ``t_final``.
    divergence_bound : float
        As given to :func:`~fvsafc.simulation.simulator.simulate`.

    Returns
    -------
    dict of str to ndarray
        ``v0`` (n_loops, 2, N), and per step of the run ``x`` (n, n_states), ``x_tau``
        (n, n_loops, n_states), ``ref`` (n, n_loops, 3), ``lumped`` (n, n_loops): float64,
        C-contiguous; row k of each, flattened in C order, is the array step k passes.

    Raises
    ------
    ParameterError
        If the run holds no initial weights or no horizon, or the replay does not retrace the
        run's states to the bit (another history, plant or seed than the run's).
    """
    horizon = t_final if t_final is not None else getattr(result, "t_final", None)
    if getattr(result, "weights", None) is None or horizon is None:
        raise ParameterError("harness inputs need the run's initial weights and horizon (a "
                             "SimResult of fvsafc.simulation.simulator.simulate)")
    n = len(result.t)
    run = run_closed_loop(plant, controllers, None, result.weights, t_final=horizon,
                          dt=result.dt, substeps=result.substeps, seed=result.seed,
                          divergence_bound=divergence_bound,
                          drive=np.asarray(result.u, float).reshape(n, -1))
    if run["steps"] < n or not np.array_equal(run["x"][:n], result.x):
        raise ParameterError(f"harness inputs: the plant under the run's u left the run's "
                             f"states (replayed {min(run['steps'], n)} of {n} steps); the run "
                             f"must be simulate()'s with the constant history, this plant and "
                             f"seed {result.seed}")
    out = {"v0": np.ascontiguousarray(result.weights, float)}
    out |= {name: np.ascontiguousarray(run["inputs"][name][:n]) for name in INPUTS}
    return out


def mirror(controllers: Sequence[LoopController], weights: np.ndarray, run: dict, *,
           dt: float) -> dict[str, np.ndarray]:
    """The simulator's controllers stepped on the inputs a C closed loop recorded.

    Each loop's :class:`~fvsafc.simulation.reference_controller.ReferenceController` (the
    surface (2), law (15) and adaptive law (14) lambdified from the derivation, the basis (10)
    evaluated exactly) reads at step k what ``fvsafc_step`` read: the state, the delayed
    states, the references and the lumped f + g + d of ``run``, and for the measured eps the
    control held over the previous period, which in a closed loop is the C's own u. Its
    weights and filter states evolve from ``weights`` and ``x0`` as the C's do. The
    controllers are thereby compared on the C closed loop's own trajectory, wherever round-off
    or an error of the C has taken it away from the simulator's.

    Parameters
    ----------
    controllers : sequence of LoopController
        The loops the library was generated from.
    weights : ndarray (n_loops, 2, N)
        Initial weights, as given to ``fvsafc_init``.
    run : dict
        Of :func:`run_closed_loop` with a controller: its ``inputs``, ``u`` and ``steps``.
    dt : float
        Control period (s).

    Returns
    -------
    dict of str to ndarray
        The traces of :data:`MIRRORED`, (steps, n_loops) each.
    """
    loops = [ReferenceController(c, i) for i, c in enumerate(controllers)]
    n, inputs = run["steps"], {name: np.asarray(run["inputs"][name], float) for name in INPUTS}
    v = np.array(weights, float)
    z = [float(inputs["x"][0][2 * i + 1]) for i in range(len(loops))] if n else []
    held = np.zeros(len(loops))
    out = {name: np.zeros((n, len(loops))) for name in MIRRORED}
    for k in range(n):
        for i, loop in enumerate(loops):
            o = loop.step(k * dt, inputs["x"][k], inputs["x_tau"][k, i],
                          v[i] if loop.controller.uses_fuzzy else None, z[i], float(held[i]),
                          float(inputs["lumped"][k, i]), dt, ref=inputs["ref"][k, i])
            for name in MIRRORED:
                out[name][k, i] = getattr(o, name)
            if o.v is not None:
                v[i] = o.v
            z[i] = o.z
        held = run["u"][k]
    return out
