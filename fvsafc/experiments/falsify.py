"""Falsification: search initial states, delays and disturbances for the worst case.

The reaching-phase claim behind (30)-(32) is that |s| falls into the boundary layer
``|s| <= delta`` (33)-(34) no later than the reaching time of the two-power law
``s' = -k1 sig(s)^omega1 - k2 sig(s)^omega2`` from s(0)
(:func:`fvsafc.theory.bounds.reaching_time`, the exact value that (32) bounds), and stays there.
The closed loop (22) multiplies that law by ``mu2 sigma2 |e'|^(mu2-1)``, which the paper's
argument drops, so the claim can fail.
:func:`falsify` lets scipy's differential evolution search the box ``[falsify.bounds]`` of an
experiment file (any sweepable path: initial-state components, plant parameters in the delay
or the disturbance, gains) for

- ``reaching_ratio``: the largest ``t_entry / T_bound`` over the loops, ``t_entry`` the first
  time |s| <= delta on the traced run (``t_final`` if never: the ratio is then a lower bound).
  (22) multiplies the law by N, so this ratio is near 1/N by construction: it cannot falsify
  (32); the three objectives below can;
- ``layer_exit``: the largest ``max |s| / delta`` after the first entry (> 1: the run left the
  layer it had reached), delta the run's tail-based layer;
- ``theta_ratio``: the largest ``theta(t_r) / T`` (:mod:`fvsafc.simulation.reaching`): the
  N-time of the entry into the self-consistent layer against the corrected Lemma 1 time of
  the pure law from |s0| to delta (> 1: reaching was slower than the bound; a loop that never
  enters scores ``theta(T_end) / T``, a lower bound);
- ``layer_invariance``: the largest ``max |s| / delta`` after t_r, for the self-consistent
  layer (D = sup |Delta| over [t_r, T_end]); > 1 contradicts (33)-(35);
- ``error_bounds``: the largest of ``|e| / (36)`` and ``|e'| / (37)`` once |e| is inside (36)
  after t_r (> 1 contradicts (35)-(37)).

All but ``layer_exit`` read the two-power law (15): with a controller that has no loop on it
(``linear-smc``, a ``sliding`` kind with another reaching law) they are refused before the
search, which would score 0 everywhere.

Every evaluation is a full traced run (:func:`fvsafc.experiments.build.simulate_config`); the
case seed (initial weights) is the experiment's first seed. The worst case found is written
(atomically) as an experiment file without a sweep, which ``fvsafc simulate`` replays exactly.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.common.files import write_text_atomic
from fvsafc.common.progress import bar as progress_bar
from fvsafc.experiments.build import build, n_rules, simulate_config
from fvsafc.experiments.config import Experiment, assign
from fvsafc.experiments.schema import OBJECTIVES, load_experiment
from fvsafc.experiments.toml_writer import config_document, dumps_toml
from fvsafc.simulation.budget import TRACED_CALL_S, check_study_time, typical_run_seconds
from fvsafc.simulation.simulator import SimulationDiverged
from fvsafc.theory.bounds import reaching_time

__all__ = ["falsify", "FalsifyResult", "evaluate", "Evaluation"]

#: Objective value of a diverged run: worse than any finite ratio the search can meet.
DIVERGED_SCORE = 1e6


@dataclass
class Evaluation:
    """One traced run scored for falsification, per loop where a bound applies.

    Attributes
    ----------
    score : float
        The objective's value (:data:`DIVERGED_SCORE` for a diverged run, -1 for a point the
        simulator refuses).
    reaching_ratio : float
        Largest ``t_entry / T_bound`` over the loops with a two-power law.
    layer_exit : float
        Largest ``max |s| / delta`` after the first entry.
    t_entry, t_bound, delta, s0 : list
        Per loop: first time ``|s| <= delta`` (None: never), the exact reaching time of the
        two-power law (None without one), the run's layer (33)-(34) and ``s(0)``. This
        ``delta`` is the reaching metric's (D = max |eps| over the run's tail, never below the
        settle band, so the band where the tail's D is smaller); ``reaching[i]["layer"]`` is
        the self-consistent layer (D over [t_r, T_end]), which the N-time objectives use.
    diverged : bool
        The run diverged.
    error : str
        The simulator's message when it diverged or refused the point.
    theta_ratio : float
        Largest ``theta(t_r) / T`` over the two-power loops (N-time against the corrected
        Lemma 1 time to the self-consistent layer).
    layer_invariance : float
        Largest ``max |s| / delta`` after t_r for the self-consistent layer.
    error_bounds : float
        Largest ``|e| / (36)`` or ``|e'| / (37)`` once |e| is inside (36) after t_r.
    theta_ratio_low : float or None
        The same ratio one sample before the entry, on the loop of ``theta_ratio``: the entry
        lies between the two samples, so only above 1 is the bound exceeded beyond the
        sampling (None: no entry).
    reaching : list of dict
        Per loop, :func:`fvsafc.simulation.reaching.loop_reaching`.
    """

    score: float
    reaching_ratio: float            # max over loops of t_entry / T_bound
    layer_exit: float                # max over loops of max |s| / delta after the entry
    t_entry: list[float | None]      # first time |s| <= delta (None: never)
    t_bound: list[float | None]      # exact two-power reaching time from s(0)
    delta: list[float]
    s0: list[float]
    diverged: bool = False
    error: str = ""
    theta_ratio: float = 0.0
    layer_invariance: float = 0.0
    error_bounds: float = 0.0
    theta_ratio_low: float | None = None
    reaching: list[dict] = field(default_factory=list)

    def theta_reading(self) -> str:
        """``theta_ratio`` with its bracket in words, for the printed result and the replay.

        Returns
        -------
        str
            Empty without an entry sample's bracket.
        """
        low = self.theta_ratio_low
        if low is None or self.diverged:
            return ""
        where = ("beyond the sampling: the bound is exceeded" if low > 1.0 else
                 "the entry lies between the two samples: within the sampling, not shown "
                 "to exceed the bound" if self.theta_ratio > 1.0 else "within the bound")
        return (f"theta_ratio {self.theta_ratio:.4g} at the entry sample, {low:.4g} one sample "
                f"before ({where})")

    @property
    def scores(self) -> dict[str, float]:
        """Every objective's value, by name (:data:`~fvsafc.experiments.schema.OBJECTIVES`).

        Returns
        -------
        dict
        """
        return {"reaching_ratio": self.reaching_ratio, "layer_exit": self.layer_exit,
                "theta_ratio": self.theta_ratio, "layer_invariance": self.layer_invariance,
                "error_bounds": self.error_bounds}


def evaluate(cfg: dict, objective: str, *, t_final: float | None = None) -> Evaluation:
    """Run a resolved configuration with traces and score it.

    Parameters
    ----------
    cfg : dict
        A resolved configuration.
    objective : str
        Which ratio is the score, one of :data:`~fvsafc.experiments.schema.OBJECTIVES`.
    t_final : float, optional
        Horizon (s); default the configuration's.

    Returns
    -------
    Evaluation
        Every objective's value and the per-loop times.
    """
    try:
        res = simulate_config(cfg, t_final=t_final)
    except SimulationDiverged as exc:
        return Evaluation(DIVERGED_SCORE, math.inf, math.inf, [], [], [], [], True, str(exc),
                          math.inf, math.inf, math.inf)
    ctrls = build(cfg).controllers
    t = res.t
    ratios, exits, entries, bounds = [], [], [], []
    for i, c in enumerate(ctrls):
        s = res.s[:, i]
        delta = float(res.delta[i])
        inside = np.abs(s) <= delta
        k = int(np.argmax(inside)) if inside.any() else -1
        entry = float(t[k]) if k >= 0 else None
        entries.append(entry)
        if c.reaching == "two_power":
            k1, k2, w1, w2 = c.reaching_params
            bound = float(reaching_time(abs(s[0]), k1, k2, w1, w2))
            bounds.append(bound)
            reached = entry if entry is not None else float(t[-1])
            if bound > 0:
                ratios.append(reached / bound)
            elif reached > 0:
                ratios.append(math.inf)
        else:
            bounds.append(None)
        if k >= 0:
            exits.append(float(np.max(np.abs(s[k:]))) / delta)
    reach = res.reaching(floor=res.metrics.band)
    theta, invariance, errors = _reaching_scores(reach)
    # The bracket of the loop that gives theta_ratio (entered: its ratio_low).
    top = [r for r in reach if r["applicable"] and r["reached"] and r["ratio"] == theta]
    ev = Evaluation(0.0, max(ratios, default=0.0), max(exits, default=0.0), entries, bounds,
                    [float(d) for d in res.delta], [float(v) for v in res.s[0]],
                    theta_ratio=theta, layer_invariance=invariance, error_bounds=errors,
                    theta_ratio_low=top[0]["ratio_low"] if top else None, reaching=reach)
    ev.score = min(ev.scores[objective], DIVERGED_SCORE)
    return ev


def _reaching_scores(reach: list[dict]) -> tuple[float, float, float]:
    """The three N-time objectives over the two-power loops of a reaching report."""
    theta, invariance, errors = [], [], []
    for r in reach:
        if not r["applicable"]:
            continue
        lay = r["layer"]
        if r["reached"]:
            if r["ratio"] is not None:
                theta.append(r["ratio"])
            invariance.append(lay["max_s_over_delta"])
            if lay["max_e_over_e36"] is not None:
                errors.append(max(lay["max_e_over_e36"], lay["max_edot_over_e37"]))
        elif r.get("theta_end_ratio") is not None:
            theta.append(r["theta_end_ratio"])
    return (max(theta, default=0.0), max(invariance, default=0.0), max(errors, default=0.0))


@dataclass
class FalsifyResult:
    """Outcome of a search.

    Attributes
    ----------
    experiment, objective : str
        The experiment's name and the objective searched.
    paths : list of str
        The searched paths of ``[falsify.bounds]``.
    best : dict
        Path -> value of the worst case.
    evaluation : Evaluation
        The worst case's scores.
    evaluations : int
        Distinct runs made.
    seconds : float
        Wall time of the search.
    replay_file : str
        The experiment file written for the worst case.
    history : list of float
        Best score after each generation.
    """

    experiment: str
    objective: str
    paths: list[str]
    best: dict                       # path -> value of the worst case
    evaluation: Evaluation
    evaluations: int
    seconds: float
    replay_file: str
    history: list[float] = field(default_factory=list)

    def as_dict(self) -> dict:
        """The result as plain values.

        Returns
        -------
        dict
            The fields, the evaluation as a dict.
        """
        out = asdict(self)
        out["evaluation"] = asdict(self.evaluation)
        return out


#: The objectives read off the two-power law (15): its reaching time (32) or the N-time and
#: layer (33)-(37) of :mod:`fvsafc.simulation.reaching`.
TWO_POWER_OBJECTIVES = ("reaching_ratio", "theta_ratio", "layer_invariance", "error_bounds")


def check_objective(exp: Experiment, built, objective: str,
                    name: str = "falsify.objective") -> None:
    """Refuse an objective that no loop of the controller has, before the search.

    Without a loop on the two-power law (15) every evaluation of such an objective scores 0,
    and the search would report a "worst case" of 0 for a figure that does not exist.

    Parameters
    ----------
    exp : Experiment
        The experiment file.
    built : Built
        Its first case, built (:func:`fvsafc.experiments.build.build`).
    objective : str
        One of :data:`OBJECTIVES`.
    name : str
        Where the objective came from, for the message (the key, or an override).

    Returns
    -------
    None

    Raises
    ------
    ParameterError
        For an objective of :data:`TWO_POWER_OBJECTIVES` without a loop on (15).
    """
    laws = sorted({c.reaching for c in built.controllers})
    if objective in TWO_POWER_OBJECTIVES and "two_power" not in laws:
        kind = exp.config["controller"]["kind"]
        raise ParameterError(
            f"{exp.file}: {name} {objective!r}: needs a loop on the two-power reaching law "
            f"(15), and controller kind {kind!r} has reaching law {', '.join(map(repr, laws))} "
            f"on every loop: use objective 'layer_exit' (max |s| / layer after the first "
            f"entry)")


def _base_config(exp: Experiment) -> tuple[dict, dict, int]:
    case = next(exp.cases(limit=1))
    return exp.resolve(case.params, case.seed), case.params, case.seed


def falsify(experiment: Experiment | str | Path, *, maxiter: int | None = None,
            popsize: int | None = None, seed: int | None = None, out: str | Path | None = None,
            progress: Callable[[int, float], None] | None = None,
            objective: str | None = None) -> FalsifyResult:
    """Search ``[falsify.bounds]`` of an experiment for its worst case; save it as a file.

    Parameters
    ----------
    experiment : Experiment or path
        Needs a ``[falsify]`` table.
    maxiter, popsize, seed : int, optional
        Override ``falsify.maxiter``, ``falsify.popsize`` (per dimension, scipy's meaning) and
        ``falsify.seed``: integers >= 1, the seed in [0, 2^32 - 1].
    out : path, optional
        Replay file (default ``falsify.out``, else ``<file stem>_worst.toml`` beside the file;
        relative paths are taken from the experiment file's directory).
    progress : callable(generation, best score), optional
        Called after each generation.
    objective : str, optional
        Override ``falsify.objective`` (one of :data:`~fvsafc.experiments.schema.OBJECTIVES`).

    Returns
    -------
    FalsifyResult

    Raises
    ------
    ParameterError
        For an invalid objective or search, or a box whose every point met was refused.
    """
    from scipy.optimize import differential_evolution

    _check_overrides(maxiter=maxiter, popsize=popsize, seed=seed)
    exp = experiment if isinstance(experiment, Experiment) else load_experiment(experiment)
    if exp.falsify is None:
        raise ParameterError(f"{exp.file}: falsify: missing: the file has no [falsify] table")
    spec = exp.falsify
    maxiter = spec["maxiter"] if maxiter is None else maxiter
    popsize = spec["popsize"] if popsize is None else popsize
    paths = list(spec["bounds"])
    box = [tuple(spec["bounds"][p]) for p in paths]
    base, _, case_seed = _base_config(exp)
    _check_overlap(exp, base, paths)
    t_final = spec["t_final"]
    name = "falsify.objective" if objective is None else "objective"
    objective = spec["objective"] if objective is None else objective
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    # scipy's population is popsize x dimensions, evaluated once more than maxiter times.
    n_evals = (maxiter + 1) * popsize * len(paths)
    sim = base["simulation"]
    built = build(base)
    check_objective(exp, built, objective, name)
    check_study_time(f"falsify {exp.name}", n_evals, TRACED_CALL_S + typical_run_seconds(
        n_loops=built.plant.n_loops, n_steps=max(1, round(t_final / sim["dt"])),
        substeps=sim["substeps"], n_rules=n_rules(built)))
    cache: dict[tuple, Evaluation] = {}

    def config(vec) -> dict:
        cfg = copy.deepcopy(base)
        for path, value in zip(paths, vec):
            assign(cfg, path, float(value))
        return cfg

    def score(vec) -> float:
        key = tuple(float(v) for v in vec)
        if key not in cache:
            try:
                cache[key] = evaluate(config(vec), objective, t_final=t_final)
            except ParameterError as exc:
                # A point the simulator refuses (a delay below the step...) is no counterexample.
                cache[key] = Evaluation(-1.0, 0.0, 0.0, [], [], [], [], False, str(exc))
        return -cache[key].score

    history: list[float] = []

    def callback(xk, convergence=0.0):
        history.append(-score(xk))
        shown.update(1)
        shown.set_postfix_str(f"worst {history[-1]:.4g}")
        if progress is not None:
            progress(len(history), history[-1])

    start = time.perf_counter()
    with progress_bar(maxiter, f"falsifying {exp.name}",
                      unit="generation") as shown:
        result = differential_evolution(
            score, box, maxiter=maxiter, popsize=popsize,
            seed=spec["seed"] if seed is None else seed, polish=False, init="latinhypercube",
            tol=0.0, callback=callback)
    seconds = time.perf_counter() - start
    # The best point of every evaluation (DE reports its population's best only).
    best_key = max(cache, key=lambda k: cache[k].score) if cache else tuple(result.x)
    best = dict(zip(paths, best_key))
    ev = cache[best_key] if best_key in cache else evaluate(config(best_key), objective,
                                                            t_final=t_final)
    if ev.score < 0:
        # Every point met was refused: there is no run to call the worst, and a replay file
        # would hold a case that fvsafc simulate refuses.
        where = ", ".join(f"{p} = {v:.6g}" for p, v in best.items())
        raise ParameterError(
            f"{exp.file}: falsify.bounds: every one of the {len(cache)} points of the search "
            f"was refused, so there is no worst case (nothing written); the first, {where}: "
            f"{ev.error}")
    replay = _replay_path(exp, out or spec["out"])
    cfg = config(best_key)
    cfg["simulation"]["t_final"] = float(t_final)
    cfg["simulation"]["weights_seed"] = int(case_seed)
    note = (f"worst case of {exp.name} found by fvsafc falsify ({objective}): "
            + ", ".join(f"{k} {v:.4g}" for k, v in ev.scores.items()))
    if objective == "theta_ratio" and ev.theta_reading():
        note += f"; {ev.theta_reading()}"
    doc = config_document(cfg, name=f"{exp.name}-worst", description=note, tuning=exp.tuning)
    header = "".join(f"# {line}\n" for line in (
        note, f"search: {len(cache)} runs of differential evolution over "
              f"{', '.join(f'{p} in [{lo:g}, {hi:g}]' for p, (lo, hi) in zip(paths, box))}",
        f"replay: fvsafc simulate {replay}"))
    write_text_atomic(replay, header + "\n" + dumps_toml(doc))
    return FalsifyResult(exp.name, objective, paths, best, ev, len(cache), seconds, str(replay),
                         history)


def _check_overrides(**values: int | None) -> None:
    """Refuse an override of ``maxiter``, ``popsize`` or ``seed`` outside its range.

    ``maxiter=0`` or ``popsize=0`` was taken as "not given" (the file's value ran), a
    negative ``maxiter`` ran one generation, a float was a TypeError deep in scipy.
    """
    ranges = {"maxiter": (1, None), "popsize": (1, None), "seed": (0, 2 ** 32 - 1)}
    for name, value in values.items():
        if value is None:
            continue
        low, high = ranges[name]
        want = f"an integer in [{low}, {high}]" if high is not None else f"an integer >= {low}"
        if (isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low
                or (high is not None and value > high)):
            raise ParameterError(f"{name} must be {want}, got {value!r}")


def _leaves(a, b, at: tuple = ()):
    """The places (key paths) where two configurations of one shape differ."""
    if isinstance(a, dict):
        for k in a:
            yield from _leaves(a[k], b[k], (*at, k))
    elif isinstance(a, list):
        for i, (u, v) in enumerate(zip(a, b)):
            yield from _leaves(u, v, (*at, i))
    elif a != b:
        yield at


def _targets(cfg: dict, path: str) -> set[tuple]:
    """The places a path of ``[falsify.bounds]`` sets, found by :func:`assign` itself: two
    values written into copies of ``cfg`` differ there and nowhere else."""
    low, high = copy.deepcopy(cfg), copy.deepcopy(cfg)
    assign(low, path, 1.5)
    assign(high, path, 2.5)
    return set(_leaves(low, high))


def _place(where: tuple) -> str:
    # ("controller", "loop", 1, "k1") reads "k1 of loop 2"; others as a dotted path.
    if where[:2] == ("controller", "loop"):
        return f"{where[3]} of loop {where[2] + 1}"
    return ".".join(str(w) for w in where)


def _check_overlap(exp: Experiment, cfg: dict, paths: list[str]) -> None:
    """Refuse two paths of the box that set the same value (``controller.k1`` and
    ``controller.loop1.k1``): the later one overrode the earlier without a word, and the worst
    case reported a value of the earlier that its run did not have."""
    for j, later in enumerate(paths):
        for earlier in paths[:j]:
            both = _targets(cfg, earlier) & _targets(cfg, later)
            if both:
                raise ParameterError(
                    f"{exp.file}: falsify.bounds: {earlier!r} and {later!r} both set "
                    f"{_place(min(both, key=str))}: the later would silently override the "
                    f"earlier; keep one")


def _replay_path(exp: Experiment, out: str | Path) -> Path:
    here = Path(exp.file).parent
    if not out:
        return here / f"{Path(exp.file).stem}_worst.toml"
    out = Path(out)
    return out if out.is_absolute() else here / out
