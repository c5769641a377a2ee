# ruff: noqa: F821 -- names of the generated header this text is appended to (see below).
"""FROZEN: the compiled loop as it was before issue 16 (array views, reference counted).

Kept unchanged as the oracle of tests/test_loop_bit_identity.py: the allocation-free loop of
fvsafc/simulation/loop_template.py must give the same bits. Do not edit the loop. Only its
interface follows the driver's: run takes the record-low arrays of the new loop and marks them
unused (n_rec = -1), so the driver replays every case here and the test compares the new
loop's records against these replays; the batch calls run once per case (run_batch is gone).

The compiled closed loop (22): plant (1) by RK4, control law (15), adaptive law (14).

This file is never imported. :func:`fvsafc.simulation.compiled.module_source` reads its text
and appends it to the functions generated for one plant; numba compiles the result. The
generated part defines the names used here without a definition:

- ``N_LOOPS``, ``N_X``: number of loops and of states;
- ``accel_current(t, x, p, out)``: f_i(x, t) of every loop, printed from the plant;
- ``accel_delayed(t, xt, p, out)``: g_i(x(t - tau_i(t)), t), row i of ``xt`` holding loop i's
  delayed state;
- ``law_dispatch(law_id, e, edot, fhat, ghat, xdd, sp, rp) -> (s, u)``: surface (2) and control
  law (15) by code, and ``adaptive_rate(eps, lambda1, lambda2, alpha1, alpha2)``, the rate of
  the adaptive law (14), printed from the symbolic derivation;
- ``MET_<NAME>`` and ``N_STREAMS``: the columns of the metric accumulators ``met``, one per
  entry of :data:`fvsafc.simulation.metrics.STREAMS`.

Return codes of :func:`run` are those of :data:`fvsafc.simulation.result.STATUSES`.
"""
import math

import numpy as np
from numba import njit

from fvsafc.control.adaptive_law import estimate, update_weights
from fvsafc.control.fuzzy_kernels import basis_into
from fvsafc.simulation.delay_history import hermite_into


@njit(cache=True, inline="always", error_model="numpy")
def delayed_part(jh, tq, p, dn, tautab, dtab, t_start, h, xs, dr, dl, n_valid, xt, gd):
    """Delayed states x(tq - tau_i(tq)) and g_i + d_i at tq = jh * h / 2.

    tau_i and the deterministic d_i depend on time only and are tabulated at the half-step
    times (exact values, no interpolation).

    Parameters
    ----------
    jh : int
        Half-step index of ``tq`` in ``tautab`` and ``dtab``.
    tq : float
        Stage time.
    p, dn : ndarray
        Plant coefficients and disturbance noise of the step.
    tautab, dtab : ndarray (n_half, N_LOOPS)
        Delays and deterministic disturbances at the half-step times.
    t_start, h : float
        Time of node 0 and node spacing.
    xs, dr, dl : ndarray (n_nodes, N_X)
        Stored states and one-sided derivatives.
    n_valid : int
        Nodes filled so far.
    xt : ndarray (N_LOOPS, N_X)
        Receives the delayed state of each loop.
    gd : ndarray (N_LOOPS,)
        Receives g_i + d_i.

    Returns
    -------
    int
        -1, or the loop whose lookup left the stored history.
    """
    for i in range(N_LOOPS):
        if not hermite_into(tq - tautab[jh, i], t_start, h, xs, dr, dl, n_valid, xt[i]):
            return i
    accel_delayed(tq, xt, p, gd)
    for i in range(N_LOOPS):
        gd[i] += dtab[jh, i] + dn[i]
    return -1


@njit(cache=True, inline="always", error_model="numpy")
def rhs(tq, x, u, p, gd, acc, dx):
    """Plant (1): x_2i' = x_2i+1, x_2i+1' = f_i(x) + [g_i(x(t - tau_i)) + d_i] + u_i.

    Parameters
    ----------
    tq : float
        Stage time.
    x : ndarray (N_X,)
        Stage state.
    u : ndarray (N_LOOPS,)
        Held controls.
    p : ndarray
        Plant coefficients.
    gd : ndarray (N_LOOPS,)
        g_i + d_i at the stage time.
    acc : ndarray (N_LOOPS,)
        Scratch for f_i.
    dx : ndarray (N_X,)
        Receives the derivative.

    Returns
    -------
    None
    """
    accel_current(tq, x, p, acc)
    for i in range(N_LOOPS):
        dx[2 * i] = x[2 * i + 1]
        dx[2 * i + 1] = acc[i] + gd[i] + u[i]


@njit(cache=True, error_model="numpy")
def run(x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride, dntab,
        dn_stride,
        law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
        f_idx, g_idx, f_src, g_src, g_now, cf, wf, cg, wg, v, band, layer, bound, tail_step,
        store, stop_in_layer, tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn, met,
        fail, fail_value, rec_s, rec_k, n_rec):
    """One closed-loop run (22): surfaces (2), control law (15), adaptive law (14), plant (1).

    Parameters
    ----------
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
        Band of each loop's settle and entry streams (one per loop: the only change since
        this loop was frozen).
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

    Returns
    -------
    int
        0 (ok), 1 (diverged) or 2 (delay lookup failed).
    """
    # Interface only: this loop keeps no record lows, so the driver replays every case.
    for i in range(n_rec.shape[0]):
        n_rec[i] = -1
    h = dt / n_sub
    t_start = -n_hist * h
    n_in = f_idx.shape[1]
    n_rules = v.shape[2]
    n_sets = cf.shape[2]
    phif = np.zeros((N_LOOPS, n_rules))
    phig = np.zeros((N_LOOPS, n_rules))
    work = np.zeros((n_in, n_sets))
    zf = np.zeros(n_in)
    zg = np.zeros(n_in)
    xt = np.zeros((N_LOOPS, N_X))
    acc = np.zeros(N_LOOPS)
    gd = np.zeros(N_LOOPS)
    gd_mid = np.zeros(N_LOOPS)
    xt_mid = np.zeros((N_LOOPS, N_X))
    u = np.zeros(N_LOOPS)
    u_prev = np.zeros(N_LOOPS)
    zflt = np.zeros(N_LOOPS)
    k1 = np.zeros(N_X)
    k2 = np.zeros(N_X)
    k3 = np.zeros(N_X)
    k4 = np.zeros(N_X)
    xtmp = np.zeros(N_X)
    for i in range(N_LOOPS):
        zflt[i] = x[2 * i + 1]
    for k in range(n_steps):
        idx = n_hist + k * n_sub
        # Node times from node indices, so the same instant is always the same float.
        tk = (idx - n_hist) * h
        p = ptab[k * p_stride]
        dn = dntab[k * dn_stride]
        # The delayed states at t_k were looked up at the end of the previous step (same query,
        # same stored data). g + d is re-evaluated when this step's coefficients or noise
        # differ from the previous step's, so k1 and the oracle eps use the values of step k.
        if k == 0:
            bad = delayed_part(0, tk, p, dn, tautab, dtab, t_start, h, xs, dr, dl, idx + 1,
                               xt, gd)
            if bad >= 0:
                fail[0] = 2
                fail[1] = k
                fail[2] = bad
                fail[3] = 0
                fail_value[0] = tk - tautab[0, bad]
                fail_value[1] = tk
                return 2
        elif p_stride != 0 or dn_stride != 0:
            jk = 2 * (idx - n_hist)
            accel_delayed(tk, xt, p, gd)
            for i in range(N_LOOPS):
                gd[i] += dtab[jk, i] + dn[i]
        # f at t_k: the last stage of the previous step computed it at the same state, time and
        # coefficients, unless the coefficients change from step to step.
        if k == 0 or p_stride != 0:
            accel_current(tk, x, p, acc)
        for i in range(N_LOOPS):
            acc[i] += gd[i]
        for i in range(N_LOOPS):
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
                    basis_into(zf, cf[i], wf[i], phif[i], work)
                if gi == i:
                    # x(t_k - tau_i(t_k)); a delay-free loop's is x(t_k) itself (its lookup,
                    # at the step h, only serves the plant's machinery).
                    for j in range(n_in):
                        zg[j] = x[g_idx[i, j]] if g_now[i] else xt[i, g_idx[i, j]]
                    basis_into(zg, cg[i], wg[i], phig[i], work)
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
            # Euler step of the adaptive law: v <- v + dt v'.
            nv = 0.0
            if ak == 1:
                step = -dt * adaptive_rate(eps, adapt_p[i, 0], adapt_p[i, 1], adapt_p[i, 2],
                                           adapt_p[i, 3])
                nv = (update_weights(v[i, 0], phif[fi], step)
                      + update_weights(v[i, 1], phig[gi], step))
            elif ak == 2:
                step = dt * adapt_p[i, 0] * s
                nv = (update_weights(v[i, 0], phif[fi], step)
                      + update_weights(v[i, 1], phig[gi], step))
            u[i] = ui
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
            for i in range(N_LOOPS):
                if met[i, MET_FIRST_IN_LAYER] < 0:
                    entered = False
            if entered:
                return 0
        if store:
            for m in range(N_X):
                tr_x[k, m] = x[m]
        for i in range(N_LOOPS):
            dr[idx, 2 * i] = x[2 * i + 1]
            dr[idx, 2 * i + 1] = acc[i] + u[i]
        for j in range(n_sub):
            n0 = idx + j
            t0 = (n0 - n_hist) * h
            # Delayed lookups depend on the stage time only: one at t0 + h/2, one at t0 + h.
            jh = 2 * (n0 - n_hist)
            tq = t0 + 0.5 * h
            jq = jh + 1
            bad = delayed_part(jq, tq, p, dn, tautab, dtab, t_start, h, xs, dr, dl,
                               n0 + 1, xt_mid, gd_mid)
            t1 = (n0 + 1 - n_hist) * h
            if bad < 0:
                tq = t1
                jq = jh + 2
                bad = delayed_part(jq, t1, p, dn, tautab, dtab, t_start, h, xs, dr,
                                   dl, n0 + 1, xt, gd)
            if bad >= 0:
                fail[0] = 2
                fail[1] = k
                fail[2] = bad
                fail[3] = jq
                fail_value[0] = tq - tautab[jq, bad]
                fail_value[1] = tq
                return 2
            for m in range(N_X):
                k1[m] = dr[n0, m]
                xtmp[m] = x[m] + 0.5 * h * k1[m]
            rhs(t0 + 0.5 * h, xtmp, u, p, gd_mid, acc, k2)
            for m in range(N_X):
                xtmp[m] = x[m] + 0.5 * h * k2[m]
            rhs(t0 + 0.5 * h, xtmp, u, p, gd_mid, acc, k3)
            for m in range(N_X):
                xtmp[m] = x[m] + h * k3[m]
            rhs(t1, xtmp, u, p, gd, acc, k4)
            for m in range(N_X):
                x[m] += h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
                xs[n0 + 1, m] = x[m]
            # Left derivative at the new node (u still held); it is the next right one too.
            rhs(t1, x, u, p, gd, acc, k1)
            for m in range(N_X):
                dl[n0 + 1, m] = k1[m]
                dr[n0 + 1, m] = k1[m]
        for m in range(N_X):
            if not (abs(x[m]) <= bound):
                fail[0] = 1
                fail[1] = k + 1
                fail[2] = m // 2
                fail[3] = m
                fail_value[0] = x[m]
                return 1
        for i in range(N_LOOPS):
            u_prev[i] = u[i]
    return 0
