"""The subject of a study: a built-in example by name, or a user plant from an experiment file.

Every command that studies a plant (``simulate``, ``compare``, ``bound``, ``verify``,
``falsify``, ``report``, ``sweep``) takes either the name of a built-in example or the path of
an experiment file. :func:`study_subject` turns either into one
:class:`~fvsafc.examples.registry.Example`, the object the tuning, the comparison, the bounds,
the claims ledger and the report are built on:

- a name of :data:`fvsafc.examples.registry.EXAMPLES` gives that entry itself (the paper's
  numbers stay attached to it);
- a file gives an :class:`Example` made from the file's first case: its plant (expressions
  written in the file, or a built-in example with the file's overrides), its references, its
  fuzzy basis, its FVSAFC gains of (2), (14), (15) per loop as ``paper_gains`` (the gains every
  baseline is budgeted against), its run options and its eps source; it reports no paper
  numbers.

A built-in example is also a registered experiment file: :func:`example_document` writes it
out in full (``fvsafc show example1``), as a template for a plant of one's own.
"""

from __future__ import annotations

import os
from pathlib import Path

from fvsafc.common.errors import ParameterError
from fvsafc.common.formatting import fmt
from fvsafc.control.params import FVSAFCParams
from fvsafc.control.registry import FVSAFC_GAINS
from fvsafc.examples.registry import EXAMPLE_NAMES, EXAMPLES, Example
from fvsafc.experiments.build import basis_inputs, build
from fvsafc.experiments.config import Experiment
from fvsafc.experiments.expressions import expression_text
from fvsafc.experiments.schema import load_experiment

__all__ = ["study_subject", "subject_from_experiment", "is_example_name", "FVSAFC_FAMILY",
           "RUN_KEYS", "example_document", "expression_text"]

#: Controller kinds whose gains include those of (2), (14), (15): a file of one of these kinds
#: gives the FVSAFC gains of its study.
FVSAFC_FAMILY = ("fvsafc", "fvsafc-tuned", "fvsafc-gd", "fvsafc-linear-reach")
#: Keys of ``[simulation]`` that a study's runs take from the file.
RUN_KEYS = ("t_final", "dt", "substeps", "band", "divergence_bound")


def is_example_name(arg: str) -> bool:
    """Whether ``arg`` names a built-in example rather than a file.

    Parameters
    ----------
    arg : str
        A command's positional argument.

    Returns
    -------
    bool
        True for a key of :data:`EXAMPLES` that is not also an existing path.
    """
    return arg in EXAMPLES and not os.path.exists(arg)


def study_subject(arg: str | os.PathLike | Experiment) -> Example:
    """The subject of a study: a built-in example, or the user plant of an experiment file.

    Parameters
    ----------
    arg : str, path-like or Experiment
        ``"example1"``, ``"example2"``, the path of an experiment file, or a loaded one.

    Returns
    -------
    Example
        The registry entry for a name; for a file, :func:`subject_from_experiment`.

    Raises
    ------
    ParameterError
        For a name that is neither an example nor a file, or an invalid file (naming file,
        key and reason).
    """
    if isinstance(arg, Experiment):
        return subject_from_experiment(arg)
    text = os.fspath(arg)
    if is_example_name(text):
        return EXAMPLES[text]
    if not os.path.exists(text):
        raise ParameterError(f"{text!r} is neither a built-in example "
                             f"({', '.join(EXAMPLE_NAMES)}) nor an experiment file")
    return subject_from_experiment(load_experiment(text))


def subject_from_experiment(exp: Experiment) -> Example:
    """The study subject of an experiment file: its first case as an :class:`Example`.

    Parameters
    ----------
    exp : Experiment
        A loaded experiment file.

    Returns
    -------
    Example
        ``name`` the experiment's name, one variant ``"nominal"`` (the file's plant), the
        file's references, basis centres and width and the states its estimators read
        (``controller.basis``), its FVSAFC gains per loop, run options and eps source; no
        paper numbers. The factory returns the file's plant.

    Raises
    ------
    ParameterError
        If the file's controller is not of the FVSAFC family: the study budgets every
        baseline against FVSAFC (15) with the file's gains, so it needs them.
    """
    case = next(exp.cases(limit=1))
    cfg = exp.resolve(case.params, case.seed)
    ctrl = cfg["controller"]
    if ctrl["kind"] not in FVSAFC_FAMILY:
        raise ParameterError(
            f"{exp.file}: controller.kind: a study compares every controller with FVSAFC (15) "
            f"on the file's gains, so it needs a kind of the FVSAFC family "
            f"({', '.join(FVSAFC_FAMILY)}), got {ctrl['kind']!r}; `fvsafc simulate` and "
            f"`fvsafc sweep` run any kind")
    built = build(cfg)
    plant = built.plant
    gains = tuple(FVSAFCParams.from_flat(**{g: loop[g] for g in FVSAFC_GAINS})
                  for loop in ctrl["loop"])
    sim = cfg["simulation"]
    run = {k: sim[k] for k in RUN_KEYS}

    def factory(variant: str = "nominal") -> object:
        return plant

    notes = []
    if ctrl["kind"] != "fvsafc":
        # The subject is always FVSAFC (15); the file's own kind is among the baselines,
        # which the comparison tunes by its search.
        own = {g: v for g, v in ctrl["loop"][0].items() if g not in FVSAFC_GAINS}
        notes.append(f"the file's controller kind is {ctrl['kind']}"
                     + (f" ({', '.join(f'{k} = {fmt(v)}' for k, v in own.items())} in loop 1)"
                        if own else "")
                     + f": the study's subject is FVSAFC (15) with the file's gains of (2), "
                       f"(14) and (15); {ctrl['kind']} is compared as a baseline, tuned by the "
                       f"comparison's search")
    if exp.n_cases > 1:
        notes.append(f"the file holds a sweep of {exp.n_cases} cases: the study takes its first "
                     f"case (case seed {case.seed}"
                     + (f", {', '.join(f'{k} = {fmt(v)}' for k, v in case.params.items())}"
                        if case.params else "")
                     + (", with its random draws" if exp.random else "") + ")")

    return Example(
        name=exp.name, description=cfg["experiment"]["description"] or plant.description
        or f"user plant of {Path(exp.file).name}",
        factory=factory, variants=("nominal",), options={},
        references=tuple(c.reference for c in built.controllers),
        centres=tuple(ctrl["centres"]), width=float(ctrl["width"]), paper_gains=gains,
        run=run, source=str(exp.file), eps_source=ctrl["eps_source"],
        filter_time=float(ctrl["filter_time"]), inputs=basis_inputs(cfg),
        subject_note="; ".join(notes), seed=int(sim["seed"]), weights_seed=int(sim["weights_seed"]),
        tuning_weights=tuple((exp.tuning or {}).get("weights", ())))


# ----------------------------------------------------------------------------- templates
def example_document(name: str, variant: str = "nominal") -> dict:
    """A built-in example written out as an experiment file of a user plant.

    Every expression of the plant (39)-(40) / (43)-(44), its parameters, initial state,
    variation and noise, the references, the basis and the paper's gains appear in full, so
    the document runs as the example does and is a template to edit.

    Parameters
    ----------
    name : {"example1", "example2"}
        A key of :data:`EXAMPLES`.
    variant : str
        One of the example's variants.

    Returns
    -------
    dict
        An experiment document (:func:`fvsafc.experiments.toml_writer.dumps_toml` prints it).
    """
    ex = EXAMPLES[name]
    plant = ex.plant(variant)
    doc: dict = {"experiment": {"name": f"{name}-{variant}" if len(ex.variants) > 1 else name,
                                "description": plant.description or ex.description}}
    p: dict = {"loops": plant.n_loops}
    for key in ("f", "g", "tau", "d"):
        p[key] = [expression_text(e) for e in getattr(plant, key)]
    p["x0"] = [float(v) for v in plant.x0]
    if plant.units:
        p["units"] = list(plant.units)
    p["parameters"] = {k: float(v) for k, v in plant.coefficients.items()}
    if plant.variation is not None:
        v = plant.variation
        p["variation"] = {"amplitude": v.amplitude, "cutoff_hz": v.cutoff_hz, "order": v.order}
    if plant.noise is not None:
        p["noise"] = {"low": plant.noise.low, "high": plant.noise.high,
                      "start": plant.noise.start}
    doc["plant"] = p
    doc["controller"] = {"kind": "fvsafc", "eps_source": "oracle",
                         "reference": [expression_text(r) for r in ex.references],
                         "centres": list(ex.centres), "width": ex.width,
                         "loop": [dict(g.as_dict()) for g in ex.paper_gains]}
    doc["simulation"] = {"t_final": 10.0, "dt": 1e-3, "seed": 0}
    return doc
