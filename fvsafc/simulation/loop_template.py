# ruff: noqa: F821 -- names of the generated header this text is appended to (see below).
"""The compiled closed loop (22): plant (1) by RK4, control law (15), adaptive law (14).

This file is never imported. :func:`fvsafc.simulation.compiled.loop_source` reads its text and
appends it to the generated law bindings and stream constants, once for every plant; numba
compiles the result. The generated part defines the names used here without a definition:

- ``law_dispatch(law_id, e, edot, fhat, ghat, xdd, sp, rp) -> (s, u)``: surface (2) and control
  law (15) by code, and ``adaptive_rate(eps, lambda1, lambda2, alpha1, alpha2)``, the rate of
  the adaptive law (14), printed from the symbolic derivation;
- ``MET_<NAME>`` and ``N_STREAMS``: the columns of the metric accumulators ``met``, one per
  entry of :data:`fvsafc.simulation.metrics.STREAMS`.

The plant enters as the addresses of two C callbacks of
:data:`fvsafc.simulation.plant_calls.ACCEL_SIGNATURE`, the first arguments of :func:`run`,
called by :func:`~fvsafc.simulation.plant_calls.call_plant`: ``fcur(t, x, p, out)``, f_i(x, t)
of every loop, and ``fdel(t, xt, p, out)``, g_i(x(t - tau_i(t)), t) with row i of ``xt``
holding loop i's delayed state, both printed from the plant
(:func:`fvsafc.simulation.compiled.plant_module`); the plant's half of a step is
:mod:`fvsafc.simulation.plant_step`. The numbers of loops and states are read off the
arrays, so this loop is compiled once for every plant.

Return codes of :func:`run` are those of :data:`fvsafc.simulation.result.STATUSES`.
"""
import math

import numpy as np
from numba import njit

from fvsafc.control.adaptive_law import add_scaled, estimate, update_weights
from fvsafc.control.fuzzy_kernels import basis_into_layout, layout_into
from fvsafc.simulation.plant_step import replay_period, step_inputs, step_plant


@njit(cache=True, error_model="numpy", nogil=True)
def run(fcur, fdel, x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride,
        dntab, dn_stride,
        law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
        f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg, v, band, layer, bound, tail_step,
        store, stop_in_layer, tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn, met,
        fail, fail_value, rec_s, rec_k, n_rec):
    """One closed-loop run (22): surfaces (2), control law (15), adaptive law (14), plant (1).

    Compiled without the GIL: a batch runs its cases on a pool of Python threads, one call
    each, with the same machine code as a traced run. A run of fewer steps is the exact prefix
    of the full run (same operations on the same data), which lets the driver replay a case up
    to a step.

    Parameters
    ----------
    fcur, fdel : int
        Addresses of the plant's callbacks of f_i and g_i (see the module docstring).
    x : ndarray (N_X,)
        State at t = 0; holds the last state computed on return.
    n_steps, n_sub : int
        Control steps to run and RK4 steps per control period.
    dt : float
        Control period.
    n_hist : int
        History intervals before t = 0.
    xs, dr, dl : ndarray (n_nodes, N_X)
        Node buffers, history filled.
    ref : ndarray (n_steps, N_LOOPS, 3)
        References and their derivatives at the control instants.
    tautab, dtab : ndarray
        Delays and deterministic disturbances at the half-step times.
    ptab, p_stride, dntab, dn_stride
        Coefficients and noise per step (stride 0: one shared row).
    law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf : ndarray
        Controller arrays of :func:`fvsafc.simulation.setup.loop_arrays`: law code, surface,
        reaching and adaptation parameters, eps source, filter time.
    f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg : ndarray
        Estimator inputs, reused bases, the loops whose g-estimator reads the current state
        (delay-free, 1) instead of the delayed one, fuzzy-set centres and widths (same source).
    v : ndarray (N_LOOPS, 2, N)
        Initial weights, updated in place.
    band : ndarray (N_LOOPS,)
        Band of each loop's settle and entry streams.
    layer : ndarray (N_LOOPS,)
        |s| threshold of the ``first_in_layer`` stream.
    bound : float
        Divergence bound on |x|.
    tail_step : int
        First step of the ``max_abs_eps_tail`` stream.
    store : bool
        Write the traces ``tr_*`` (n_steps rows).
    stop_in_layer : bool
        Return (0) at the first step where every loop has entered its ``layer``: the rest of
        the run cannot change ``first_in_layer``, which is all a replay wants.
    tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn : ndarray
        Traces.
    met : ndarray (N_LOOPS, N_STREAMS)
        Metric accumulators at their initial values.
    fail : ndarray of int (4,)
        On failure [code, step, loop, state index (-1: the control) or half-step index of the
        lookup].
    fail_value : ndarray (2,)
        On failure [offending value, unchanged] or [query time, stage time].
    rec_s, rec_k : ndarray (N_LOOPS, R), float and int32
        Receive the record lows of |s| of each loop, value and step, until |s| first enters
        the band: the first entry into any layer delta >= band is the first record <= delta,
        so the driver finds it once the run has given delta, without a second run.
    n_rec : ndarray of int (N_LOOPS,)
        Records written so far; -1 (on entry: do not record) once more than R were due.

    Returns
    -------
    int
        0 (ok), 1 (diverged) or 2 (delay lookup failed).
    """
    n_in = f_idx.shape[1]
    n_loops, n_rules = v.shape[0], v.shape[2]
    n_x = x.shape[0]
    n_sets = cf.shape[2]
    phif = np.zeros((n_loops, n_rules))
    phig = np.zeros((n_loops, n_rules))
    work = np.zeros((n_in, n_sets))
    zf = np.zeros(n_in)
    zg = np.zeros(n_in)
    xt = np.zeros((n_loops, n_x))
    xt_mid = np.zeros((n_loops, n_x))
    # Rows: acc, gd, gd_mid, u, u_prev, zflt (N_LOOPS each); k1, k2, k3, k4, xtmp, xkept
    # (N_X each).
    loops = np.zeros((6, n_loops))
    states = np.zeros((6, n_x))
    # The route of every basis input (equally spaced or general) and its constants, once per
    # run instead of on every call: basis_into_layout gives the bits of basis_into.
    layf = np.zeros((n_loops, cf.shape[1], 2))
    layg = np.zeros((n_loops, cg.shape[1], 2))
    for i in range(n_loops):
        if adapt_kind[i] != 0:
            layout_into(cf[i], wf[i], layf[i])
            layout_into(cg[i], wg[i], layg[i])
    return run_core(
        fcur, fdel, x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride,
        dntab, dn_stride, law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
        f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg, v, band, layer, bound, tail_step,
        store, stop_in_layer, tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn, met,
        fail, fail_value, rec_s, rec_k, n_rec, layf, layg, phif, phig, work, zf, zg, xt, xt_mid,
        loops[0], loops[1], loops[2], loops[3], loops[4], loops[5], states[0], states[1],
        states[2], states[3], states[4], states[5])


@njit(cache=True, error_model="numpy", _nrt=False)
def run_core(fcur, fdel, x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab,
             p_stride, dntab, dn_stride,
             law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
             f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg, v, band, layer, bound,
             tail_step, store, stop_in_layer, tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh,
             tr_vn, met, fail, fail_value, rec_s, rec_k, n_rec, layf, layg, phif, phig, work, zf,
             zg, xt, xt_mid, acc, gd, gd_mid, u, u_prev, zflt, k1, k2, k3, k4, xtmp, xkept):
    """Body of :func:`run` on caller-owned scratch: no allocation, no reference counting.

    Compiled with ``_nrt=False``: the loop creates array views (``v[i, 0]``, ``phif[fi]``,
    ``ptab[k * p_stride]`` ...) on every step, and with reference counting each costs atomic
    increments and decrements that took about half the time of a step. Without it the views
    are plain pointers into the caller's arrays, which outlive the call, and the compiler
    refuses any allocation here.

    Parameters
    ----------
    fcur, fdel, x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride
        As in :func:`run`.
    dntab
        As in :func:`run`.
    dn_stride, law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf
        As in :func:`run`.
    f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg, v, band, layer, bound, tail_step
        As in :func:`run`.
    store
        As in :func:`run`.
    stop_in_layer, tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn, met, fail
        As in :func:`run`.
    fail_value, rec_s, rec_k, n_rec
        As in :func:`run`.
    layf, layg : ndarray (N_LOOPS, n_in, 2), n_in of the f and g sets
        Routes of the f and g bases' inputs
        (:func:`fvsafc.control.fuzzy_kernels.basis_layout`).
    phif, phig : ndarray (N_LOOPS, N)
        Scratch: the bases of the f and g estimators of each loop.
    work : ndarray (n_in, n_sets)
        Scratch of :func:`fvsafc.control.fuzzy_kernels.basis_into_layout`.
    zf, zg : ndarray (n_in,)
        Scratch: the estimators' inputs.
    xt, xt_mid : ndarray (N_LOOPS, N_X)
        Scratch: delayed states at the step end and at its midpoint.
    acc, gd, gd_mid, u, u_prev, zflt : ndarray (N_LOOPS,)
        Scratch: f_i, g_i + d_i (end and midpoint), held and previous controls, filter state.
    k1, k2, k3, k4, xtmp : ndarray (N_X,)
        Scratch of the RK4 stages.
    xkept : ndarray (N_X,)
        Scratch: the non-finite state while its period is replayed.

    Returns
    -------
    int
        As :func:`run`.
    """
    h = dt / n_sub
    t_start = -n_hist * h
    n_in = f_idx.shape[1]
    n_loops, n_x = u.shape[0], x.shape[0]
    for m in range(n_x):
        # Already beyond the bound at t = 0: diverged there, not after the first step.
        if not (abs(x[m]) <= bound):
            fail[0] = 1
            fail[1] = 0
            fail[2] = m // 2
            fail[3] = m
            fail_value[0] = x[m]
            return 1
    for i in range(n_loops):
        zflt[i] = x[2 * i + 1]
    for k in range(n_steps):
        idx = n_hist + k * n_sub
        # Node times from node indices, so the same instant is always the same float.
        tk = (idx - n_hist) * h
        p = ptab[k * p_stride]
        dn = dntab[k * dn_stride]
        if step_inputs(fcur, fdel, k, idx, n_hist, tk, x, p, dn, p_stride, dn_stride, tautab,
                       dtab, t_start, h, xs, dr, dl, xt, gd, acc, fail, fail_value) != 0:
            return 2
        for i in range(n_loops):
            e = x[2 * i] - ref[k, i, 0]
            ed = x[2 * i + 1] - ref[k, i, 1]
            fh = 0.0
            gh = 0.0
            ak = adapt_kind[i]
            fi = f_src[i]
            gi = g_src[i]
            if ak != 0:
                # A basis identical to an earlier loop's (same sets, inputs, delay) is reused.
                if fi == i:
                    for j in range(n_in):
                        zf[j] = x[f_idx[i, j]]
                    basis_into_layout(zf, cf[i], wf[i], layf[i], phif[i], work)
                if gi == i:
                    # x(t_k - tau_i(t_k)); a delay-free loop's is x(t_k) itself (its lookup,
                    # at the step h, only serves the plant's machinery).
                    for j in range(n_in):
                        zg[j] = x[g_idx[i, j]] if g_now[i] else xt[i, g_idx[i, j]]
                    basis_into_layout(zg, cg[i], wg[i], layg[i], phig[i], work)
                fh = estimate(v[i, 0], phif[fi])
                gh = estimate(v[i, 1], phig[gi])
            s, ui = law_dispatch(law_id[i], e, ed, fh, gh, ref[k, i, 2], surf_p[i], reach_p[i])
            if eps_kind[i] == 0:
                lumped = acc[i]
            else:
                # Dirty derivative of the measured velocity: a = (q' - z)/Tf, z' = a.
                a_meas = (x[2 * i + 1] - zflt[i]) / tf[i]
                lumped = a_meas - u_prev[i]
                zflt[i] += dt * a_meas
            eps = fh + gh - lumped
            # Euler step of the adaptive law: v <- v + dt v'; ||v||^2 only for the trace.
            nv = 0.0
            if ak != 0:
                if ak == 1:
                    step = -dt * adaptive_rate(eps, adapt_p[i, 0], adapt_p[i, 1],
                                               adapt_p[i, 2], adapt_p[i, 3])
                else:
                    step = dt * adapt_p[i, 0] * s
                if store:
                    nv = (update_weights(v[i, 0], phif[fi], step)
                          + update_weights(v[i, 1], phig[gi], step))
                else:
                    add_scaled(v[i, 0], phif[fi], step)
                    add_scaled(v[i, 1], phig[gi], step)
            u[i] = ui
            # Record lows of |s| before the first entry into the band: a new low is strictly
            # below all earlier |s|, so the first sample inside any layer >= band is one.
            c = n_rec[i]
            if c >= 0 and met[i, MET_FIRST_IN_S] < 0 and (c == 0 or abs(s) < rec_s[i, c - 1]):
                if c < rec_s.shape[1]:
                    rec_s[i, c] = abs(s)
                    rec_k[i, c] = k
                    n_rec[i] = c + 1
                else:
                    n_rec[i] = -1
            # Streams of fvsafc.simulation.metrics.METRICS: sample indices, not times, so the
            # driver converts them with the same time grid the traces carry.
            met[i, MET_SUM_E2] += e * e
            met[i, MET_SUM_EDOT2] += ed * ed
            if abs(e) > band[i]:
                met[i, MET_LAST_OUT_E] = k
            if abs(ed) > band[i]:
                met[i, MET_LAST_OUT_EDOT] = k
            if abs(s) > band[i]:
                met[i, MET_LAST_OUT_S] = k
            if met[i, MET_FIRST_IN_E] < 0 and abs(e) <= band[i]:
                met[i, MET_FIRST_IN_E] = k
            if met[i, MET_FIRST_IN_EDOT] < 0 and abs(ed) <= band[i]:
                met[i, MET_FIRST_IN_EDOT] = k
            if met[i, MET_FIRST_IN_S] < 0 and abs(s) <= band[i]:
                met[i, MET_FIRST_IN_S] = k
            if met[i, MET_FIRST_IN_LAYER] < 0 and abs(s) <= layer[i]:
                met[i, MET_FIRST_IN_LAYER] = k
            if abs(ui) > met[i, MET_MAX_ABS_U]:
                met[i, MET_MAX_ABS_U] = abs(ui)
            if k > 0:
                met[i, MET_TV_U] += abs(ui - u_prev[i])
            met[i, MET_SUM_U2] += ui * ui
            if k >= tail_step and abs(eps) > met[i, MET_MAX_ABS_EPS_TAIL]:
                met[i, MET_MAX_ABS_EPS_TAIL] = abs(eps)
            if store:
                tr_u[k, i] = ui
                tr_s[k, i] = s
                tr_e[k, i] = e
                tr_ed[k, i] = ed
                tr_eps[k, i] = eps
                tr_fh[k, i] = fh
                tr_gh[k, i] = gh
                tr_vn[k, i] = math.sqrt(nv)
            if not math.isfinite(ui):
                fail[0] = 1
                fail[1] = k
                fail[2] = i
                fail[3] = -1
                fail_value[0] = ui
                return 1
        if stop_in_layer:
            entered = True
            for i in range(n_loops):
                if met[i, MET_FIRST_IN_LAYER] < 0:
                    entered = False
            if entered:
                return 0
        if store:
            for m in range(n_x):
                tr_x[k, m] = x[m]
        code = step_plant(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs,
                          dr, dl, xt, xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail,
                          fail_value, False)
        if code == 1 and not math.isfinite(fail_value[0]):
            # A NaN or inf spreads through the coupled states within the period, so the first
            # non-finite state need not be the loop that produced it: replay the period from
            # x(t_k) and name the first f_i or g_i that was not finite (the record is kept as
            # it is if none was: the arithmetic of the step overflowed). x is the run's last
            # state again afterwards.
            for m in range(n_x):
                xkept[m] = x[m]
            replay_period(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs,
                          dr, dl, xt, xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail,
                          fail_value)
            for m in range(n_x):
                x[m] = xkept[m]
        if code != 0:
            return code
        for i in range(n_loops):
            u_prev[i] = u[i]
    return 0
