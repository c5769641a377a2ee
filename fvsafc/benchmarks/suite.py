"""Benchmarks of the compiled simulator against its speed targets.

The workload is Example 1 nominal in full: two loops, four 81-rule fuzzy estimators (324
weights), the 2.7 s time-varying delay, 10 s at the paper's 1 ms control period. Figures:

- ``ms_per_run`` -- best-of-R time of the compiled loop of
  :func:`fvsafc.simulation.simulator.simulate` after compilation
  (:attr:`SimResult.wall_time_s`); ``ms_per_call`` the whole call (tables, references, metrics);
- ``compile_s_fresh`` -- a fresh Python process (a subprocess) that imports the package, loads
  the cached compiled module and runs once, from launch to exit (warm disk cache);
- ``new_plant_s`` -- the first run of a plant no cache has seen (Example 1 with one more term
  in f), the loop being loaded: its f and g are printed and compiled, the loop is not;
- ``batch_1000_s`` -- :func:`fvsafc.simulation.simulator.simulate_batch` of 1000 seeded cases
  (initial weights U[0, 1], initial states ``x0 + U[-0.5, 0.5]``) on all cores;
- the peers of :mod:`fvsafc.benchmarks.peers`, run over a shorter horizon and scaled linearly
  per step: ``python_control_ms_per_run`` (a small discrete-time ``control.nlsys``, history kept
  outside the state; ``ratio`` = that / ``ms_per_run``) and ``reference_ms_per_run`` (the
  plain-Python reference simulator), each with its ratio and ``*_max_abs_de``, the largest
  deviation of e from the compiled loop's;
- ``flops_per_step``, ``libm_per_step`` (:func:`fvsafc.benchmarks.flops.flops_per_step`) and
  ``gflops`` achieved by the single run;
- ``libm_ms_per_run``, ``libm_share`` and ``rest_ms_per_run``: the run's libm calls made alone
  (:func:`fvsafc.benchmarks.libm_floor.bench_libm_floor`), the floor they put under
  ``ms_per_run``;
- the fuzzy-basis kernel (:func:`fvsafc.benchmarks.fuzzy_basis.bench_basis`) and the bounds
  benchmark (``fvsafc.benchmarks.bounds.bench_bounds``).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from fvsafc.benchmarks.bounds import bench_bounds
from fvsafc.common.formatting import fmt

__all__ = ["TARGETS", "bench_simulate", "bench_compile_fresh", "bench_batch",
           "bench_python_control", "run_bench", "check_targets", "figures_with_targets",
           "format_table"]

#: Speed targets: figure -> (comparison, value).
TARGETS: dict[str, tuple[str, float]] = {
    "ms_per_run": ("<=", 5.0),
    "batch_1000_s": ("<=", 1.5),
    "compile_s_fresh": ("<", 2.0),
    "ratio": (">=", 50.0),
    "settling_time_evals_per_s": (">=", 1e7),
    "sweep_10000_s": ("<=", 20.0),   # fvsafc bench --sweep N (fvsafc.benchmarks.sweep)
}

#: The workload the run-size targets are set for (10 s at 1 ms); on another ``--t-final`` they
#: are not judged ("n/a"), since a shorter run passes them by being short.
TARGET_WORKLOAD = {"t_final_s": 10.0, "dt_s": 1e-3}
#: Targets that hold only at :data:`TARGET_WORKLOAD` (settling_time and the sweep have their own).
WORKLOAD_TARGETS = frozenset({"ms_per_run", "batch_1000_s", "compile_s_fresh", "ratio"})

_UNITS = {"ms_per_run": "ms", "batch_1000_s": "s", "compile_s_fresh": "s", "ratio": "x",
          "new_plant_s": "s",
          "settling_time_evals_per_s": "/s", "gflops": "GFLOP/s", "ms_per_call": "ms",
          "flops_per_step": "flop", "libm_per_step": "calls", "python_control_max_abs_de": "",
          "libm_share": "", "rest_ms_per_run": "ms",
          "reference_max_abs_de": "", "sweep_10000_s": "s"}

#: Run in the fresh process: argv[1] = t_final; prints the phases as JSON.
FRESH_SCRIPT = """\
import json, sys, time
t0 = time.perf_counter()
from fvsafc.examples import paper as examples
from fvsafc.simulation import simulator
t1 = time.perf_counter()
plant, controllers = examples.get_example("example1")
simulator.plant_module(plant)
t2 = time.perf_counter()
res = simulator.simulate(plant, controllers, float(sys.argv[1]))
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "source_s": t2 - t1, "first_call_s": t3 - t2,
                  "loop_s": res.wall_time_s}))
"""


def _example1():
    from fvsafc.examples import paper as examples

    return examples.get_example("example1")


def bench_simulate(*, repeat: int = 20, t_final: float = 10.0, dt: float = 1e-3) -> dict:
    """Best-of-``repeat`` time of one Example 1 run after compilation.

    Parameters
    ----------
    repeat : int, optional
        Timed runs (seeds 0 to ``repeat - 1``), at least one; 20 by default.
    t_final : float, optional
        Horizon (s) of each run; the paper's 10 s by default.
    dt : float, optional
        Control period (s); the paper's 1 ms by default.

    Returns
    -------
    dict
        ``ms_per_run`` (compiled loop), ``ms_per_call`` (whole :func:`simulate` call),
        ``n_steps``, ``n_weights``.
    """
    from fvsafc.simulation.simulator import simulate

    plant, controllers = _example1()
    res = simulate(plant, controllers, t_final, dt=dt)  # compile or load outside the timing
    loop, call = [], []
    for r in range(max(1, int(repeat))):
        start = time.perf_counter()
        res = simulate(plant, controllers, t_final, dt=dt, seed=r)
        call.append(time.perf_counter() - start)
        loop.append(res.wall_time_s)
    n_weights = sum(2 * c.basis_f.n_rules for c in controllers if c.uses_fuzzy)
    return {"ms_per_run": 1e3 * min(loop), "ms_per_call": 1e3 * min(call),
            "n_steps": int(res.t.size), "n_weights": n_weights}


def bench_compile_fresh(*, t_final: float = 10.0, repeat: int = 1,
                        python: str | None = None) -> dict:
    """Launch-to-exit time of a fresh process that imports, loads the cached module and runs.

    The disk cache is warmed in this process first, so the figure is the warm-cache start-up
    cost a user pays per new process. Best of ``repeat`` launches.

    Parameters
    ----------
    t_final : float, optional
        Horizon (s) of the run in the fresh process; 10 s by default.
    repeat : int, optional
        Launches, at least one; one by default.
    python : str, optional
        Interpreter to launch; by default the one running this process (``sys.executable``).

    Returns
    -------
    dict
        ``compile_s_fresh``, and the phases inside the best process: ``fresh_import_s``,
        ``fresh_source_s`` (finding and importing the generated module through its index file),
        ``fresh_first_call_s`` (loading the compiled code and running), ``fresh_loop_s``.

    Raises
    ------
    RuntimeError
        If a fresh process exits with an error.
    """
    from fvsafc.simulation.simulator import plant_module

    plant, _ = _example1()
    plant_module(plant)  # the generated module exists on disk before the fresh process starts
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    best, phases = math.inf, {}
    for _ in range(max(1, int(repeat))):
        start = time.perf_counter()
        proc = subprocess.run([python or sys.executable, "-c", FRESH_SCRIPT, repr(t_final)],
                              capture_output=True, text=True, env=env, check=False)
        elapsed = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"fresh-process benchmark failed (exit {proc.returncode}):\n"
                               f"{proc.stderr.strip()}")
        if elapsed < best:
            best, phases = elapsed, json.loads(proc.stdout.strip().splitlines()[-1])
    return {"compile_s_fresh": best, **{f"fresh_{k}": v for k, v in phases.items()}}


def bench_new_plant() -> dict:
    """First run (0.1 s) of a plant whose expressions no cache holds, the loop already loaded.

    The plant is Example 1 with ``k * 1e-27 * x1`` added to f_1, ``k < 1e9`` from the clock,
    so its f and g are printed and compiled anew while the loop, shared by every plant, is not
    (each benchmark leaves that plant's small module in the cache).

    Returns
    -------
    dict
        ``new_plant_s``, the whole first :func:`simulate` call.
    """
    import sympy as sp

    from fvsafc.model.plant import state
    from fvsafc.simulation.simulator import simulate

    plant, controllers = _example1()
    simulate(plant, controllers, 0.1)  # the shared loop is in this process before the timing
    term = sp.Float(f"{time.time_ns() % 10**9 + 1}e-27") * state(2)[0]
    new = plant.with_changes(name="example1-new-terms", f=(plant.f[0] + term, *plant.f[1:]))
    start = time.perf_counter()
    simulate(new, controllers, 0.1)
    return {"new_plant_s": time.perf_counter() - start}


def bench_batch(n: int = 1000, *, t_final: float = 10.0, dt: float = 1e-3, seed: int = 0,
                spread: float = 0.5) -> dict:
    """:func:`simulate_batch` of ``n`` seeded Example 1 cases on all cores.

    Case b starts from ``x0 + U[-spread, spread]`` with weights U[0, 1], drawn from
    ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    n : int, optional
        Number of cases, >= 1; 1000 by default, the size of the target.
    t_final : float, optional
        Horizon (s) of every case; 10 s by default.
    dt : float, optional
        Control period (s); 1 ms by default.
    seed : int, optional
        Seed of the initial states and weights, also passed to ``simulate_batch``; 0 by
        default.
    spread : float, optional
        Half-width of the uniform perturbation of every component of ``x0``; 0.5 by default.

    Returns
    -------
    dict
        ``batch_s`` (whole call), ``batch_loop_s`` (compiled region), ``batch_n``,
        ``batch_1000_s`` (``batch_s`` scaled to 1000 cases when ``n != 1000``),
        ``batch_diverged``, ``threads``.

    Raises
    ------
    ValueError
        If ``n < 1``.
    """
    import numba

    from fvsafc.simulation.simulator import simulate_batch

    plant, controllers = _example1()
    n = int(n)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    n_rules = controllers[0].basis_f.n_rules
    x0 = np.asarray(plant.x0) + rng.uniform(-spread, spread, (n, plant.n_states))
    weights = rng.uniform(0.0, 1.0, (n, plant.n_loops, 2, n_rules))
    simulate_batch(plant, controllers, x0[:2], weights[:2], 10 * dt, dt=dt)  # compile or load
    start = time.perf_counter()
    res = simulate_batch(plant, controllers, x0, weights, t_final, dt=dt, seed=seed)
    elapsed = time.perf_counter() - start
    return {"batch_s": elapsed, "batch_loop_s": res.wall_time_s, "batch_n": n,
            "batch_1000_s": elapsed * 1000 / n, "batch_diverged": int(res.diverged.sum()),
            "threads": int(numba.get_num_threads())}


def bench_python_control(*, horizon: float = 0.5, t_final: float = 10.0,
                         dt: float = 1e-3) -> dict:
    """The loop as the discrete-time ``control.nlsys`` of :func:`fvsafc.design.interop.to_nlsys`.

    Measured over ``horizon`` seconds and scaled linearly per step to ``t_final``. Not part of
    :func:`run_bench`: that system carries the whole delay history in its state (about 33 000
    states for Example 1), so its time says more about the layout than about python-control;
    the benchmark's peer is :func:`fvsafc.benchmarks.peers.careful_nlsys`.

    Parameters
    ----------
    horizon : float, optional
        Horizon (s) actually simulated; 0.5 s by default.
    t_final : float, optional
        Horizon (s) the time is scaled to; 10 s by default.
    dt : float, optional
        Control period (s), the sampling time of the discrete-time system; 1 ms by default.

    Returns
    -------
    dict
        ``python_control_ms_per_run`` (scaled), ``python_control_measured_s``,
        ``python_control_horizon_s``, ``python_control_steps``, ``python_control_build_s``,
        ``python_control_states``.
    """
    from fvsafc.design.interop import to_nlsys

    plant, controllers = _example1()
    start = time.perf_counter()
    loop = to_nlsys(plant, controllers, horizon, dt=dt)
    build = time.perf_counter() - start
    start = time.perf_counter()
    loop.response()
    measured = time.perf_counter() - start
    n_short = loop.loop.n_steps
    n_full = int(round(t_final / dt))
    return {"python_control_ms_per_run": 1e3 * measured / n_short * n_full,
            "python_control_measured_s": measured, "python_control_horizon_s": float(horizon),
            "python_control_steps": n_short, "python_control_build_s": build,
            "python_control_states": int(loop.sys.nstates)}


def check_targets(result: dict) -> list[dict]:
    """One row per target: figure, comparison, target, measured, passed.

    Parameters
    ----------
    result : dict
        Figures by name, as :func:`run_bench` collects them; a missing figure is "not run".

    Returns
    -------
    list of dict
        One row per entry of :data:`TARGETS`, with keys ``figure``, ``target`` (comparison and
        value as text, e.g. ``"<= 10"``), ``measured`` (the figure or None) and ``passed``
        (bool, or None if not measured or, with ``note``, measured on another workload than
        :data:`TARGET_WORKLOAD`).
    """
    ops = {"<=": lambda a, b: a <= b, "<": lambda a, b: a < b, ">=": lambda a, b: a >= b}
    off = [k for k, v in TARGET_WORKLOAD.items() if k in result and result[k] != v]
    rows = []
    for name, (op, target) in TARGETS.items():
        value = result.get(name)
        row = {"figure": name, "target": f"{op} {target:g}", "measured": value,
               "passed": None if value is None else bool(ops[op](value, target))}
        if value is not None and off and name in WORKLOAD_TARGETS:
            row["passed"] = None
            row["note"] = "n/a: the target is for 10 s at 1 ms"
        rows.append(row)
    return rows


def machine() -> dict:
    """What the figures were measured on: processor, cores, clock, load, library versions.

    The targets are absolute times on one machine; a figure without its machine (and the
    load it ran under: this suite's VM varies by 10-50 % with it) cannot be compared.

    Returns
    -------
    dict
        ``processor`` and ``mhz_reported`` (from /proc/cpuinfo where there is one: a VM
        reports its base clock, not the boost it runs at), ``cores``, ``numba_threads``,
        ``avx2`` and ``fma`` (None where unknown), ``load_1min`` at the start (None where
        unknown), and the versions of python, numpy, numba and llvmlite.
    """
    import platform

    import llvmlite
    import numba

    info: dict = {"processor": platform.processor() or platform.machine(),
                  "mhz_reported": None, "cores": os.cpu_count(),
                  "numba_threads": numba.config.NUMBA_NUM_THREADS, "avx2": None, "fma": None}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        text = ""
    fields = dict(line.split(":", 1) for line in text.splitlines()[:40] if ":" in line)
    fields = {k.strip(): v.strip() for k, v in fields.items()}
    if fields:
        info["processor"] = fields.get("model name", info["processor"])
        mhz = fields.get("cpu MHz")
        info["mhz_reported"] = float(mhz) if mhz else None
        flags = fields.get("flags", "").split()
        info["avx2"], info["fma"] = "avx2" in flags, "fma" in flags
    try:
        info["load_1min"] = os.getloadavg()[0]
    except (OSError, AttributeError):
        info["load_1min"] = None
    info.update(python=platform.python_version(), numpy=np.__version__,
                numba=numba.__version__, llvmlite=llvmlite.__version__)
    return info


def run_bench(*, batch: int = 1000, repeat: int = 20, t_final: float = 10.0,
              dt: float = 1e-3, python_control_horizon: float = 0.5, fresh: bool = True,
              bounds: bool = True, basis_kwargs: dict | None = None,
              jitcdde_horizon: float = 0.0) -> dict:
    """Every benchmark, sequentially; a flat dict of figures plus ``checks`` and ``notes``.

    Parameters
    ----------
    batch : int
        Cases of the batch benchmark (the target is for 1000).
    repeat : int
        Runs of the single-run benchmark (best taken).
    t_final, dt : float
        Horizon and control period of the runs (10 s at 1 ms for the targets).
    python_control_horizon : float
        Horizon actually simulated by the peers (scaled to ``t_final``).
    fresh, bounds : bool
        Run the fresh-process and the bounds benchmarks.
    basis_kwargs : dict, optional
        Sizes for :func:`fvsafc.benchmarks.fuzzy_basis.bench_basis`.
    jitcdde_horizon : float, optional
        Horizon (s) of the jitcdde peer; 0 (not run) by default.

    Returns
    -------
    dict
        ``workload``, ``machine`` (:func:`machine`), the figures of :func:`bench_simulate`,
        :func:`bench_compile_fresh`, :func:`bench_new_plant`, :func:`bench_batch` and
        :func:`bench_python_control`,
        ``ratio``, the basis figures prefixed ``basis_``, ``bounds`` (if run), ``checks`` (the
        rows of :func:`check_targets`) and ``notes`` (list of str).
    """
    from fvsafc.benchmarks.flops import flops_per_step
    from fvsafc.benchmarks.fuzzy_basis import bench_basis
    from fvsafc.benchmarks.libm_floor import bench_libm_floor
    from fvsafc.benchmarks.peers import bench_peers

    out: dict = {"workload": f"example1-nominal, {t_final:g} s at {dt * 1e3:g} ms",
                 "machine": machine(), "t_final_s": float(t_final), "dt_s": float(dt)}
    notes = []
    out.update(bench_simulate(repeat=repeat, t_final=t_final, dt=dt))
    if fresh:
        out.update(bench_compile_fresh(t_final=t_final))
    out.update(bench_new_plant())
    out.update(bench_batch(batch, t_final=t_final, dt=dt))
    if batch != 1000:
        notes.append(f"batch_1000_s scaled linearly from {batch} case{'s' if batch != 1 else ''}"
                     + (" (one case keeps one thread busy: an upper side)"
                        if batch < out["threads"] else ""))
    plant, controllers = _example1()
    out.update(bench_peers(plant, controllers, horizon=python_control_horizon,
                           t_final=t_final, dt=dt, ms_per_run=out["ms_per_run"],
                           jitcdde_horizon=jitcdde_horizon))
    notes += out.pop("peer_notes")
    out["python_control_steps"] = int(round(python_control_horizon / dt))
    out["ratio"] = out["python_control_ratio"]
    notes.append(f"peers (python-control, reference) measured over "
                 f"{python_control_horizon:g} s ({out['python_control_steps']} steps) and "
                 f"scaled linearly per step to {t_final:g} s")
    cost = flops_per_step(plant, controllers)
    out.update(cost)
    floor = bench_libm_floor(repeat=repeat, t_final=t_final, dt=dt,
                             ms_per_run=out["ms_per_run"])
    out.update(floor)
    notes.append(f"libm floor: the {sum(floor['libm_calls_per_step'].values())} libm calls per "
                 f"step of the run ({floor['libm_calls_per_step']}), made alone in one compiled "
                 f"loop, take {floor['libm_ms_per_run']:.2f} ms per run, "
                 f"{100 * floor['libm_share']:.0f} % of ms_per_run: a loop calling the C "
                 f"library one value at a time cannot go below it")
    out["gflops"] = cost["flops_per_step"] * out["n_steps"] / (out["ms_per_run"] * 1e-3) / 1e9
    notes.append("flops counted from the generated expressions after CSE (sympy count_ops) "
                 "and from the kernels' loop bodies; libm calls (pow, sin, exp) counted apart")
    basis = bench_basis(**(basis_kwargs or {}))
    out.update({f"basis_{k}": v for k, v in basis.items()})
    if bounds:
        out["bounds"] = bench_bounds()
        out["settling_time_evals_per_s"] = out["bounds"]["evals_per_s"]
    out["checks"] = check_targets(out)
    out["figures"] = figures_with_targets(out)
    out["notes"] = notes
    return out


def _unit(name: str) -> str:
    if name in _UNITS:
        return _UNITS[name]
    for suffix, unit in (("_ms_per_run", "ms"), ("_ms", "ms"), ("_ns", "ns"), ("_s", "s"),
                         ("_ratio", "x")):
        if name.endswith(suffix):
            return unit
    return ""


def figures_with_targets(result: dict) -> dict:
    """Every numeric figure of ``result`` with its unit and its target (None if it has none).

    Parameters
    ----------
    result : dict
        Figures by name, as :func:`run_bench` collects them.

    Returns
    -------
    dict
        name -> ``{"value", "unit", "target"}``; ``target`` is the text of
        :data:`TARGETS` (e.g. ``"<= 5"``) or None.
    """
    out = {}
    for name, value in result.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        op_target = TARGETS.get(name)
        out[name] = {"value": value, "unit": _unit(name),
                     "target": None if op_target is None else f"{op_target[0]} {op_target[1]:g}"}
    return out


def _fmt(value) -> str:
    return fmt(value) if isinstance(value, float) else str(value)


def format_table(result: dict) -> str:
    """Readable table: targets first (figure, target, measured, pass/fail), then the rest.

    Parameters
    ----------
    result : dict
        Output of :func:`run_bench`; needs ``checks``, and may hold ``workload`` and
        ``notes``.

    Returns
    -------
    str
        The table, the other figures (nested dicts one line per entry) and the notes, as lines
        joined by newlines.
    """
    m = result.get("machine") or {}
    on = (f" on {m.get('processor')}, {m.get('cores')} cores"
          + (f", {m['mhz_reported']:.0f} MHz reported" if m.get("mhz_reported") else "")
          + (f", load {m['load_1min']:.2f}" if m.get("load_1min") is not None else "")
          if m else "")
    lines = [f"fvsafc bench -- {result.get('workload', '')}{on}", "",
             f"{'figure':<28}{'target':>10}{'measured':>14}  result"]
    for row in result["checks"]:
        unit = _UNITS.get(row["figure"], "")
        measured = "--" if row["measured"] is None else f"{row['measured']:.4g} {unit}"
        verdict = row.get("note") or {True: "pass", False: "FAIL", None: "not run"}[row["passed"]]
        lines.append(f"{row['figure']:<28}{row['target']:>10}{measured:>14}  {verdict}")
    lines += ["", "other figures:"]
    skip = ({row["figure"] for row in result["checks"]}
            | {"checks", "notes", "workload", "figures"})
    for key, value in result.items():
        if key in skip:
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                lines.append(f"  {key}.{sub:<24} {_fmt(v)}")
        else:
            lines.append(f"  {key:<28} {_fmt(value)}")
    if result.get("notes"):
        lines += ["", "notes:"] + [f"  - {n}" for n in result["notes"]]
    return "\n".join(lines)
