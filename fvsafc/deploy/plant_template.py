# ruff: noqa: F821 -- names of the simulator module this text is appended to (see below).
"""The plant half of the simulator's control step, for a closed loop with an outside controller.

This file is never imported. :func:`fvsafc.deploy.closed_loop.plant_stepper` appends its text
to the simulator's loop module (:func:`fvsafc.simulation.compiled.loop_source`), the same for
every plant, so the functions below call that module's ``step_inputs`` and ``step_plant``
(:mod:`fvsafc.simulation.plant_step`) with the addresses of the plant's callbacks ``fcur``
and ``fdel`` (plant (1), cubic-Hermite delay history, RK4). They split
:func:`fvsafc.simulation.loop_template.run` at the controller: :func:`controller_inputs` is
the part of step k before the control laws and :func:`plant_period` the part after them, by
calling the very functions the compiled loop inlines (``step_inputs``, ``step_plant``), so that
a controller called between the two (the C library) sees what the compiled loop's controller
sees and the plant receives its u as the simulator's would.
"""
import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def controller_inputs(fcur, fdel, k, x, n_sub, n_hist, h, xs, dr, dl, tautab, dtab, ptab,
                      p_stride, dntab, dn_stride, xt, gd, acc, fail, fail_value):
    """Delayed states ``xt`` and lumped ``acc = f + g + d`` at t_k, as :func:`run` forms them.

    Parameters
    ----------
    fcur, fdel : int
        Addresses of the plant's callbacks of f_i and g_i
        (:mod:`fvsafc.simulation.plant_calls`).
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
    return step_inputs(fcur, fdel, k, idx, n_hist, tk, x,
                       ptab[k * p_stride], dntab[k * dn_stride], p_stride, dn_stride, tautab,
                       dtab, t_start, h, xs, dr, dl, xt, gd, acc, fail, fail_value)


@njit(cache=True, error_model="numpy")
def plant_period(fcur, fdel, k, x, u, n_sub, n_hist, h, xs, dr, dl, tautab, dtab, ptab, p_stride,
                 dntab, dn_stride, xt, gd, xt_mid, gd_mid, acc, bound, fail, fail_value):
    """Integrate the plant over control period k under the held ``u``, as :func:`run` does.

    Parameters
    ----------
    fcur, fdel : int
        As in :func:`controller_inputs`.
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
    idx = n_hist + k * n_sub
    n_x = x.shape[0]
    return step_plant(fcur, fdel, k, idx, n_sub, n_hist, h, x, u, ptab[k * p_stride],
                      dntab[k * dn_stride], tautab, dtab, xs, dr, dl, xt, xt_mid, gd, gd_mid,
                      acc, np.zeros(n_x), np.zeros(n_x), np.zeros(n_x), np.zeros(n_x),
                      np.zeros(n_x), bound, fail, fail_value, False)
