"""Surfaces and reaching laws by name (controller kind ``sliding``) and the law's verdicts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given

from fvsafc.audit.properties import holder_exponent
from fvsafc.audit.strategies import gains
from fvsafc.cli import main
from fvsafc.derive.symbolic import derive_control_law, e, edot, fhat, ghat, s, xdd
from fvsafc.derive.verdicts import law_verdicts
from fvsafc.experiments.build import build, simulate_config
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import parse_experiment
from fvsafc.model.plant import t as t_sym

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = (ROOT / "analysis" / "plants" / "pendulum.toml").read_text()


def _sliding(surface: str, reaching: str, gains_text: str, t_final: float = 0.5) -> str:
    head, _, _ = PENDULUM.partition("[controller]")
    return (head + f'[controller]\nkind = "sliding"\nsurface = "{surface}"\n'
            f'reaching = "{reaching}"\nreference = ["sin(t)/4"]\n{gains_text}\n'
            f"lambda1 = 0.01\nlambda2 = 0.01\n[simulation]\nt_final = {t_final}\n")


PAPER_GAINS = ("sigma1 = 0.06\nsigma2 = 0.01\nmu1 = 1.4\nmu2 = 1.3\nk1 = 230\nk2 = 185\n"
               "omega1 = 1.1\nomega2 = 0.4")


@given(gains())
def test_the_derived_verdict_is_remark2s_exponent_on_the_paper_pair(g):
    v = law_verdicts("fast_terminal", "two_power", g[:4], g[4:])
    assert v["nonsingular"] and v["continuous"]
    assert v["holder_exponent"] == pytest.approx(holder_exponent(g), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("gamma", [0.3, 0.6, 0.9])
def test_the_terminal_surface_is_singular_at_e_zero(gamma):
    v = law_verdicts("terminal", "two_power", (2.0, gamma), (50.0, 20.0, 1.1, 0.5))
    assert not v["nonsingular"]
    assert v["singular_at"]["e"] == pytest.approx(gamma - 1.0)
    assert v["lemma1_applicable"]


def test_sign_jumps_and_saturation_does_not():
    assert law_verdicts("linear", "sign", (10.0,), (50.0,))["jumps_at"] == ["s"]
    sat = law_verdicts("linear", "saturation", (10.0,), (50.0, 0.1))
    assert sat["continuous"] and sat["holder_exponent"] == 1.0
    assert not sat["lemma1_applicable"]
    bad = law_verdicts("fast_terminal", "two_power", (0.1, 0.1, 1.3, 1.2), (5.0, 2.0, 0.9, 0.4))
    assert not bad["lemma1_applicable"] and "omega1 > 1" in bad["lemma1_reason"]


def test_sliding_with_the_paper_pair_runs_bit_for_bit_as_fvsafc():
    a = parse_experiment(_sliding("fast_terminal", "two_power", PAPER_GAINS), "a.toml")
    ref = PENDULUM.replace("t_final = 5.0", "t_final = 0.5")
    b = parse_experiment(ref, "b.toml")
    ra, rb = simulate_config(a.resolve({}, 0)), simulate_config(b.resolve({}, 0))
    assert np.array_equal(ra.u, rb.u) and np.array_equal(ra.s, rb.s)


@pytest.mark.parametrize("surface,reaching,gtext", [
    ("linear", "saturation", "c = 10.0\nK = 60.0\nPhi = 0.05"),
    ("terminal", "two_power", "beta = 2.0\ngamma = 0.6\nk1 = 60\nk2 = 20\nomega1 = 1.1\n"
                              "omega2 = 0.4"),
    ("fast_terminal", "sign", "sigma1 = 0.06\nsigma2 = 0.01\nmu1 = 1.4\nmu2 = 1.3\nK = 40"),
])
def test_every_pair_runs_its_derived_law(surface, reaching, gtext):
    exp = parse_experiment(_sliding(surface, reaching, gtext), "p.toml")
    res = simulate_config(exp.resolve({}, 0), throw=False)
    assert res.controllers == ("sliding",)
    assert np.isfinite(res.u).all()
    # u is the law the symbolic core derived for the pair: recompute one sample from it.
    d = derive_control_law(surface, reaching)
    ctrl = build(exp.resolve({}, 0)).controllers[0]
    k = 37
    subs = dict(zip(d.params, (*ctrl.surface_params, *ctrl.reaching_params)))
    xd2 = float(sp.diff(ctrl.reference, t_sym, 2).subs(t_sym, res.t[k]))
    subs.update({e: res.e[k, 0], edot: res.edot[k, 0], s: res.s[k, 0], fhat: res.fhat[k, 0],
                 ghat: res.ghat[k, 0], xdd: xd2})
    assert float(d.u.subs(subs)) == pytest.approx(res.u[k, 0], rel=1e-9, abs=1e-9)


def test_a_gain_of_another_surface_is_refused():
    text = _sliding("linear", "saturation", "c = 10.0\nK = 60.0\nPhi = 0.05\nsigma1 = 0.1")
    with pytest.raises(ExperimentError, match="sigma1: not a gain of this surface"):
        parse_experiment(text, "x.toml")
    with pytest.raises(ExperimentError, match="missing gain"):
        parse_experiment(_sliding("linear", "saturation", "c = 10.0\nK = 60.0"), "y.toml")
    with pytest.raises(ExperimentError, match="applies to controller kind 'sliding' only"):
        parse_experiment(PENDULUM.replace('kind = "fvsafc"', 'kind = "fvsafc"\nsurface = '
                                          '"linear"'), "z.toml")


def test_validate_says_the_terminal_law_is_singular(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text(_sliding("terminal", "saturation", "beta = 2.0\ngamma = 0.6\nK = 60\n"
                                                         "Phi = 0.05"))
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "SINGULAR: u is unbounded as e = 0 (power -0.4)" in out
    assert "Lemma 1 concerns the two-power law" in out
