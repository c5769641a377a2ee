"""``fvsafc export c``: the experiment's controllers as C, and the check against the simulator.

:func:`deployment` resolves an example name or an experiment file into the plant, the loop
controllers, the run options and the initial weights, exactly as ``fvsafc simulate`` runs
them. :func:`check` compiles the library (double, and float with ``-DFVSAFC_FLOAT``), runs the
closed loop with it (:func:`fvsafc.deploy.closed_loop.run_closed_loop`), and reports the
largest deviation of u, s, the weight norm ||v||, the estimates and the state from the
simulator's traces over the whole run, and the C step's cost per control period. Its verdict
(:data:`VERDICTS`) judges the code by the shadow run (the C on the simulator's trajectory), by
the mirror where the closed loop leaves round-off (the simulator's controller on the C's own
trajectory), and the closed loop against the loop's own sensitivity to round-off
(:func:`verdict`).
"""

from __future__ import annotations

import inspect
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvsafc.deploy.c_build import BENCH_C, CController, compile_shared
from fvsafc.deploy.closed_loop import MIRRORED, mirror, run_closed_loop
from fvsafc.deploy.tables import controller_library
from fvsafc.examples.registry import EXAMPLE_NAMES, example_spec
from fvsafc.experiments.build import build, initial_weights, n_rules
from fvsafc.experiments.experiment import Experiment, load_experiment
from fvsafc.simulation.budget import check_run_size
from fvsafc.simulation.setup import control_grid
from fvsafc.simulation.simulator import simulate

__all__ = ["Deployment", "deployment", "check", "check_size", "verdict", "TOLERANCE",
           "SENSITIVITY_FACTOR", "VERDICTS", "COMPARED"]

#: Largest deviation of u, s and ||v|| of the double build, relative to the largest |value| of
#: the simulator's trace, loop by loop (:func:`_deviation`): round-off level.
TOLERANCE = 1e-9

#: How many times the simulator's own movement under a last-bit change of its initial weights
#: a closed-loop deviation may reach and still be the loop's amplification of round-off. The
#: ratio measured where the closed loop left round-off (docs/deploying.md, six runs) was 0.13 to
#: 8.6: the C's closed loop is one more round-off-perturbed run, whose deviation grows at the
#: same events (e' crossing 0) by amounts that differ from run to run.
SENSITIVITY_FACTOR = 100.0
#: Outcomes of the check: the C and its closed loop agree with the simulator at round-off;
#: the C agrees with the simulator's controller on both trajectories (shadow and mirror) and
#: its closed loop moves beyond round-off by no more than the loop's sensitivity explains; the
#: C disagrees with the simulator.
VERDICTS = ("passed", "sensitive", "failed")

#: Compared traces: result key -> SimResult attribute.
COMPARED = {"u": "u", "s": "s", "v_norm": "v_norm", "fhat": "fhat", "ghat": "ghat",
            "eps": "eps", "x": "x"}
#: The traces the tolerance applies to.
CHECKED = ("u", "s", "v_norm")
#: Run options of a deployment (keywords of simulate).
_RUN_OPTIONS = ("t_final", "dt", "substeps", "seed", "band", "divergence_bound")
#: Status of a C closed loop by the return code of its run.
_STATUS = {0: "ok", 1: "diverged", 2: "delay_lookup_failed"}


@dataclass(frozen=True)
class Deployment:
    """What one ``fvsafc export c`` target runs.

    Attributes
    ----------
    title : str
        One line naming the experiment.
    plant : Plant
        The plant (1).
    controllers : tuple of LoopController
        One per loop.
    simulation : dict
        ``t_final, dt, substeps, seed, band, divergence_bound``.
    weights : ndarray (n_loops, 2, N)
        Initial weights.
    """

    title: str
    plant: object
    controllers: tuple
    simulation: dict
    weights: np.ndarray


def deployment(target: str | Experiment) -> Deployment:
    """The plant, controllers, run options and weights of an example or an experiment file.

    Parameters
    ----------
    target : str or Experiment
        ``example1`` or ``example2`` (nominal plant, the paper's FVSAFC loops (15), eps
        oracle, seed 0, 10 s at 1 ms, as ``fvsafc simulate``), or an experiment file: its first
        case, as ``fvsafc simulate FILE.toml``; or the file already loaded (a file that can
        be read once only, such as a pipe, is not read again).

    Returns
    -------
    Deployment

    Raises
    ------
    ParameterError
        For an invalid file (its message names the key).
    """
    if isinstance(target, str) and target in EXAMPLE_NAMES:
        spec = example_spec(target)
        plant = spec.plant("nominal")
        ctrls = tuple(spec.controllers("oracle"))
        rules = next((c.basis_f.n_rules for c in ctrls if c.uses_fuzzy), 1)
        # The run fvsafc simulate makes: simulate()'s defaults, and the weights it draws
        # from the seed when none are given.
        sim = {k: v.default for k, v in inspect.signature(simulate).parameters.items()
               if k in _RUN_OPTIONS}
        return Deployment(f"{target} (nominal), fvsafc, eps oracle", plant, ctrls, sim,
                          initial_weights(sim["seed"], plant.n_loops, rules))
    exp = target if isinstance(target, Experiment) else load_experiment(target)
    case = next(exp.cases(limit=1))
    cfg = exp.resolve(case.params, case.seed)
    b = build(cfg)
    s = dict(b.simulation)
    sim = {k: s[k] for k in _RUN_OPTIONS}
    title = (f"{exp.name}: {cfg['controller']['kind']} (eps {cfg['controller']['eps_source']}),"
             f" first case")
    return Deployment(title, b.plant, tuple(b.controllers), sim,
                      initial_weights(s["weights_seed"], b.plant.n_loops, n_rules(b)))


def _deviation(sim: np.ndarray, c: np.ndarray) -> dict:
    """The largest deviation of ``c`` from ``sim``, relative column by column.

    Each column (a loop's u, s or ||v||, one state) is judged against its own largest |value|:
    loops in other units or of other sizes (a cart in m beside a wheel in deg) must not lend
    their scale to a loop whose values are small. The worst column's ``max_abs`` and ``scale``
    are returned with it (``column``, 0-based), so that ``relative = max_abs / scale``.
    """
    n = min(len(sim), len(c))
    if n == 0 or np.size(sim) == 0:
        return {"max_abs": 0.0, "scale": 0.0, "relative": 0.0, "column": 0}
    sim_n = np.asarray(sim[:n], float).reshape(n, -1)
    diff = np.abs(np.asarray(c[:n], float).reshape(n, -1) - sim_n)
    worst = np.max(diff, axis=0)            # NaN propagates: a NaN column is the worst
    scale = np.max(np.abs(sim_n), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(scale > 0, worst / np.where(scale > 0, scale, 1.0), worst)
    nan = np.flatnonzero(np.isnan(relative))
    k = int(nan[0]) if nan.size else int(np.argmax(relative))
    return {"max_abs": float(worst[k]), "scale": float(scale[k]),
            "relative": float(relative[k]), "column": k}


def _first_nonfinite(u: np.ndarray) -> int | None:
    """First step whose u (any loop) is not finite, or None."""
    rows = np.asarray(u, float).reshape(len(u), -1)
    bad = np.flatnonzero(~np.isfinite(rows).all(axis=1))
    return int(bad[0]) if bad.size else None


def _bench(ctrl: CController, dep: Deployment, run: dict, repeats: int) -> float:
    inputs = {k: np.ascontiguousarray(v[:run["steps"]]) for k, v in run["inputs"].items()}
    n = run["steps"]
    us = np.zeros((n, dep.plant.n_loops), ctrl.dtype)
    best = np.inf
    for _ in range(repeats):
        ctrl.init(dep.weights, dep.plant.x0)
        start = time.perf_counter()
        ctrl.bench(n, inputs["x"], inputs["x_tau"], inputs["ref"], inputs["lumped"], us)
        best = min(best, time.perf_counter() - start)
    return best / max(n, 1) * 1e9


def _mirror(dep: Deployment, res, run: dict, tolerance: float) -> dict | None:
    """The mirror of the double build's closed loop where it left the simulator's trajectory
    (a deviation of u, s or ||v|| beyond ``tolerance``), else None: the C's deviation from the
    simulator's controller fed the C closed loop's own inputs."""
    if all(_deviation(getattr(res, key), run[key])["relative"] <= tolerance for key in CHECKED):
        return None
    ref = mirror(dep.controllers, dep.weights, run, dt=dep.simulation["dt"])
    return {"steps": run["steps"],
            "deviation": {key: _deviation(ref[key], run[key]) for key in MIRRORED}}


def _sensitivity(dep: Deployment, res, horizon: float) -> dict:
    """Per trace of :data:`COMPARED`, the larger deviation of the simulator's own run under a
    last-bit change of its initial weights, each way: how much the loop amplifies round-off."""
    s = dep.simulation
    worst: dict = {}
    for toward in (np.inf, -np.inf):
        other = simulate(dep.plant, list(dep.controllers), horizon, dt=s["dt"],
                         substeps=s["substeps"], seed=s["seed"],
                         weights=np.nextafter(dep.weights, toward), band=s["band"],
                         divergence_bound=s["divergence_bound"])
        for key, attr in COMPARED.items():
            d = _deviation(getattr(res, attr), getattr(other, attr))
            if key not in worst or not d["relative"] <= worst[key]["relative"]:
                worst[key] = d
    return worst


def verdict(closed_loop: dict, shadow: dict, perturbed: dict, mirrored: dict | None = None, *,
            tolerance: float = TOLERANCE, factor: float = SENSITIVITY_FACTOR) -> tuple:
    """Judge the double build's deviations: the code by the shadow run and the mirror, the
    closed loop against the loop's own sensitivity.

    For each of u, s and ||v||: the shadow run (the C fed the simulator's very inputs) must stay
    within ``tolerance``, else the C disagrees with the simulator. The closed loop's deviation
    within ``tolerance`` passes. Beyond it the C's trajectory has left the simulator's, and the
    code is judged there too: the mirror (the simulator's controller fed the C closed loop's
    inputs) must stay within ``tolerance`` of the C. The deviation is then explained by the
    loop's amplification of round-off when it is at most ``factor`` times the simulator's own
    deviation under a last-bit change of its initial weights, and is a failure otherwise.

    Parameters
    ----------
    closed_loop, shadow, perturbed : dict
        Per trace of :data:`COMPARED`, a deviation (``relative`` is read): the C closed loop,
        the shadow run and the perturbed simulator against the simulator's run.
    mirrored : dict, optional
        Per trace of :data:`~fvsafc.deploy.closed_loop.MIRRORED`, the C closed loop's deviation
        from the mirror; required when a closed-loop deviation exceeds ``tolerance`` (without
        it such a deviation is a failure: nothing judges the code where the C went).
    tolerance : float
        Round-off level of the relative deviations.
    factor : float
        :data:`SENSITIVITY_FACTOR`.

    Returns
    -------
    verdict : str
        One of :data:`VERDICTS`.
    reasons : list of str
        What makes it ``failed``.
    sensitive : list of str
        The closed-loop deviations beyond ``tolerance`` that the sensitivity explains, as
        ``u 7.8e-08 (1.1x)``: the deviation and its ratio to the simulator's own.
    """
    reasons, sensitive = [], []
    for key in CHECKED:
        rel = shadow[key]["relative"]
        if not rel <= tolerance:
            reasons.append(f"shadow: relative deviation of {key} {rel:.3g} exceeds "
                           f"{tolerance:g}")
    left = [key for key in CHECKED if not closed_loop[key]["relative"] <= tolerance]
    if left and mirrored is None:
        reasons.append(f"closed loop: {', '.join(left)} beyond {tolerance:g} and no mirror on "
                       f"the C's own trajectory to judge the code there")
    for key in CHECKED if left and mirrored is not None else ():
        rel = mirrored[key]["relative"]
        if not rel <= tolerance:
            reasons.append(f"mirror: relative deviation of {key} {rel:.3g} exceeds "
                           f"{tolerance:g} (the simulator's controller on the C closed loop's "
                           f"own inputs)")
    for key in CHECKED:
        rel, own = closed_loop[key]["relative"], perturbed[key]["relative"]
        if rel <= tolerance:
            continue
        if rel <= factor * own:
            sensitive.append(f"{key} {rel:.2g} ({rel / own:.2g}x)")
        else:
            reasons.append(f"closed loop: relative deviation of {key} {rel:.3g} exceeds "
                           f"{tolerance:g} and {factor:g} times the simulator's own "
                           f"{own:.3g} under a last-bit change of its initial weights")
    return ("failed" if reasons else "sensitive" if sensitive else "passed"), reasons, sensitive


def check_size(dep: Deployment, t_final: float | None = None) -> None:
    """Refuse a check whose simulator run is over the memory or time ceiling, before any file
    is written or compiled.

    Parameters
    ----------
    dep : Deployment
    t_final : float, optional
        Horizon of the check (s); the experiment's by default.

    Raises
    ------
    ParameterError
        As :func:`fvsafc.simulation.budget.check_run_size`.
    """
    s = dep.simulation
    horizon = float(t_final if t_final is not None else s["t_final"])
    n_steps, h = control_grid(horizon, s["dt"], s["substeps"])
    check_run_size(dep.plant.sampled_data_form(h), n_steps, s["dt"], s["substeps"],
                   dep.weights.shape[2], traced=True, what="check run")


def check(dep: Deployment, files: dict[str, str] | None = None, *, t_final: float | None = None,
          build_dir: Path | None = None, repeats: int = 5, tolerance: float = TOLERANCE) -> dict:
    """Compile the library, run the closed loop with it and compare with the simulator.

    Two runs per build (double, and float with ``-DFVSAFC_FLOAT``):

    - ``closed_loop``: the plant under the C controller's u, against the simulator's run;
    - ``shadow``: the plant under the simulator's u, the C controller stepped alongside on the
      very signals the simulator's controller read (the code compared without the closed
      loop's amplification of round-off).

    Where the double build's closed loop leaves ``tolerance``, its trajectory is no longer the
    simulator's, and a ``mirror`` compares the code there: the simulator's controllers stepped
    on the inputs that closed loop gave the C (:func:`fvsafc.deploy.closed_loop.mirror`).

    The double build is judged (:func:`verdict`): ``failed`` if the shadow run's or the
    mirror's u, s or ||v|| leaves ``tolerance`` (relative to the largest value of each
    trace), the plant under the simulator's u leaves its trajectory, the closed loop does not
    run to the simulator's end with its status, or the closed loop's deviation exceeds both
    ``tolerance`` and :data:`SENSITIVITY_FACTOR` times the simulator's own movement under a
    last-bit change of its initial weights (``perturbed``, the scale of round-off amplification
    in this loop); else ``sensitive`` if a closed-loop deviation exceeds ``tolerance``; else
    ``passed``.

    Parameters
    ----------
    dep : Deployment
        From :func:`deployment`.
    files : dict of str to str, optional
        The library's files; by default generated from ``dep``.
    t_final : float, optional
        Horizon (s); by default the deployment's.
    build_dir : Path, optional
        Where to compile; by default a temporary directory.
    repeats : int
        Timing repeats (the fastest counts).
    tolerance : float
        Largest relative deviation of u, s and ||v|| of the double build.

    Returns
    -------
    dict
        ``verdict`` (of :data:`VERDICTS`), ``passed`` (the verdict is ``passed``),
        ``reasons`` (what failed), ``sensitive`` (the closed-loop deviations the sensitivity
        explains), ``tolerance``, ``sensitivity_factor``, ``t_final``, ``steps`` and
        ``status`` of the simulator's run, ``perturbed`` (``deviation``: the simulator's own
        under a last-bit change of its initial weights), ``sensitivity`` (its u), ``note``
        (where the float build's u first is not finite, if it is not; else empty), and per
        build (``double``, ``float``): ``closed_loop``
        (``status``, ``steps``, ``deviation``), ``shadow`` (``deviation``), ``mirror``
        (``steps`` and ``deviation`` of the closed loop from the mirror, per trace of
        :data:`~fvsafc.deploy.closed_loop.MIRRORED`; None for the float build and where the
        closed loop stayed within ``tolerance``), ``ns_per_step``
        and ``first_nonfinite_u`` (the first step of each run whose u is not finite, or None);
        a deviation holds per trace of :data:`COMPARED` ``max_abs``, ``scale`` and
        ``relative``; ``message``: the simulator's message (where a run that stopped early
        stopped, and why).
    """
    s = dict(dep.simulation)
    horizon = float(t_final if t_final is not None else s["t_final"])
    if files is None:
        files = controller_library(dep.plant, dep.controllers, dt=s["dt"], title=dep.title)
    res = simulate(dep.plant, list(dep.controllers), horizon, dt=s["dt"],
                   substeps=s["substeps"], seed=s["seed"], weights=dep.weights, band=s["band"],
                   divergence_bound=s["divergence_bound"])
    rules = dep.weights.shape[2]
    perturbed = _sensitivity(dep, res, horizon)
    out = {"t_final": horizon, "steps": int(len(res.t)), "status": res.status,
           "message": res.message, "tolerance": tolerance, "sensitivity_factor": SENSITIVITY_FACTOR,
           "perturbed": {"deviation": perturbed}, "sensitivity": perturbed["u"]["relative"]}
    opts = {"t_final": horizon, "dt": s["dt"], "substeps": s["substeps"], "seed": s["seed"],
            "divergence_bound": s["divergence_bound"]}
    with tempfile.TemporaryDirectory(prefix="fvsafc-c-") as tmp:
        root = Path(build_dir) if build_dir is not None else Path(tmp)
        for label, single in (("double", False), ("float", True)):
            so = compile_shared({**files, "fvsafc_bench.c": BENCH_C}, root / label,
                                single=single)
            ctrl = CController(so, dep.plant.n_loops, dep.plant.n_states, rules, single=single)
            run = run_closed_loop(dep.plant, dep.controllers, ctrl, dep.weights, **opts)
            shadow = run_closed_loop(dep.plant, dep.controllers, ctrl, dep.weights,
                                     drive=res.u, **opts)
            if label == "double":
                mirrored = _mirror(dep, res, run, tolerance)
            out[label] = {
                "closed_loop": {"status": _STATUS[run["code"]], "steps": run["steps"],
                                "deviation": {key: _deviation(getattr(res, attr), run[key])
                                              for key, attr in COMPARED.items()}},
                "shadow": {"steps": shadow["steps"],
                           "deviation": {key: _deviation(getattr(res, attr), shadow[key])
                                         for key, attr in COMPARED.items()}},
                "mirror": mirrored if label == "double" else None,
                "ns_per_step": _bench(ctrl, dep, run, repeats),
                "first_nonfinite_u": {"closed_loop": _first_nonfinite(run["u"]),
                                      "shadow": _first_nonfinite(shadow["u"])}}
    d = out["double"]
    loop = d["closed_loop"]
    out["verdict"], reasons, out["sensitive"] = verdict(
        loop["deviation"], d["shadow"]["deviation"], perturbed,
        d["mirror"]["deviation"] if d["mirror"] else None, tolerance=tolerance)
    runs = []
    if loop["steps"] != out["steps"] or loop["status"] != res.status:
        runs.append(f"the C closed loop ran {loop['steps']} steps ({loop['status']}), the "
                    f"simulator {out['steps']} ({res.status})")
    if d["shadow"]["deviation"]["x"]["max_abs"] != 0.0:
        # The plant under the simulator's own u must retrace its run to the bit.
        runs.append("the plant driven by the simulator's u left the simulator's trajectory")
    if runs:
        out["verdict"] = "failed"
    out["reasons"] = runs + reasons
    out["passed"] = out["verdict"] == "passed"
    notes = []
    bad = out["float"]["first_nonfinite_u"]
    for run_name in ("shadow", "closed_loop"):
        if bad[run_name] is not None:
            k = bad[run_name]
            notes.append(f"the float build's u is not finite from step {k} (t = "
                         f"{k * s['dt']:.6g} s) of its {run_name.replace('_', ' ')} run: in single "
                         f"precision the law overflows or meets a singular point there (fvsafc "
                         f"validate names the law's); deploy the double build")
            break
    out["note"] = "; ".join(notes)
    return out
