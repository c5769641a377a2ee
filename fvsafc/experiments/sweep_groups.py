"""Cases of a sweep chunk grouped by configuration, one compiled batch per group.

Cases that differ only in initial state and initial weights share one configuration. A
configuration is resolved once per distinct grid point and draw of the paths other than the
initial state (one per grid point when only initial states are drawn); each case then applies
its own draws of the initial state to a copy of the group's x0, exactly as
:meth:`fvsafc.experiments.config.Experiment.resolve` would. A case whose configuration is refused
becomes a store row with status ``"invalid"`` and the reason
(:data:`fvsafc.experiments.store.STATUS_INVALID`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.build import swept_key
from fvsafc.experiments.config import Case, Experiment, assign, canonical, state_names
from fvsafc.experiments.file_checks import initial_state_problems
from fvsafc.experiments.store import STATUS_INVALID, SWEEP_COLUMNS
from fvsafc.simulation.metrics import METRIC_NAMES

__all__ = ["Group", "group_cases", "invalid_row", "split_unrunnable"]


@dataclass
class Group:
    """Cases of a chunk that share one configuration: one compiled batch."""

    cfg: dict                                     # x0 zeroed, weights seed 0
    cases: list = field(default_factory=list)     # Case
    x0: list = field(default_factory=list)        # each case's initial state
    drawn: list = field(default_factory=list)     # each case's random draws (stored as is)


def _group_config(exp: Experiment, params: dict, draws: dict) -> tuple[str, dict, list]:
    """(signature, configuration with x0 and weights seed neutralised, x0 before draws).

    ``draws`` are the case's draws of paths other than the initial state: what, with the grid
    values, decides the configuration. The signature is that configuration's text.
    """
    cfg = exp.resolve(params)
    for path, value in draws.items():   # sorted path order, as Experiment.resolve
        assign(cfg, path, value)
    x0 = list(cfg["plant"]["x0"])
    cfg["plant"]["x0"] = [0.0] * len(x0)
    cfg["simulation"]["weights_seed"] = 0
    cfg["experiment"] = {"name": exp.name, "description": ""}
    return json.dumps(cfg, sort_keys=True), cfg, x0


def group_cases(exp: Experiment, cases: Sequence[tuple]) -> tuple[list[Group], list[dict]]:
    """The chunk's cases grouped by configuration, and the rows of those refused.

    Parameters
    ----------
    exp : Experiment
        The experiment the cases belong to.
    cases : sequence of (index, seed, params, key)
        The chunk, in order.

    Returns
    -------
    groups : list of Group
        In the order of their first case; each with the configuration its batch runs (x0
        zeroed, weights seed 0), its cases, their initial states and their draws.
    invalid : list of dict
        Store rows (:func:`invalid_row`) of the cases whose configuration is refused
        (``ParameterError``) or whose initial state is not finite.
    """
    n_loops = exp.config["plant"]["loops"]
    state_paths = {"plant.x0", *(f"plant.{n}" for n in state_names(n_loops))}
    resolved: dict[str, tuple | ParameterError] = {}
    groups: dict[str, Group] = {}
    invalid = []
    for index, seed, params, key in cases:
        case = Case(index, seed, params, key)
        drawn = exp.draw(seed)
        try:
            other = {p: v for p, v in drawn.items() if p not in state_paths}
            text = json.dumps([canonical(params), canonical(other)], sort_keys=True)
            if text not in resolved:
                try:
                    resolved[text] = _group_config(exp, params, other)
                except ParameterError as exc:   # refused for every case of this point
                    resolved[text] = exc
            if isinstance(resolved[text], ParameterError):
                raise resolved[text]
            sig, cfg, x0 = resolved[text]
            start = {"plant": {"loops": n_loops, "x0": list(x0), "parameters": {}}}
            for path, value in drawn.items():
                if path in state_paths:
                    assign(start, path, value)
            x0 = start["plant"]["x0"]
            if not all(np.isfinite(x0)):
                raise ParameterError(f"plant.x0 must be finite, got {x0}")
        except ParameterError as exc:
            invalid.append(invalid_row(exp, case, exc, drawn))
            continue
        group = groups.setdefault(sig, Group(cfg))
        group.cases.append(case)
        group.x0.append(x0)
        group.drawn.append(drawn)
    return list(groups.values()), invalid


def invalid_row(exp: Experiment, case: Case, exc: Exception, drawn: dict) -> dict:
    """The store row of a case whose configuration was refused: status, reason, no metrics.

    Parameters
    ----------
    exp : Experiment
        The experiment (its loop count).
    case : Case
        The refused case.
    exc : Exception
        The refusal; its message, on one line, is the row's reason.
    drawn : dict
        The case's random draws (:meth:`Experiment.draw`), stored with the row.

    Returns
    -------
    dict
        A row for :meth:`fvsafc.experiments.store.ResultStore.commit` with status
        :data:`~fvsafc.experiments.store.STATUS_INVALID` and every metric NULL.
    """
    empty = [None] * exp.config["plant"]["loops"]
    return {"key": case.key, "case_index": case.index, "seed": case.seed, "params": case.params,
            "drawn": drawn, "status": STATUS_INVALID,
            "message": swept_key(" ".join(str(exc).split()), {**case.params, **drawn}),
            "fail_step": -1,
            **{m: empty for m in (*METRIC_NAMES, *SWEEP_COLUMNS)}}


def split_unrunnable(exp: Experiment, group: Group, plant) -> tuple[Group, list[dict]]:
    """The cases of ``group`` whose f and g are finite and real at their initial state, and
    the rows of the others, refused as the file check refuses the file's own
    (:func:`fvsafc.experiments.file_checks.initial_state_problems`).

    A drawn or swept initial state such as ``x3 = 0`` under a division by x3 gave a run that
    "diverged" at its first step, naming whichever state RK4 made NaN first.

    Parameters
    ----------
    exp : Experiment
        The experiment.
    group : Group
        Cases sharing one configuration.
    plant : Plant
        The group's plant, built.

    Returns
    -------
    runnable : Group
        The group without the refused cases (possibly empty).
    refused : list of dict
        Their store rows (:func:`invalid_row`), naming the term and the state.
    """
    problems = initial_state_problems(plant, group.x0)
    if not any(problems):
        return group, []
    refused = [invalid_row(exp, case, ParameterError(f"{p[0]}: {p[1]}"), drawn)
               for case, drawn, p in zip(group.cases, group.drawn, problems) if p]
    keep = [j for j, p in enumerate(problems) if p is None]
    return dataclasses.replace(group, cases=[group.cases[j] for j in keep],
                               x0=[group.x0[j] for j in keep],
                               drawn=[group.drawn[j] for j in keep]), refused
