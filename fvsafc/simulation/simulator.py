"""Sampled-data simulator for plants of class (1) under one controller per loop.

The controllers run at the control period ``dt`` (1 ms in the paper) with zero-order hold; the
plant is integrated by classical RK4 with ``substeps`` steps per control period; delayed states
come from the stored history by cubic Hermite interpolation (:mod:`fvsafc.simulation.delay_history`). The
adaptive laws are integrated by explicit Euler at the control period, as a sampled-data
controller does. Everything inside the loop is compiled by numba from generated source:

- the plant's ``f + g + d`` and delays, printed from its sympy expressions;
- the surfaces, control laws and adaptive rate, printed from :mod:`fvsafc.derive.symbolic`
  (:func:`fvsafc.control.laws.law_functions_source`);
- the loop itself (:data:`LOOP_TEMPLATE`), shared by every plant.

The generated module is cached on disk (:mod:`fvsafc.codegen.printer`), so only the first run of a plant
pays for compilation. :func:`simulate` returns a :class:`SimResult` with traces and metrics;
:func:`simulate_batch` runs many initial states and weights in parallel and returns metrics only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from fvsafc.codegen import loader, printer
from fvsafc.codegen.loader import source_digest
from fvsafc.control.adaptive_law import estimate, update_weights
from fvsafc.control.fuzzy_basis import basis_into
from fvsafc.common.files import write_text_atomic
from fvsafc.control.laws import LAW_IDS, OPEN_LOOP, law_functions_source
from fvsafc.control.controller import ADAPTATIONS, EPS_SOURCES, OPEN_LOOP_PAIR, LoopController
from fvsafc.simulation.delay_history import hermite_into, history_buffers
from fvsafc.simulation.metrics import Metrics, compute_metrics
from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant, delayed, state, t as t_sym

__all__ = ["simulate", "simulate_batch", "SimResult", "BatchResult", "SimulationDiverged", "DelayTooShort", "plant_module", "N_METRICS"]

#: Streaming metrics per loop in the compiled loop (see LOOP_TEMPLATE).
METRIC_NAMES = ("sum_e2", "sum_edot2", "last_e_out", "last_edot_out", "last_s_out",
                "max_abs_u", "total_variation_u", "energy", "max_abs_eps_tail")
N_METRICS = len(METRIC_NAMES)


class SimulationDiverged(RuntimeError):
    """The state left the divergence bound or became non-finite."""

    def __init__(self, time: float, loop: int, state: int, value: float, bound: float,
                 name: str = ""):
        self.time, self.loop, self.state, self.value, self.bound = time, loop, state, value, bound
        what = f"state {name} (x[{state}])" if state >= 0 else "control u"
        super().__init__(
            f"simulation diverged at t = {time:.4f} s: loop {loop + 1}, {what} = "
            f"{value:.4g} (bound {bound:g})")


class DelayTooShort(ParameterError):
    """A delay shorter than the integration step: the lookup would need the future."""


LOOP_TEMPLATE = '''
@njit(cache=True, inline="always", error_model="numpy")
def delayed_part(jh, tq, p, dn, tautab, dtab, t_start, h, xs, dr, dl, n_valid, xt, gd):
    """Delayed states x(tq - tau_i(tq)) and g_i + d_i at tq = jh * h / 2.

    tau_i and the deterministic d_i depend on time only and are tabulated at the half-step
    times (exact values, no interpolation). Returns False if a lookup fails.
    """
    for i in range(N_LOOPS):
        if not hermite_into(tq - tautab[jh, i], t_start, h, xs, dr, dl, n_valid, xt[i]):
            return False
    accel_delayed(tq, xt, p, gd)
    for i in range(N_LOOPS):
        gd[i] += dtab[jh, i] + dn[i]
    return True


@njit(cache=True, inline="always", error_model="numpy")
def rhs(tq, x, u, p, gd, acc, dx):
    """Plant (1): x_2i' = x_2i+1, x_2i+1' = f_i(x) + [g_i(x(t - tau_i)) + d_i] + u_i."""
    accel_current(tq, x, p, acc)
    for i in range(N_LOOPS):
        dx[2 * i] = x[2 * i + 1]
        dx[2 * i + 1] = acc[i] + gd[i] + u[i]


@njit(cache=True, error_model="numpy")
def run(x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride, dntab,
        dn_stride,
        law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
        f_idx, g_idx, f_src, g_src, cf, wf, cg, wg, v, band, bound, tail_start, store,
        tr_x, tr_u, tr_s, tr_e, tr_ed, tr_eps, tr_fh, tr_gh, tr_vn, met, fail):
    """One closed-loop run; returns 0 (ok), 1 (diverged) or 2 (delay lookup failed)."""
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
        met[i, 2] = -1.0
        met[i, 3] = -1.0
        met[i, 4] = -1.0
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
            if not delayed_part(0, tk, p, dn, tautab, dtab, t_start, h, xs, dr, dl, idx + 1,
                                xt, gd):
                fail[0] = 2
                fail[1] = k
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
                    for j in range(n_in):
                        zg[j] = xt[i, g_idx[i, j]]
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
                nv = update_weights(v[i, 0], phif[fi], step) + update_weights(v[i, 1], phig[gi], step)
            elif ak == 2:
                step = dt * adapt_p[i, 0] * s
                nv = update_weights(v[i, 0], phif[fi], step) + update_weights(v[i, 1], phig[gi], step)
            u[i] = ui
            met[i, 0] += e * e
            met[i, 1] += ed * ed
            if abs(e) > band:
                met[i, 2] = tk
            if abs(ed) > band:
                met[i, 3] = tk
            if abs(s) > band:
                met[i, 4] = tk
            if abs(ui) > met[i, 5]:
                met[i, 5] = abs(ui)
            if k > 0:
                met[i, 6] += abs(ui - u_prev[i])
            met[i, 7] += ui * ui * dt
            if tk >= tail_start and abs(eps) > met[i, 8]:
                met[i, 8] = abs(eps)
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
                return 1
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
            ok = delayed_part(jh + 1, t0 + 0.5 * h, p, dn, tautab, dtab, t_start, h, xs, dr, dl,
                              n0 + 1, xt_mid, gd_mid)
            t1 = (n0 + 1 - n_hist) * h
            ok = ok and delayed_part(jh + 2, t1, p, dn, tautab, dtab, t_start, h, xs, dr,
                                     dl, n0 + 1, xt, gd)
            if not ok:
                fail[0] = 2
                fail[1] = k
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
                return 1
        for i in range(N_LOOPS):
            u_prev[i] = u[i]
    return 0


@njit(cache=True, parallel=True, error_model="numpy")
def run_batch(X0, V0, n_steps, n_sub, dt, n_hist, ref, tautab, dtab, ptab, p_stride, dntab,
              dn_stride,
              law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
              f_idx, g_idx, f_src, g_src, cf, wf, cg, wg, band, bound, tail_start, met_all,
              fail_all):
    """Runs for many initial states X0 (B, n_x) and weights V0 (B, n_loops, 2, N); metrics only."""
    n_nodes = n_hist + n_steps * n_sub + 1
    for b in prange(X0.shape[0]):
        xs = np.zeros((n_nodes, N_X))
        dr = np.zeros((n_nodes, N_X))
        dl = np.zeros((n_nodes, N_X))
        for j in range(n_hist + 1):
            for m in range(N_X):
                xs[j, m] = X0[b, m]
        x = X0[b].copy()
        v = V0[b].copy()
        d1 = np.zeros((1, N_X))
        d2 = np.zeros((1, N_LOOPS))
        run(x, n_steps, n_sub, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride, dntab,
            dn_stride,
            law_id, surf_p, reach_p, adapt_kind, adapt_p, eps_kind, tf,
            f_idx, g_idx, f_src, g_src, cf, wf, cg, wg, v, band, bound, tail_start, False,
            d1, d2, d2, d2, d2, d2, d2, d2, d2, met_all[b], fail_all[b])
'''


# ----------------------------------------------------------------------------- generation
def _plant_source(plant: Plant) -> str:
    n = plant.n_loops
    xs, xts = state(n), delayed(n)
    per_loop = [[sp.Symbol(f"xt_{i}_{j}", real=True) for j in range(2 * n)] for i in range(n)]
    current, lagged = [], []
    for i in range(n):
        f_i, g_i, _ = plant.lumped(i)
        current.append(f_i)
        lagged.append(g_i.xreplace(dict(zip(xts, per_loop[i]))))
    coef = plant.coefficient_symbols
    parts = [
        f"N_LOOPS = {n}\nN_X = {2 * n}\n",
        printer.function_source(
            "accel_current", [("t", t_sym), ("x", xs), ("p", coef)], current, out="out",
            doc="f_i(x, t) per loop"),
        printer.function_source(
            "accel_delayed", [("t", t_sym), ("xt", per_loop), ("p", coef)],
            lagged, out="out", doc="g_i(x(t - tau_i(t)), t) per loop (xt row i)"),
    ]
    return "\n\n".join(parts)


#: Compiled kernels the generated loop calls (imported here so that the digest follows them).
_KERNELS = (estimate, update_weights, hermite_into, basis_into)


def module_source(plant: Plant) -> str:
    """Full source of the compiled simulator module of a plant."""
    header = printer.MODULE_HEADER + (
        f"# generator digest {_cached_generator_digest()}: kernels below are compiled in\n"
        "from numba import prange\n"
        + "".join(f"from {k.__module__} import {k.__name__}\n" for k in _KERNELS))
    return "\n\n".join([header, law_functions_source(), _plant_source(plant), LOOP_TEMPLATE])


def _generator_digest() -> str:
    """Digest of every package source the compiled loop depends on, and the numba version.

    numba's disk cache keys on the generated file alone, so this digest is written into that
    file: an edit of the generator or of a kernel it compiles in (found by following this
    module's imports, no hand-kept list) gives a new module.
    """
    import numba

    return source_digest(__name__, extra=numba.__version__)


@lru_cache(maxsize=1)
def _cached_generator_digest() -> str:
    return _generator_digest()


def _plant_key(plant: Plant) -> str:
    """Key of the generated module: the expressions of f and g and the coefficient names.

    Coefficient values, x0, delays and disturbances are runtime data, so plants that differ
    only in those share one compiled module. Memoised on the (immutable) plant.
    """
    import hashlib

    cached = plant.__dict__.get("_module_key")
    if cached is not None:
        return cached

    text = "|".join([str(plant.n_loops), ",".join(plant.coefficients),
                     *(sp.srepr(x) for x in plant.f), *(sp.srepr(x) for x in plant.g)])
    key = hashlib.sha256((text + _cached_generator_digest()).encode()).hexdigest()[:20]
    object.__setattr__(plant, "_module_key", key)
    return key


_MODULES: dict[str, object] = {}


def plant_module(plant: Plant):
    """The compiled simulator module of ``plant`` (generated once, cached on disk).

    A small index file per plant key names the generated module, so a fresh process loads the
    compiled code without re-running the symbolic derivation.
    """
    key = _plant_key(plant)
    if key in _MODULES:
        return _MODULES[key]
    index = loader.cache_dir() / f"index_{key}.txt"
    module = None
    if index.exists():
        module = loader.load_module_file(index.read_text().strip())
    if module is None:
        module = loader.load_module("sim", module_source(plant))
        write_text_atomic(index, module.__file__)
    _MODULES[key] = module
    return module


@lru_cache(maxsize=256)
def _time_function(expr: sp.Expr):
    """numpy function of t for a sympy expression (cached: lambdify costs milliseconds)."""
    return sp.lambdify(t_sym, expr, "numpy")


@lru_cache(maxsize=256)
def _reference_functions(reference: sp.Expr):
    """(xd, xd', xd'') as numpy functions of t, by symbolic differentiation (Assumption 1)."""
    return tuple(_time_function(sp.diff(reference, t_sym, j)) for j in range(3))


def _on_grid(fn, grid: np.ndarray) -> np.ndarray:
    return np.broadcast_to(np.asarray(fn(grid), dtype=float), grid.shape)


# ----------------------------------------------------------------------------- results
@dataclass
class SimResult:
    """One closed-loop run. Arrays are sampled at the control instants ``t`` (n_steps,).

    Attributes
    ----------
    t : ndarray (n_steps,)
    x : ndarray (n_steps, n_x)
        State ``[q1, q1', q2, q2', ...]``.
    xd : ndarray (n_steps, n_loops)
        References.
    e, edot, s, u, eps, fhat, ghat, v_norm : ndarray (n_steps, n_loops)
        Tracking error and rate, surface, control, approximation error (9), estimates and the
        norm of each loop's weights.
    x_final : ndarray (n_x,)
    metrics : Metrics
    delta : ndarray (n_loops,)
        Boundary layer used for the reaching time (see :func:`simulate`).
    """

    t: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    s: np.ndarray
    u: np.ndarray
    eps: np.ndarray
    fhat: np.ndarray
    ghat: np.ndarray
    v_norm: np.ndarray
    x_final: np.ndarray
    metrics: Metrics
    delta: np.ndarray
    plant: str
    controllers: tuple[str, ...]
    eps_source: tuple[str, ...]
    seed: int
    dt: float
    substeps: int
    wall_time_s: float
    info: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready summary (metrics, configuration), without the traces."""
        return {"plant": self.plant, "controllers": list(self.controllers),
                "eps_source": list(self.eps_source), "seed": self.seed, "dt": self.dt,
                "substeps": self.substeps, "diverged": False,
                "wall_time_s": self.wall_time_s, "delta": self.delta.tolist(),
                **self.metrics.as_dict(), **self.info}


@dataclass
class BatchResult:
    """Metrics of many runs (no traces). Arrays have a leading case axis of length B."""

    rms: np.ndarray            # (B, n_loops)
    rms_edot: np.ndarray       # (B, n_loops)
    settle_e: np.ndarray       # (B, n_loops), inf if outside the band at the end
    settle_edot: np.ndarray
    settle_s: np.ndarray
    max_abs_u: np.ndarray
    chattering: np.ndarray     # total variation of u per second
    energy: np.ndarray
    max_abs_eps_tail: np.ndarray
    diverged: np.ndarray       # (B,) bool
    fail_step: np.ndarray      # (B,) int, -1 if none
    wall_time_s: float


# ----------------------------------------------------------------------------- driver
def _loop_arrays(plant: Plant, controllers: Sequence[LoopController]) -> dict:
    n = plant.n_loops
    if len(controllers) != n:
        raise ParameterError(f"need one controller per loop ({n}), got {len(controllers)}")
    fuzzy = [c for c in controllers if c.uses_fuzzy]
    if fuzzy:
        n_in, m = fuzzy[0].basis_f.centres.shape
        for c in fuzzy:
            for b in (c.basis_f, c.basis_g):
                if b.centres.shape != (n_in, m):
                    raise ParameterError(
                        f"all fuzzy bases must have the same shape {(n_in, m)} (inputs, sets); "
                        f"controller {c.name!r} has {b.centres.shape}")
    else:
        n_in, m = 1, 1
    arr = {
        "law_id": np.array([OPEN_LOOP if (c.surface, c.reaching) == OPEN_LOOP_PAIR
                            else LAW_IDS[(c.surface, c.reaching)] for c in controllers], np.int64),
        "surf_p": np.zeros((n, 4)), "reach_p": np.zeros((n, 4)),
        "adapt_kind": np.array([ADAPTATIONS[c.adaptation] for c in controllers], np.int64),
        "adapt_p": np.zeros((n, 4)),
        "eps_kind": np.array([EPS_SOURCES[c.eps_source] for c in controllers], np.int64),
        "tf": np.array([c.filter_time for c in controllers], float),
        "f_idx": np.zeros((n, n_in), np.int64), "g_idx": np.zeros((n, n_in), np.int64),
        "cf": np.zeros((n, n_in, m)), "wf": np.ones((n, n_in, m)),
        "cg": np.zeros((n, n_in, m)), "wg": np.ones((n, n_in, m)),
    }
    for i, c in enumerate(controllers):
        arr["surf_p"][i, :len(c.surface_params)] = c.surface_params
        arr["reach_p"][i, :len(c.reaching_params)] = c.reaching_params
        arr["adapt_p"][i, :len(c.adaptation_params)] = c.adaptation_params
        if c.uses_fuzzy:
            for idx in (*c.f_inputs, *c.g_inputs):
                if not 0 <= idx < plant.n_states:
                    raise ParameterError(f"controller {c.name!r}: estimator input index {idx} "
                                         f"outside the state (0..{plant.n_states - 1})")
            arr["f_idx"][i], arr["g_idx"][i] = c.f_inputs, c.g_inputs
            arr["cf"][i], arr["wf"][i] = c.basis_f.centres, c.basis_f.widths
            arr["cg"][i], arr["wg"][i] = c.basis_g.centres, c.basis_g.widths
    arr["f_src"] = np.arange(n, dtype=np.int64)
    arr["g_src"] = np.arange(n, dtype=np.int64)
    same = lambda a, b: a is not None and b is not None and a == b  # noqa: E731
    for i, c in enumerate(controllers):
        for j in range(i):
            o = controllers[j]
            if not (c.uses_fuzzy and o.uses_fuzzy):
                continue
            if arr["f_src"][i] == i and same(c.basis_f, o.basis_f) and c.f_inputs == o.f_inputs:
                arr["f_src"][i] = arr["f_src"][j]
            if (arr["g_src"][i] == i and same(c.basis_g, o.basis_g) and c.g_inputs == o.g_inputs
                    and sp.simplify(plant.delay(i) - plant.delay(j)) == 0):
                arr["g_src"][i] = arr["g_src"][j]
    arr["n_rules"] = m ** n_in
    return arr


def _grid(t_final: float, dt: float, substeps: int) -> tuple[int, float]:
    if not (math.isfinite(t_final) and t_final > 0):
        raise ParameterError(f"t_final must be > 0, got {t_final}")
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be > 0, got {dt}")
    if not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ParameterError(f"substeps must be a positive integer, got {substeps}")
    n_steps = int(round(t_final / dt))
    if n_steps < 1 or abs(n_steps * dt - t_final) > 1e-9 * max(1.0, t_final):
        raise ParameterError(f"t_final must be a whole number of control periods dt = {dt}, "
                             f"got {t_final}")
    return n_steps, dt / substeps


def _time_tables(plant: Plant, t_final: float, h: float, n_half: int):
    """Delays and deterministic disturbances at the half-step times ``j h / 2``.

    Returns ``(tautab, dtab, n_hist)``; ``n_hist`` history intervals cover the largest delay.
    Raises :class:`DelayTooShort` if a delay is below the step ``h`` somewhere. Cached per
    (delays, disturbances, grid): the kernel only reads the tables.
    """
    n = plant.n_loops
    return _time_tables_cached(tuple(plant.delay(i) for i in range(n)),
                               tuple(plant.lumped(i)[2] for i in range(n)), t_final, h, n_half)


@lru_cache(maxsize=16)
def _time_tables_cached(delays, disturbances, t_final: float, h: float, n_half: int):
    n_loops = len(delays)
    grid = np.arange(n_half) * (0.5 * h)
    tautab = np.zeros((n_half, n_loops))
    dtab = np.zeros((n_half, n_loops))
    for i in range(n_loops):
        tau = _on_grid(_time_function(delays[i]), grid)
        if not np.all(np.isfinite(tau)):
            raise ParameterError(f"delay tau_{i + 1}(t) is not finite on [0, {t_final}]")
        low = float(tau.min())
        if low < h:
            raise DelayTooShort(f"delay tau_{i + 1}(t) must be >= the integration step h = {h:g} "
                                f"on [0, {t_final}], got min {low:g} (use more substeps)")
        tautab[:, i] = tau
        dtab[:, i] = _on_grid(_time_function(disturbances[i]), grid)
        if not np.all(np.isfinite(dtab[:, i])):
            raise ParameterError(f"disturbance d_{i + 1}(t) is not finite on [0, {t_final}]")
    n_hist = int(math.ceil(float(tautab.max()) / h)) + 2
    return tautab, dtab, n_hist


def _reference_table(controllers: Sequence[LoopController], n_steps: int, dt: float) -> np.ndarray:
    """(xd, xd', xd'') of each loop at the control instants, shape (n_steps, n_loops, 3)."""
    return _reference_table_cached(tuple(c.reference for c in controllers), n_steps, dt)


@lru_cache(maxsize=16)
def _reference_table_cached(references, n_steps: int, dt: float) -> np.ndarray:
    times = np.arange(n_steps) * dt
    ref = np.zeros((n_steps, len(references), 3))
    for i, reference in enumerate(references):
        for j, fn in enumerate(_reference_functions(reference)):
            ref[:, i, j] = _on_grid(fn, times)
    if not np.all(np.isfinite(ref)):
        raise ParameterError("a reference or its derivatives is not finite on the time grid")
    return ref


def _scenario_tables(plant: Plant, n_steps: int, dt: float, rng_var, rng_noise):
    nominal = np.array(list(plant.coefficients.values()), float)
    if plant.variation is not None and nominal.size:
        ptab, p_stride = plant.variation.table(nominal, n_steps, dt, rng_var), 1
    else:
        ptab, p_stride = nominal.reshape(1, -1) if nominal.size else np.zeros((1, 1)), 0
    if plant.noise is not None:
        dntab, dn_stride = plant.noise.table(plant.n_loops, n_steps, dt, rng_noise), 1
    else:
        dntab, dn_stride = np.zeros((1, plant.n_loops)), 0
    return np.ascontiguousarray(ptab), p_stride, dntab, dn_stride


def _streams(seed: int):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    weights, variation, noise = np.random.SeedSequence(int(seed)).spawn(3)
    return (np.random.default_rng(weights), np.random.default_rng(variation),
            np.random.default_rng(noise))


def _delta(controllers, max_eps_tail: np.ndarray, band: float) -> np.ndarray:
    """Boundary layer per loop for the reaching time: (33)-(34) with D = sup |eps| late in the run
    for two-power laws, Phi for saturation laws, the band otherwise."""
    from fvsafc.theory.bounds import boundary_layer

    out = np.full(len(controllers), band)
    for i, c in enumerate(controllers):
        if c.reaching == "two_power" and max_eps_tail[i] > 0:
            k1, k2, w1, w2 = c.reaching_params
            out[i] = max(band, float(boundary_layer(max_eps_tail[i], k1, k2, w1, w2).delta))
        elif c.reaching == "saturation":
            out[i] = c.reaching_params[1]
    return out


def simulate(
    plant: Plant,
    controllers: Sequence[LoopController],
    t_final: float = 10.0,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    seed: int = 0,
    history: str | Callable[[np.ndarray], np.ndarray] = "constant",
    weights: np.ndarray | None = None,
    band: float = 5e-3,
    divergence_bound: float = 1e6,
) -> SimResult:
    """Simulate ``plant`` under one controller per loop.

    Parameters
    ----------
    plant : Plant
    controllers : sequence of LoopController, one per loop
    t_final : float
        Length of the run (s), a whole number of control periods.
    dt : float
        Control period (zero-order hold), 1 ms in the paper.
    substeps : int
        RK4 steps per control period.
    seed : int
        Seeds the initial weights (U[0, 1], as in the paper), the coefficient variation and
        the disturbance noise, from independent streams.
    history : "constant" or callable
        State for t <= 0: constant initial state, or ``history(times) -> (len, n_x)``.
    weights : ndarray (n_loops, 2, N), optional
        Initial weights ``[v1; v2]`` per loop instead of the seeded U[0, 1] draw.
    band : float
        Band of the settle times (Table 1 uses 5e-3).
    divergence_bound : float
        |x| above this stops the run with :class:`SimulationDiverged`.

    Returns
    -------
    SimResult
    """
    n_steps, h = _grid(t_final, dt, substeps)
    arr = _loop_arrays(plant, controllers)
    tautab, dtab, n_hist = _time_tables(plant, t_final, h, 2 * n_steps * substeps + 1)
    rng_w, rng_var, rng_noise = _streams(seed)
    n_loops, n_rules = plant.n_loops, arr["n_rules"]
    if weights is None:
        v = rng_w.uniform(0.0, 1.0, size=(n_loops, 2, n_rules))
    else:
        v = np.array(weights, dtype=float)
        if v.shape != (n_loops, 2, n_rules) or not np.all(np.isfinite(v)):
            raise ParameterError(f"weights must be finite with shape {(n_loops, 2, n_rules)}, "
                                 f"got {v.shape}")
    times = np.arange(n_steps) * dt
    ref = _reference_table(controllers, n_steps, dt)
    ptab, p_stride, dntab, dn_stride = _scenario_tables(plant, n_steps, dt, rng_var, rng_noise)
    n_nodes = n_hist + n_steps * substeps + 1
    xs, dr, dl, x_init = history_buffers(history, np.array(plant.x0), h, n_hist, n_nodes)
    x = x_init.copy()
    mod = plant_module(plant)
    tr = {name: np.zeros((n_steps, n_loops)) for name in
          ("u", "s", "e", "ed", "eps", "fh", "gh", "vn")}
    tr_x = np.zeros((n_steps, plant.n_states))
    met = np.zeros((n_loops, N_METRICS))
    fail = np.full(4, -1, np.int64)
    args = (
        x, n_steps, substeps, dt, n_hist, xs, dr, dl, ref, tautab, dtab, ptab, p_stride, dntab,
        dn_stride,
        arr["law_id"], arr["surf_p"], arr["reach_p"], arr["adapt_kind"], arr["adapt_p"],
        arr["eps_kind"], arr["tf"], arr["f_idx"], arr["g_idx"], arr["f_src"], arr["g_src"],
        arr["cf"], arr["wf"], arr["cg"], arr["wg"], v, band, divergence_bound, 0.5 * t_final, True,
        tr_x, tr["u"], tr["s"], tr["e"], tr["ed"], tr["eps"], tr["fh"], tr["gh"], tr["vn"],
        met, fail)
    if not mod.run.signatures:
        # First call in this process: load (or compile) the machine code outside the timing,
        # with a zero-step run on copies (same types, nothing computed).
        mod.run(*[a.copy() if isinstance(a, np.ndarray) else a for a in args[:1]], 0,
                *[a.copy() if isinstance(a, np.ndarray) else a for a in args[2:]])
    start = time.perf_counter()
    status = mod.run(*args)
    wall = time.perf_counter() - start
    if status == 1:
        k, loop, m = int(fail[1]), int(fail[2]), int(fail[3])
        if m < 0:
            raise SimulationDiverged(k * dt, loop, -1, float(tr["u"][k, loop]), divergence_bound)
        raise SimulationDiverged(k * dt, loop, m, float(x[m]), divergence_bound,
                                 state(plant.n_loops)[m].name)
    if status == 2:
        raise DelayTooShort(f"delay lookup left the stored history at step {int(fail[1])}")
    delta = _delta(controllers, met[:, 8], band)
    metrics = compute_metrics(times, tr["e"], tr["ed"], tr["s"], tr["u"], band=band, delta=delta)
    return SimResult(
        t=times, x=tr_x, xd=ref[:, :, 0].copy(), e=tr["e"], edot=tr["ed"], s=tr["s"], u=tr["u"],
        eps=tr["eps"], fhat=tr["fh"], ghat=tr["gh"], v_norm=tr["vn"], x_final=x, metrics=metrics,
        delta=delta, plant=plant.name, controllers=tuple(c.name for c in controllers),
        eps_source=tuple(c.eps_source for c in controllers), seed=int(seed), dt=dt,
        substeps=int(substeps), wall_time_s=wall)


def simulate_batch(
    plant: Plant,
    controllers: Sequence[LoopController],
    x0: np.ndarray,
    weights: np.ndarray,
    t_final: float = 10.0,
    *,
    dt: float = 1e-3,
    substeps: int = 1,
    seed: int = 0,
    band: float = 5e-3,
    divergence_bound: float = 1e6,
) -> BatchResult:
    """Run B cases that differ in initial state and initial weights, in parallel, metrics only.

    The scenario tables (coefficient variation, disturbance noise) are drawn once from ``seed``
    and shared by the batch; the history is constant. Diverged cases are flagged, not raised.

    Parameters
    ----------
    x0 : ndarray (B, n_x)
    weights : ndarray (B, n_loops, 2, N)
    """
    n_steps, h = _grid(t_final, dt, substeps)
    arr = _loop_arrays(plant, controllers)
    tautab, dtab, n_hist = _time_tables(plant, t_final, h, 2 * n_steps * substeps + 1)
    x0 = np.ascontiguousarray(x0, dtype=float)
    weights = np.ascontiguousarray(weights, dtype=float)
    n_loops = plant.n_loops
    if x0.ndim != 2 or x0.shape[1] != plant.n_states:
        raise ParameterError(f"x0 must have shape (B, {plant.n_states}), got {x0.shape}")
    want = (x0.shape[0], n_loops, 2, arr["n_rules"])
    if weights.shape != want:
        raise ParameterError(f"weights must have shape {want}, got {weights.shape}")
    if not (np.all(np.isfinite(x0)) and np.all(np.isfinite(weights))):
        raise ParameterError("x0 and weights must be finite")
    _, rng_var, rng_noise = _streams(seed)
    times = np.arange(n_steps) * dt
    ref = _reference_table(controllers, n_steps, dt)
    ptab, p_stride, dntab, dn_stride = _scenario_tables(plant, n_steps, dt, rng_var, rng_noise)
    mod = plant_module(plant)
    B = x0.shape[0]
    met = np.zeros((B, n_loops, N_METRICS))
    fail = np.full((B, 4), -1, np.int64)
    start = time.perf_counter()
    mod.run_batch(x0, weights, n_steps, substeps, dt, n_hist, ref, tautab, dtab, ptab, p_stride,
                  dntab, dn_stride, arr["law_id"], arr["surf_p"], arr["reach_p"], arr["adapt_kind"],
                  arr["adapt_p"], arr["eps_kind"], arr["tf"], arr["f_idx"], arr["g_idx"],
                  arr["f_src"], arr["g_src"], arr["cf"], arr["wf"], arr["cg"], arr["wg"], band,
                  divergence_bound,
                  0.5 * t_final, met, fail)
    wall = time.perf_counter() - start
    t_last = (n_steps - 1) * dt

    def settle(col):
        last = met[:, :, col]
        out = np.where(last < 0, 0.0, last)
        return np.where(last >= t_last - 0.5 * dt, np.inf, out)

    diverged = fail[:, 0] >= 0
    return BatchResult(
        rms=np.sqrt(met[:, :, 0] / n_steps), rms_edot=np.sqrt(met[:, :, 1] / n_steps),
        settle_e=settle(2), settle_edot=settle(3), settle_s=settle(4), max_abs_u=met[:, :, 5],
        chattering=met[:, :, 6] / (t_last if t_last > 0 else 1.0), energy=met[:, :, 7],
        max_abs_eps_tail=met[:, :, 8], diverged=diverged,
        fail_step=np.where(diverged, fail[:, 1], -1), wall_time_s=wall)
