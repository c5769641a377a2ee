"""The libm calls of one run, timed alone: the floor they put under the compiled loop.

A control step of Example 1 calls ``pow`` for every non-integer power of the surface (2), the
control law (15) and the rate of the adaptive law (14) that is not taken from another power of
the same base (:func:`fvsafc.codegen.printer.share_powers`), ``sin`` in the plant's f and g at every
RK4 stage and delayed lookup, and ``exp`` once per input of every fuzzy basis (6). These calls
go to the C library one value at a time, and nothing the loop does around them makes them
cheaper. :func:`bench_libm_floor` makes the same calls, kind by kind and as many per step as
:func:`fvsafc.benchmarks.flops.flops_per_step` counts, on arguments of the same magnitudes
(the powers' bases evaluated on a traced run's e, e', s and eps, with the run's exponents;
``sin`` and ``cos`` on its positions; ``exp`` on basis exponents in [-2, 0]), in one compiled
loop, and reports their time per run beside the run's own.
"""

from __future__ import annotations

import math
import time

import numpy as np
import sympy as sp
from numba import njit

from fvsafc.codegen.printer import share_powers

__all__ = ["libm_calls_per_step", "bench_libm_floor"]

_PLANT_FUNCS = {"sin": 0, "cos": 1, "exp": 2}


def _powers(exprs) -> list[sp.Pow]:
    """The pow calls of expressions printed together: their distinct non-integer powers once
    the printer has taken the shareable ones from others (:func:`share_powers`) and CSE has
    merged the repeated ones."""
    found: set = set()
    for expr in share_powers(list(exprs)):
        found |= {p for p in expr.atoms(sp.Pow) if not p.exp.is_Integer}
    return sorted(found, key=sp.default_sort_key)


def _plant_calls(exprs) -> dict[str, int]:
    repl, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_c"),
                           optimizations="basic")
    calls = dict.fromkeys(_PLANT_FUNCS, 0)
    for expr in [val for _, val in repl] + list(reduced):
        for name, fn in (("sin", sp.sin), ("cos", sp.cos), ("exp", sp.exp)):
            calls[name] += len(expr.atoms(fn))
    return calls


def libm_calls_per_step(plant, controllers) -> dict[str, int]:
    """Calls of ``pow``, ``sin``, ``cos`` and ``exp`` in one control step of the compiled loop.

    The same count as :func:`fvsafc.benchmarks.flops.flops_per_step` (f four times, g twice per
    step; each loop's surface, law and adaptive rate; one ``exp`` per basis input), by kind.

    Parameters
    ----------
    plant : Plant
    controllers : sequence of LoopController

    Returns
    -------
    dict
        Calls per step by function name.
    """
    from fvsafc.derive import symbolic
    from fvsafc.simulation.setup import loop_arrays

    n = plant.n_loops
    arr = loop_arrays(plant, controllers)
    f = _plant_calls([plant.lumped(i)[0] for i in range(n)])
    g = _plant_calls([plant.lumped(i)[1] for i in range(n)])
    out = {name: 4 * f[name] + 2 * g[name] for name in _PLANT_FUNCS}
    out["pow"] = 0
    for i, c in enumerate(controllers):
        deriv = symbolic.derive_control_law(c.surface, c.reaching)
        out["pow"] += len(_powers(deriv.step_outputs()))
        if c.uses_fuzzy:
            out["pow"] += len(_powers([symbolic.adaptive_law_rate()]))
            # A basis identical to an earlier loop's is evaluated once (setup.loop_arrays).
            out["exp"] += (c.basis_f.n_inputs * (arr["f_src"][i] == i)
                           + c.basis_g.n_inputs * (arr["g_src"][i] == i))
    return {k: int(v) for k, v in out.items()}


def _power_arguments(controllers, res) -> tuple[np.ndarray, np.ndarray]:
    """Bases (n_steps, n_pow) on the run's traces and exponents (n_pow,) of every power."""
    from fvsafc.derive import symbolic

    bases, exps = [], []
    rate = symbolic.adaptive_law_rate()
    rate_params = sp.symbols("lambda1 lambda2 alpha1 alpha2")
    for i, c in enumerate(controllers):
        deriv = symbolic.derive_control_law(c.surface, c.reaching)
        # The derivation's parameters in the order of the loop's parameter tuples, as the
        # compiled law receives them.
        gains = {sym.name: float(v) for sym, v in
                 zip(deriv.params, (*c.surface_params, *c.reaching_params), strict=True)}
        groups = [deriv.step_outputs()]
        if c.uses_fuzzy:
            gains.update({sym.name: float(v) for sym, v in
                          zip(rate_params, c.adaptation_params, strict=True)})
            groups.append([rate])
        traces = {"e": res.e[:, i], "edot": res.edot[:, i], "s": res.s[:, i],
                  "epsilon": res.eps[:, i]}
        for group in groups:
            for p in _powers(group):
                num = {sym: gains[sym.name] for sym in p.free_symbols if sym.name in gains}
                exponent = float(p.exp.subs(num))
                base = p.base.subs(num)
                names = sorted(sym.name for sym in base.free_symbols)
                fn = sp.lambdify([sp.Symbol(nm, real=True) for nm in names],
                                 base.subs({sym: sp.Symbol(sym.name, real=True)
                                            for sym in base.free_symbols}), "numpy")
                value = np.broadcast_to(fn(*[traces[nm] for nm in names]), res.t.shape)
                bases.append(np.asarray(value, float))
                exps.append(exponent)
    return np.ascontiguousarray(np.stack(bases, axis=1)), np.array(exps)


@njit(cache=True, error_model="numpy")
def _calls(bases, exps, angles, n_sin, n_cos, exponents, n_exp):
    # Every call's result feeds a sum, so none is optimised away; the loop does nothing else.
    acc = 0.0
    n_steps = bases.shape[0]
    n_ang = angles.shape[1]
    for k in range(n_steps):
        for j in range(bases.shape[1]):
            acc += bases[k, j] ** exps[j]
        for j in range(n_sin):
            acc += math.sin(angles[k, j % n_ang])
        for j in range(n_cos):
            acc += math.cos(angles[k, j % n_ang])
        for j in range(n_exp):
            acc += math.exp(exponents[k, j % exponents.shape[1]])
    return acc


def bench_libm_floor(*, repeat: int = 20, t_final: float = 10.0, dt: float = 1e-3,
                     ms_per_run: float | None = None) -> dict:
    """Best-of-``repeat`` time of the libm calls of one Example 1 run, made alone.

    Parameters
    ----------
    repeat : int, optional
        Timed repetitions, best taken.
    t_final, dt : float, optional
        Horizon and control period of the run whose calls are made.
    ms_per_run : float, optional
        The compiled loop's time per run, measured in the same session: gives the share.

    Returns
    -------
    dict
        ``libm_ms_per_run``, ``libm_calls_per_step`` (by kind) and, with ``ms_per_run``,
        ``libm_share`` (of the run's time) and ``rest_ms_per_run`` (the run's time without it).
    """
    from fvsafc.examples import paper as examples
    from fvsafc.simulation.simulator import simulate

    plant, controllers = examples.get_example("example1")
    res = simulate(plant, controllers, t_final, dt=dt)
    per_step = libm_calls_per_step(plant, controllers)
    bases, exps = _power_arguments(controllers, res)
    # The plants' sines and cosines take positions (Example 1: sin(x1), sin(x2), cos(x2)).
    angles = np.ascontiguousarray(res.x[:, ::2])
    # The basis exponents of the equally spaced route lie in [-2, 0] on the paper's grids.
    rng = np.random.default_rng(0)
    exponents = rng.uniform(-2.0, 0.0, size=(bases.shape[0], max(1, per_step["exp"])))
    args = (bases, exps, angles, per_step["sin"], per_step["cos"], exponents, per_step["exp"])
    _calls(*args)
    best = math.inf
    for _ in range(max(1, int(repeat))):
        start = time.perf_counter()
        _calls(*args)
        best = min(best, time.perf_counter() - start)
    if bases.shape[1] != per_step["pow"]:
        raise RuntimeError(f"{bases.shape[1]} powers found on the traces, {per_step['pow']} "
                           "counted per step")
    out = {"libm_ms_per_run": 1e3 * best, "libm_calls_per_step": per_step}
    if ms_per_run:
        out["libm_share"] = out["libm_ms_per_run"] / ms_per_run
        out["rest_ms_per_run"] = ms_per_run - out["libm_ms_per_run"]
    return out
