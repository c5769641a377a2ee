"""Peers of the compiled loop for ``fvsafc bench``: the same closed loop run by other tools.

- :func:`careful_nlsys` -- python-control as a careful user writes the loop: a discrete-time
  ``control.nlsys`` at the control period whose update integrates the plant over the period by
  RK4 (one step per period, as the simulator) and keeps the delay history *outside* the state,
  in the closure; the state is the plant state, the weights, the filter states and the held
  control (332 numbers for Example 1). The law and adaptive law are the numpy/sympy ones of
  :class:`fvsafc.simulation.reference_controller.ReferenceController`, the basis a plain numpy
  one shared between loops (:func:`numpy_bases`).
- :func:`bench_peers` -- times it, the plain-Python reference simulator
  (the loop of :func:`fvsafc.simulation.reference_sim.reference_simulate`, without its set-up)
  and, if installed, jitcdde
  (:func:`fvsafc.benchmarks.jitcdde_peer.run_jitcdde`) over short horizons scaled per step,
  with the largest deviation of the tracking error e from the compiled loop's over the horizon.
"""

from __future__ import annotations

import time

import numpy as np

from fvsafc.simulation.reference_sim import ReferenceLoop

__all__ = ["careful_nlsys", "bench_peers", "numpy_bases", "PEER_REPEATS"]

#: Runs of the python-control and reference peers, the best taken.
PEER_REPEATS = 3


def numpy_bases(loop: ReferenceLoop) -> None:
    """Give the loop's controllers the fuzzy basis (5)-(7) a user writing for speed writes.

    Gaussian memberships ``exp(-((z - c)/w)^2 / 2)``, normalised per input, and the full grid by
    outer products, in numpy; a basis a loop shares with another (same sets, same inputs) is
    computed once per step. :meth:`FuzzyBasis.evaluate` instead takes care far from the sets
    (a softmax of exact log-ratios) at several times the cost; on the peers' runs the two
    agree to about 3e-16.

    Parameters
    ----------
    loop : ReferenceLoop
        Its controllers' ``bases`` are replaced (the reference simulator keeps its own).
    """
    last: dict = {}

    def phi(basis, z: np.ndarray) -> np.ndarray:
        key = (id(basis), z.tobytes())
        if key not in last:
            d = (z[:, None] - basis.centres) / basis.widths
            mu = np.exp(-0.5 * d * d)
            p = mu / mu.sum(axis=1, keepdims=True)
            out = p[0]
            for row in p[1:]:
                out = np.multiply.outer(out, row).ravel()
            if len(last) > 8:
                last.clear()
            last[key] = out
        return last[key]

    for rc in loop.loops:
        c = rc.controller
        if not c.uses_fuzzy:
            continue
        f_in, g_in = list(c.f_inputs), list(c.g_inputs)

        def bases(x, x_tau, c=c, f_in=f_in, g_in=g_in):
            return (phi(c.basis_f, np.asarray(x, dtype=float)[f_in]),
                    phi(c.basis_g, np.asarray(x_tau, dtype=float)[g_in]))

        rc.bases = bases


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
    numpy_bases(loop)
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

    # Best of PEER_REPEATS, as ours is a best of several: a single run of a peer varied by up
    # to 50 % on a shared machine.
    best = np.inf
    for _ in range(PEER_REPEATS):
        sys, x0, timepts = careful_nlsys(plant, controllers, horizon, dt=dt)
        start = time.perf_counter()
        resp = control.input_output_response(sys, timepts, 0.0, x0)
        best = min(best, time.perf_counter() - start)
    record("python_control", best, len(timepts),
           np.asarray(resp.outputs).reshape(plant.n_loops, -1).T)
    out["python_control_states"] = int(sys.nstates)

    # The loop alone, as ours and python-control's are timed: its set-up (lambdifying the
    # plant and the laws, about 70 ms) happens before.
    best = np.inf
    for _ in range(PEER_REPEATS):
        loop = ReferenceLoop(plant, controllers, horizon, dt=dt)
        st = loop.initial_state()
        e = np.zeros((loop.n_steps, plant.n_loops))
        start = time.perf_counter()
        for k in range(loop.n_steps):
            e[k] = [o.e for o in loop.step(st).loops]
        best = min(best, time.perf_counter() - start)
    record("reference", best, loop.n_steps, e)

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
