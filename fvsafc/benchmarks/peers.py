"""Peers of the compiled loop for ``fvsafc bench``: the same closed loop run by other tools.

- :func:`careful_nlsys` -- python-control as a careful user writes the loop: a discrete-time
  ``control.nlsys`` at the control period whose update integrates the plant over the period by
  RK4 (one step per period, as the simulator) and keeps the delay history *outside* the state,
  in the closure; the state is the plant state, the weights, the filter states and the held
  control (332 numbers for Example 1). The law, basis and adaptive law are the numpy/sympy ones
  of :class:`fvsafc.simulation.reference_controller.ReferenceController`.
- :func:`bench_peers` -- times it, the plain-Python reference simulator
  (:func:`fvsafc.simulation.reference_sim.reference_simulate`) and, if installed, jitcdde
  (:func:`fvsafc.benchmarks.jitcdde_peer.run_jitcdde`) over short horizons scaled per step,
  with the largest deviation of the tracking error e from the compiled loop's over the horizon.
"""

from __future__ import annotations

import time

import numpy as np

from fvsafc.simulation.reference_sim import ReferenceLoop, reference_simulate

__all__ = ["careful_nlsys", "bench_peers"]


def careful_nlsys(plant, controllers, t_final: float, *, dt: float = 1e-3, seed: int = 0):
    """The closed loop as a small discrete-time ``control.nlsys``; history kept outside.

    Parameters
    ----------
    plant : Plant
        The plant.
    controllers : sequence of LoopController
        One per loop.
    t_final : float
        Horizon (s); sizes the seeded scenario tables as in ``simulate``.
    dt : float, optional
        Control period and sampling time (s); 1 ms by default.
    seed : int, optional
        Seed of the initial weights and scenario, as in ``simulate``; 0 by default.

    Returns
    -------
    tuple
        ``(sys, x0, timepts)``: the system (no inputs, outputs e of every loop), its initial
        state and the control instants, for ``control.input_output_response(sys, timepts, 0,
        x0)``.
    """
    import control

    loop = ReferenceLoop(plant, controllers, t_final, dt=dt, seed=seed)
    st = loop.initial_state()
    n_x, n = plant.n_states, plant.n_loops
    v_shape, v_size = st.v.shape, st.v.size
    held = {"k": -1, "ctl": None}

    def pack() -> np.ndarray:
        return np.concatenate([st.x, st.v.ravel(), st.z, st.u_prev])

    def at(t: float, x: np.ndarray):
        # input_output_response asks for the output, then the update, at the same (t, x): the
        # controllers run once per step. The history lives in st, not in x.
        k = int(round(t / dt))
        if held["k"] != k:
            st.k = k
            st.x = np.array(x[:n_x])
            st.v = np.array(x[n_x:n_x + v_size]).reshape(v_shape)
            st.z = np.array(x[n_x + v_size:n_x + v_size + n])
            st.u_prev = np.array(x[n_x + v_size + n:])
            held.update(k=k, ctl=loop.control(st))
        return held["ctl"]

    def updfcn(t, x, u, params):
        ctl = at(t, x)
        loop.advance(st, ctl)
        held["k"] = -1
        return pack()

    def outfcn(t, x, u, params):
        return np.array([o.e for o in at(t, x).loops])

    sys = control.nlsys(updfcn, outfcn, inputs=0, outputs=n, states=len(pack()), dt=dt,
                        name="fvsafc-careful")
    return sys, pack(), np.arange(loop.n_steps) * dt


def _deviation(e_peer: np.ndarray, e_ours: np.ndarray) -> float:
    m = min(len(e_peer), len(e_ours))
    return float(np.max(np.abs(np.asarray(e_peer)[:m] - np.asarray(e_ours)[:m])))


def bench_peers(plant, controllers, *, horizon: float = 0.5, t_final: float = 10.0,
                dt: float = 1e-3, ms_per_run: float, jitcdde_horizon: float = 0.0
                ) -> dict:
    """Time the peers over ``horizon``, scaled per step to ``t_final``; their accuracy.

    Parameters
    ----------
    plant, controllers
        The closed loop (Example 1 in the benchmark).
    horizon : float, optional
        Horizon (s) each peer actually runs; 0.5 s by default.
    t_final : float, optional
        Horizon (s) the times are scaled to; 10 s by default.
    dt : float, optional
        Control period (s); 1 ms by default.
    ms_per_run : float
        The compiled loop's time per ``t_final`` run, for the ratios.
    jitcdde_horizon : float, optional
        Horizon (s) of the jitcdde peer, which is far slower per step (0: not run, the
        default; also not run, with a note, when jitcdde is not installed).

    Returns
    -------
    dict
        For each peer ``<name>_ms_per_run`` (scaled), ``<name>_ratio`` (that / ours),
        ``<name>_max_abs_de`` (largest |e_peer - e_ours| over the horizon) and
        ``<name>_measured_s``; names ``python_control``, ``reference`` and ``jitcdde``;
        ``python_control_states``, ``jitcdde_build_s``, ``peer_horizon_s`` and ``peer_notes``.
    """
    import control

    from fvsafc.simulation.simulator import simulate

    n_full = int(round(t_final / dt))
    ours = simulate(plant, controllers, max(horizon, jitcdde_horizon), dt=dt).e
    out: dict = {"peer_horizon_s": float(horizon)}
    notes: list[str] = []

    def record(name: str, seconds: float, steps: int, e: np.ndarray) -> None:
        ms = 1e3 * seconds / steps * n_full
        out[f"{name}_ms_per_run"] = ms
        out[f"{name}_ratio"] = ms / ms_per_run
        out[f"{name}_max_abs_de"] = _deviation(e, ours)
        out[f"{name}_measured_s"] = seconds

    sys, x0, timepts = careful_nlsys(plant, controllers, horizon, dt=dt)
    start = time.perf_counter()
    resp = control.input_output_response(sys, timepts, 0.0, x0)
    record("python_control", time.perf_counter() - start, len(timepts),
           np.asarray(resp.outputs).reshape(plant.n_loops, -1).T)
    out["python_control_states"] = int(sys.nstates)

    start = time.perf_counter()
    ref = reference_simulate(plant, controllers, horizon, dt=dt)
    record("reference", time.perf_counter() - start, len(ref["t"]), ref["e"])

    if jitcdde_horizon > 0:
        try:
            from fvsafc.benchmarks.jitcdde_peer import run_jitcdde

            res = run_jitcdde(plant, controllers, jitcdde_horizon, dt=dt)
        except ImportError as exc:  # jitcdde is an optional extra
            notes.append(f"jitcdde peer not run: {exc}")
        else:
            record("jitcdde", res["seconds"], res["steps"], res["e"])
            out["jitcdde_build_s"] = res["build_s"]
            notes.append(res["note"])
    out["peer_notes"] = notes
    return out
