"""The plant's half of a control step of the compiled loop: plant (1) by RK4, delayed lookups.

Functions inlined into :func:`fvsafc.simulation.loop_template.run` (and the deploy stepper of
:mod:`fvsafc.deploy.plant_template`). The plant enters as the addresses of two C callbacks
called by :func:`~fvsafc.simulation.plant_calls.call_plant`: ``fcur(t, x, p, out)``, f_i(x, t)
of every loop, and ``fdel(t, xt, p, out)``, g_i(x(t - tau_i(t)), t) with row i of ``xt``
holding loop i's delayed state. The generator digest follows this module through the
template's imports, so an edit here gives a new compiled loop.
"""

import math

from numba import njit

from fvsafc.simulation.delay_history import hermite_into
from fvsafc.simulation.plant_calls import call_plant

__all__ = ["CULPRIT_F", "CULPRIT_G", "first_nonfinite", "delayed_part", "rhs", "step_inputs",
           "step_plant", "replay_period"]

#: ``fail[3]`` of a non-finite state traced back to the plant function that produced it.
CULPRIT_F = -2
CULPRIT_G = -3


@njit(cache=True, inline="always", error_model="numpy")
def first_nonfinite(values, tq, kind, fail, fail_value):
    """Record the first non-finite f_i or g_i of a replayed period (see :func:`run_core`).

    Parameters
    ----------
    values : ndarray (N_LOOPS,)
        f_i or g_i + d_i of every loop at ``tq``.
    tq : float
        Stage time.
    kind : int
        ``CULPRIT_F`` or ``CULPRIT_G``.
    fail, fail_value : ndarray
        Failure record, as in :func:`run`: receives [loop, kind] and [value, tq].

    Returns
    -------
    bool
        A value was not finite.
    """
    for i in range(values.shape[0]):
        if not math.isfinite(values[i]):
            fail[2] = i
            fail[3] = kind
            fail_value[0] = values[i]
            fail_value[1] = tq
            return True
    return False


@njit(cache=True, inline="always", error_model="numpy")
def delayed_part(fdel, jh, tq, p, dn, tautab, dtab, t_start, h, xs, dr, dl, n_valid, xt, gd):
    """Delayed states x(tq - tau_i(tq)) and g_i + d_i at tq = jh * h / 2.

    tau_i and the deterministic d_i depend on time only and are tabulated at the half-step
    times (exact values, no interpolation).

    Parameters
    ----------
    fdel : int
        Address of the callback of g_i of every loop (see the module docstring).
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
    for i in range(xt.shape[0]):
        if not hermite_into(tq - tautab[jh, i], t_start, h, xs, dr, dl, n_valid, xt[i]):
            return i
    call_plant(fdel, tq, xt, p, gd)
    for i in range(xt.shape[0]):
        gd[i] += dtab[jh, i] + dn[i]
    return -1


@njit(cache=True, inline="always", error_model="numpy")
def rhs(fcur, tq, x, u, p, gd, acc, dx):
    """Plant (1): x_2i' = x_2i+1, x_2i+1' = f_i(x) + [g_i(x(t - tau_i)) + d_i] + u_i.

    Parameters
    ----------
    fcur : int
        Address of the callback of f_i of every loop (see the module docstring).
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
    call_plant(fcur, tq, x, p, acc)
    for i in range(acc.shape[0]):
        dx[2 * i] = x[2 * i + 1]
        dx[2 * i + 1] = acc[i] + gd[i] + u[i]


@njit(cache=True, inline="always", error_model="numpy")
def step_inputs(fcur, fdel, k, idx, n_hist, tk, x, p, dn, p_stride, dn_stride, tautab, dtab,
                t_start, h, xs, dr, dl, xt, gd, acc, fail, fail_value):
    """What the controllers of step k see of the plant: delayed states and f + g + d at t_k.

    Parameters
    ----------
    fcur, fdel : int
        Addresses of the callbacks of f_i and g_i of every loop (see the module docstring).
    k, idx : int
        Control step and its node index.
    n_hist : int
        History intervals before t = 0.
    tk : float
        Time of step k.
    x : ndarray (N_X,)
        State at t_k.
    p, dn : ndarray
        Coefficients and disturbance noise of step k.
    p_stride, dn_stride : int
        Their strides in the per-step tables (0: one shared row).
    tautab, dtab : ndarray
        Delays and deterministic disturbances at the half-step times.
    t_start, h : float
        Time of node 0 and node spacing.
    xs, dr, dl : ndarray (n_nodes, N_X)
        History nodes and one-sided derivatives.
    xt, gd : ndarray
        Delayed states and g + d: on entry those of the previous step's last lookup.
    acc : ndarray (N_LOOPS,)
        f at t_k on entry (from the previous step's last stage, k > 0); receives f + g + d.
    fail, fail_value : ndarray
        Failure record, as in :func:`run`.

    Returns
    -------
    int
        0, or 2 if the lookup at t_0 left the stored history.
    """
    # The delayed states at t_k were looked up at the end of the previous step (same query,
    # same stored data). g + d is re-evaluated when this step's coefficients or noise
    # differ from the previous step's, so k1 and the oracle eps use the values of step k.
    if k == 0:
        bad = delayed_part(fdel, 0, tk, p, dn, tautab, dtab, t_start, h, xs, dr, dl, idx + 1,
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
        call_plant(fdel, tk, xt, p, gd)
        for i in range(acc.shape[0]):
            gd[i] += dtab[jk, i] + dn[i]
    # f at t_k: the last stage of the previous step computed it at the same state, time and
    # coefficients, unless the coefficients change from step to step.
    if k == 0 or p_stride != 0:
        call_plant(fcur, tk, x, p, acc)
    for i in range(acc.shape[0]):
        acc[i] += gd[i]
    return 0


@njit(cache=True, inline="always", error_model="numpy")
def step_plant(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs, dr, dl, xt,
               xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail, fail_value, watch):
    """Plant (1) over control period k under the held u: n_sub RK4 steps, history nodes stored.

    With ``watch`` it replays a period that ended in a non-finite state from x(t_k), and
    stops at the first f_i or g_i in time that is not finite, recorded by
    :func:`first_nonfinite` (the same operations on the same data as the run, so the same
    values).

    Parameters
    ----------
    fcur, fdel : int
        Addresses of the callbacks of f_i and g_i of every loop (see the module docstring).
    k, idx, n_sub, n_hist : int
        Control step, its node index, RK4 steps per period, history intervals.
    h : float
        Node spacing (node 0 is at -n_hist * h).
    x : ndarray (N_X,)
        State at t_k; receives the state at t_k+1.
    u : ndarray (N_LOOPS,)
        Controls of step k (zero-order hold).
    p, dn, tautab, dtab
        As in :func:`step_inputs`.
    xs, dr, dl : ndarray (n_nodes, N_X)
        History; the nodes of the period are written.
    xt, gd : ndarray
        Receive the delayed states and g + d at t_k+1 (the next step's inputs).
    xt_mid, gd_mid : ndarray
        Scratch: the midpoint lookups.
    acc : ndarray (N_LOOPS,)
        f + g + d at t_k on entry; f at t_k+1 on return.
    k1, k2, k3, k4, xtmp : ndarray (N_X,)
        Scratch of the RK4 stages.
    bound : float
        Divergence bound on |x|.
    fail, fail_value : ndarray
        Failure record, as in :func:`run`.
    watch : bool
        Replay and check every f_i and g_i (False in the run: the checks compile away).

    Returns
    -------
    int
        0 (ok), 1 (diverged) or 2 (delay lookup failed).
    """
    n_x = x.shape[0]
    # Python passes more than 30 arguments as *args, which numba cannot inline: t_start is
    # computed here, by the expression of run_core.
    t_start = -n_hist * h
    if watch:
        # The period's inputs at t_k as the run computed them: g + d and f at x(t_k).
        tk = (idx - n_hist) * h
        if (delayed_part(fdel, 2 * (idx - n_hist), tk, p, dn, tautab, dtab, t_start, h, xs, dr,
                         dl, idx + 1, xt_mid, gd_mid) < 0
                and first_nonfinite(gd_mid, tk, CULPRIT_G, fail, fail_value)):
            return 1
        call_plant(fcur, tk, x, p, acc)
        if first_nonfinite(acc, tk, CULPRIT_F, fail, fail_value):
            return 1
    else:
        for i in range(u.shape[0]):
            dr[idx, 2 * i] = x[2 * i + 1]
            dr[idx, 2 * i + 1] = acc[i] + u[i]
    for j in range(n_sub):
        n0 = idx + j
        t0 = (n0 - n_hist) * h
        # Delayed lookups depend on the stage time only: one at t0 + h/2, one at t0 + h.
        jh = 2 * (n0 - n_hist)
        tq = t0 + 0.5 * h
        jq = jh + 1
        bad = delayed_part(fdel, jq, tq, p, dn, tautab, dtab, t_start, h, xs, dr, dl,
                           n0 + 1, xt_mid, gd_mid)
        if watch and bad < 0 and first_nonfinite(gd_mid, tq, CULPRIT_G, fail, fail_value):
            return 1
        t1 = (n0 + 1 - n_hist) * h
        if bad < 0:
            tq = t1
            jq = jh + 2
            bad = delayed_part(fdel, jq, t1, p, dn, tautab, dtab, t_start, h, xs, dr,
                               dl, n0 + 1, xt, gd)
        if bad >= 0:
            fail[0] = 2
            fail[1] = k
            fail[2] = bad
            fail[3] = jq
            fail_value[0] = tq - tautab[jq, bad]
            fail_value[1] = tq
            return 2
        for m in range(n_x):
            k1[m] = dr[n0, m]
            xtmp[m] = x[m] + 0.5 * h * k1[m]
        rhs(fcur, t0 + 0.5 * h, xtmp, u, p, gd_mid, acc, k2)
        if watch and first_nonfinite(acc, t0 + 0.5 * h, CULPRIT_F, fail, fail_value):
            return 1
        for m in range(n_x):
            xtmp[m] = x[m] + 0.5 * h * k2[m]
        rhs(fcur, t0 + 0.5 * h, xtmp, u, p, gd_mid, acc, k3)
        if watch and first_nonfinite(acc, t0 + 0.5 * h, CULPRIT_F, fail, fail_value):
            return 1
        # g at t1 was evaluated with the midpoint's: checked here, so that the first in time
        # is named (f at the midpoint before g at t1).
        if watch and first_nonfinite(gd, t1, CULPRIT_G, fail, fail_value):
            return 1
        for m in range(n_x):
            xtmp[m] = x[m] + h * k3[m]
        rhs(fcur, t1, xtmp, u, p, gd, acc, k4)
        if watch and first_nonfinite(acc, t1, CULPRIT_F, fail, fail_value):
            return 1
        for m in range(n_x):
            x[m] += h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
            xs[n0 + 1, m] = x[m]
        # Left derivative at the new node (u still held); it is the next right one too.
        rhs(fcur, t1, x, u, p, gd, acc, k1)
        if watch and first_nonfinite(acc, t1, CULPRIT_F, fail, fail_value):
            return 1
        for m in range(n_x):
            dl[n0 + 1, m] = k1[m]
            dr[n0 + 1, m] = k1[m]
    for m in range(n_x):
        if not (abs(x[m]) <= bound):
            fail[0] = 1
            fail[1] = k + 1
            fail[2] = m // 2
            fail[3] = m
            fail_value[0] = x[m]
            return 1
    return 0


@njit(cache=True, error_model="numpy", _nrt=False)
def replay_period(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs, dr, dl,
                  xt, xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail, fail_value):
    """:func:`step_plant` of period k again from x(t_k), watching every f_i and g_i.

    Called once, after the period ended in a non-finite state; a function of its own so that
    the run inlines :func:`step_plant` once.

    Parameters
    ----------
    fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs, dr, dl
        As in :func:`step_plant`; ``x`` is overwritten.
    xt, xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail, fail_value
        As in :func:`step_plant`.

    Returns
    -------
    int
        As :func:`step_plant`.
    """
    for m in range(x.shape[0]):
        x[m] = xs[idx, m]
    return step_plant(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, p, dn, tautab, dtab, xs, dr,
                      dl, xt, xt_mid, gd, gd_mid, acc, k1, k2, k3, k4, xtmp, bound, fail,
                      fail_value, True)
