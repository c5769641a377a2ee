"""docs/experiment-files.md cannot drift from the schema: keys, defaults and bounds agree."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import pytest
import sympy

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.reference import KEY_DOCS, Said, render_reference
from fvsafc.experiments.schema import KEYS, SECTIONS, parse_experiment
from fvsafc.experiments.toml_writer import dumps_toml

ROOT = Path(__file__).resolve().parents[1]

#: A valid user plant with every table present, the base of the checks below.
BASE = {
    "experiment": {"name": "probe"},
    "plant": {"loops": 1, "f": ["-x1 - x1dot"], "g": ["0.1*x1_tau"], "tau": ["0.2"],
              "x0": [0.3, 0.0], "variation": {}, "noise": {}},
    "controller": {"kind": "fvsafc", "reference": ["sin(t)/4"], "sigma1": 0.1, "sigma2": 0.02,
                   "mu1": 1.3, "mu2": 1.2, "k1": 50.0, "k2": 20.0, "omega1": 1.1,
                   "omega2": 0.4, "lambda1": 0.05, "lambda2": 0.05},
    "simulation": {"t_final": 0.5},
    "sweep": {"seeds": {"count": 1}},
    "falsify": {"bounds": {"plant.x1": [0.1, 0.5]}},
}
#: Keys whose documented lower bound is checked with a value just below it, per table path.
_PARENT = {"plant.variation": ("plant", "variation"), "plant.noise": ("plant", "noise"),
           "sweep.seeds": ("sweep", "seeds")}


def _table(doc: dict, table: str) -> dict:
    if table in _PARENT:
        a, b = _PARENT[table]
        return doc[a][b]
    return doc[table]


def test_the_page_is_the_rendered_reference():
    page = (ROOT / "docs" / "experiment-files.md").read_text()
    assert page == render_reference(ROOT), \
        "regenerate: python -m fvsafc.experiments.reference docs/experiment-files.md"


def test_every_accepted_key_is_documented_and_every_documented_key_accepted():
    documented = {(d.table, d.key) for d in KEY_DOCS}
    accepted = {(table, key) for table, keys in KEYS.items() for key in keys}
    # The gains of [controller] and [[controller.loop]] are documented by the registry table.
    assert accepted - documented == set()
    assert documented - accepted == {("controller", "loop"), ("sweep", "grid"),
                                     ("sweep", "random"), ("falsify", "bounds")} - accepted
    assert {d.table.split(".")[0] for d in KEY_DOCS} == SECTIONS


def test_the_base_file_is_valid():
    exp = parse_experiment(dumps_toml(BASE), "probe.toml")
    assert exp.n_cases == 1


@pytest.mark.parametrize("doc", [d for d in KEY_DOCS if d.low is not None],
                         ids=lambda d: f"{d.table}.{d.key}")
def test_each_documented_lower_bound_is_refused_below_it_naming_the_key(doc):
    bad = copy.deepcopy(BASE)
    if doc.table == "plant" and doc.key == "spring_k":
        bad["plant"] = {"example": "example2"}
        bad["controller"] = {}
        bad.pop("falsify")
    if doc.table == "plant" and doc.key == "loops":
        bad["plant"]["loops"] = 0
    else:
        value = doc.low if doc.strict else doc.low - 1
        if isinstance(doc.low, int) and not doc.strict:
            value = int(doc.low) - 1
        _table(bad, doc.table)[doc.key] = value
    with pytest.raises(ExperimentError) as info:
        parse_experiment(dumps_toml(bad), "probe.toml")
    assert f"{doc.table}.{doc.key}" in str(info.value)


@pytest.mark.parametrize("doc", [d for d in KEY_DOCS if not isinstance(d.default, Said)
                                 and isinstance(d.default, (int, float, str))
                                 and d.table in ("plant.variation", "plant.noise", "controller",
                                                 "simulation", "falsify")],
                         ids=lambda d: f"{d.table}.{d.key}")
def test_each_documented_default_is_the_value_filled_in(doc):
    given, absent = copy.deepcopy(BASE), copy.deepcopy(BASE)
    if doc.key in ("surface", "reaching"):     # keys of kind sliding (the base's gains fit)
        given["controller"]["kind"] = absent["controller"]["kind"] = "sliding"
    _table(given, doc.table)[doc.key] = doc.default
    _table(absent, doc.table).pop(doc.key, None)
    a = parse_experiment(dumps_toml(given), "probe.toml")
    b = parse_experiment(dumps_toml(absent), "probe.toml")
    if doc.table == "falsify":
        assert a.falsify == b.falsify
    else:
        assert a.config == b.config


def test_the_worked_examples_on_the_page_are_valid_files():
    page = (ROOT / "docs" / "experiment-files.md").read_text()
    blocks = page.split("```toml\n")[1:]
    assert len(blocks) == 2
    for block in blocks:
        text = block.split("```")[0]
        tomllib.loads(text)
        exp = parse_experiment(text, "worked.toml")
        assert exp.config["plant"]["loops"] >= 1
    assert "tau = [\"0\"]" in page    # one of them is delay-free


@pytest.mark.parametrize("law, values, bad", [
    ("SurfaceParams", dict(sigma1=1.0, sigma2=1.0, mu1=1.9, mu2=1.5), [("mu2", 2.0), ("mu2", 1.0),
                                                                       ("mu1", 1.5)]),
    ("ReachingLawParams", dict(k1=1.0, k2=1.0, omega1=1.5, omega2=0.5),
     [("omega1", 3.0), ("omega1", 1.0), ("omega2", 1.0), ("omega2", 0.0)]),
    ("AdaptiveLawParams", dict(lambda1=1.0, lambda2=1.0, alpha1=3, alpha2=5),
     [("alpha1", 5), ("alpha2", 4)]),
])
def test_the_admissible_sets_the_page_states_are_the_ones_checked(law, values, bad):
    # The page states each law's set in words; each edge it names is refused, the inside kept.
    from fvsafc.common.errors import ParameterError
    from fvsafc.control import params

    page = (ROOT / "docs" / "experiment-files.md").read_text()
    assert ("1 < mu2 < 2 and mu1 > mu2" in page and "1 < omega1 < 3 and 0 < omega2 < 1" in page
            and "alpha1 < alpha2, both odd" in page and "0 < gamma < 1" in page)
    cls = getattr(params, law)
    cls(**values)
    for name, value in bad:
        with pytest.raises(ParameterError, match=name):
            cls(**{**values, name: value})


def test_the_terminal_surface_exponent_is_refused_at_one():
    from fvsafc.common.errors import ParameterError
    from fvsafc.control import controller

    t = sympy.Symbol("t", real=True)
    ok = controller.sliding_controller("terminal", "sign", (1.0, 0.6), (2.0,), (0.01, 0.01, 3, 5),
                                       sympy.sin(t))
    controller.check_admissible(ok)
    with pytest.raises(ParameterError, match=r"gamma of the terminal surface must lie in \(0, 1\)"):
        controller.check_admissible(controller.sliding_controller(
            "terminal", "sign", (1.0, 1.0), (2.0,), (0.01, 0.01, 3, 5), sympy.sin(t)))
