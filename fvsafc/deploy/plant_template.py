# ruff: noqa: F821 -- names of the simulator module this text is appended to (see below).
"""The plant half of the simulator's control step, for a closed loop with an outside controller.

This file is never imported. :func:`fvsafc.deploy.closed_loop.plant_stepper` appends its text
to the simulator module of a plant (:func:`fvsafc.simulation.compiled.module_source`), so the
functions below call that module's own ``delayed_part``, ``rhs``, ``accel_current`` and
``accel_delayed`` (plant (1), cubic-Hermite delay history, RK4). They split
:func:`fvsafc.simulation.loop_template.run` at the controller: :func:`controller_inputs` is the
part of step k before the control laws, :func:`plant_period` the part after them, statement
for statement, so that a controller called between the two (the C library) sees what the
compiled loop's controller sees and the plant receives its u as the simulator's would.
"""
import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def controller_inputs(k, x, n_sub, n_hist, h, xs, dr, dl, tautab, dtab, ptab, p_stride, dntab,
                      dn_stride, xt, gd, acc, fail, fail_value):
    """Delayed states ``xt`` and lumped ``acc = f + g + d`` at t_k, as :func:`run` forms them.

    Parameters
    ----------
    k : int
        Control step.
    x : ndarray (N_X,)
        State at t_k.
    n_sub, n_hist, h
        RK4 steps per period, history intervals, RK4 step.
    xs, dr, dl : ndarray (n_nodes, N_X)
        History nodes and one-sided derivatives.
    tautab, dtab, ptab, p_stride, dntab, dn_stride
        Tables of :func:`run`.
    xt : ndarray (N_LOOPS, N_X)
        Delayed states; on entry those of the previous step's last lookup.
    gd, acc : ndarray (N_LOOPS,)
        g + d and f carried from the previous step; ``acc`` receives f + g + d.
    fail, fail_value : ndarray
        Failure record, as in :func:`run`.

    Returns
    -------
    int
        0, or 2 if the delayed lookup at t_0 left the history.
    """
    t_start = -n_hist * h
    idx = n_hist + k * n_sub
    tk = (idx - n_hist) * h
    p = ptab[k * p_stride]
    dn = dntab[k * dn_stride]
    if k == 0:
        bad = delayed_part(0, tk, p, dn, tautab, dtab, t_start, h, xs, dr, dl, idx + 1, xt, gd)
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
    if k == 0 or p_stride != 0:
        accel_current(tk, x, p, acc)
    for i in range(N_LOOPS):
        acc[i] += gd[i]
    return 0


@njit(cache=True, error_model="numpy")
def plant_period(k, x, u, n_sub, n_hist, h, xs, dr, dl, tautab, dtab, ptab, p_stride, dntab,
                 dn_stride, xt, gd, xt_mid, gd_mid, acc, bound, fail, fail_value):
    """Integrate the plant over control period k under the held ``u``, as :func:`run` does.

    Parameters
    ----------
    k : int
        Control step.
    x : ndarray (N_X,)
        State at t_k; receives the state at t_k+1.
    u : ndarray (N_LOOPS,)
        Controls of step k (zero-order hold).
    n_sub, n_hist, h, xs, dr, dl, tautab, dtab, ptab, p_stride, dntab, dn_stride
        As in :func:`controller_inputs`.
    xt, gd : ndarray
        Receive the delayed states and g + d at t_k+1 (the next step's inputs).
    xt_mid, gd_mid : ndarray
        Scratch for the midpoint lookups.
    acc : ndarray (N_LOOPS,)
        f + g + d at t_k on entry; f at t_k+1 on return.
    bound : float
        Divergence bound on |x|.
    fail, fail_value : ndarray
        Failure record, as in :func:`run`.

    Returns
    -------
    int
        0 (ok), 1 (diverged) or 2 (delay lookup failed).
    """
    t_start = -n_hist * h
    idx = n_hist + k * n_sub
    p = ptab[k * p_stride]
    dn = dntab[k * dn_stride]
    k1 = np.zeros(N_X)
    k2 = np.zeros(N_X)
    k3 = np.zeros(N_X)
    k4 = np.zeros(N_X)
    xtmp = np.zeros(N_X)
    for i in range(N_LOOPS):
        dr[idx, 2 * i] = x[2 * i + 1]
        dr[idx, 2 * i + 1] = acc[i] + u[i]
    for j in range(n_sub):
        n0 = idx + j
        t0 = (n0 - n_hist) * h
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
    return 0
