"""Proof scripts lemma1, lemma2 and boundary_layers: they certify, state the expected verdict,
and fail when fed a wrong formula."""

from __future__ import annotations

import importlib

import pytest
import sympy as sp

from fvsafc.audit.proof_runner import proof_names, proofs_package, run_proofs
from fvsafc.theory.certificate import main

EXPECTED = {"lemma1": "refuted", "lemma2": "corrected", "boundary_layers": "holds under"}


def load(name):
    proofs_package()
    return importlib.import_module(f"fvsafc.proofs.{name}")


@pytest.fixture(scope="module")
def certificates():
    return dict(run_proofs(sorted(EXPECTED)))


def test_proofs_are_discovered():
    assert set(EXPECTED) <= set(proof_names())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_proof_passes_with_expected_verdict(certificates, name):
    cert = certificates[name]
    assert cert.passed, cert.render()
    assert cert.verdict == EXPECTED[name]
    assert all(step.ok for step in cert.steps)


def test_lemma1_summary_names_crossover_and_corrected_formula(certificates):
    summary = certificates["lemma1"].summary
    assert "V0*" in summary and "2F1(1,q;1+q;" in summary and "T_inf" in summary
    assert "22897" in summary  # Example 1 controller 1


def test_boundary_layers_names_the_condition(certificates):
    assert "e' != 0" in certificates["boundary_layers"].summary


def test_lemma1_antiderivative_check_rejects_wrong_formulas():
    lemma1 = load("lemma1")
    V0, b1, b2, a, b = lemma1.V0, lemma1.beta1, lemma1.beta2, lemma1.a, lemma1.b
    rate = 1 / (b1 * V0 ** a + b2 * V0 ** b)
    T = lemma1.corrected_formula(V0, b1, b2, a, b)
    assert lemma1.is_antiderivative(T, V0, rate)
    assert not lemma1.is_antiderivative(sp.Rational(1001, 1000) * T, V0, rate)
    assert not lemma1.is_antiderivative(lemma1.paper_formula(V0, b1, b2, a, b), V0, rate)
    q_wrong = lambda V, g1, g2, m, n: lemma1.corrected_formula(V, g1, g2, m, n).subs(  # noqa: E731
        (1 - n) / (m - n), (1 - n) / (m - n + 1))
    assert not lemma1.is_antiderivative(q_wrong(V0, b1, b2, a, b), V0, rate)


def test_lemma1_detects_the_misprinted_formula_17():
    lemma1 = load("lemma1")
    cert = lemma1.prove(paper=lambda V, g1, g2, m, n: lemma1.paper_17(V, g1, g2, m, n,
                                                                     sp.Rational(1, 20)))
    assert not cert.passed
    assert any("dP/dV0" in st.description and not st.ok for st in cert.steps)


def test_lemma2_detects_exponents_beyond_two():
    cert = load("lemma2").prove(p_upper=3.0)
    assert not cert.passed


def test_boundary_layers_detects_a_wrong_sharp_layer(monkeypatch):
    from fvsafc.theory import bounds

    real = bounds.boundary_layer

    def too_wide(*args):
        out = real(*args)
        return out._replace(delta_sharp=out.delta_sharp * 1.001)
    monkeypatch.setattr(bounds, "boundary_layer", too_wide)
    assert not load("boundary_layers").prove().passed


def test_main_exit_code_reflects_the_certificate(capsys):
    assert main(load("lemma2").prove, []) == 0
    assert main(lambda: load("lemma2").prove(p_upper=3.0), []) == 1
    assert "FAILED" in capsys.readouterr().out


def test_every_lemma1_step_fails_under_some_wrong_input(monkeypatch):
    """A step that printed ok whatever it was given would pass the certificate test above:
    each step must fail for at least one wrong formula or one wrong symbolic tool."""
    lemma1 = load("lemma1")
    n_steps = len(lemma1.prove().steps)
    off = sp.Rational(1, 7)
    real_simplify, real_limit, real_17 = sp.simplify, sp.limit, lemma1.paper_17
    failing = set()

    def record(cert):
        assert len(cert.steps) == n_steps
        failing.update(i for i, st in enumerate(cert.steps) if not st.ok)

    record(lemma1.prove(corrected=lambda *a: sp.Rational(1001, 1000)
                        * lemma1.corrected_formula(*a)))
    record(lemma1.prove(paper=lambda *a: sp.Rational(1001, 1000) * lemma1.paper_formula(*a)))
    record(lemma1.prove(corrected=lemma1.paper_formula))
    with monkeypatch.context() as m:      # every symbolic identity off by 1/7
        m.setattr(sp, "simplify", lambda e, *a, **k: real_simplify(e, *a, **k) + off)
        record(lemma1.prove())
    with monkeypatch.context() as m:      # every limit off by 1/7
        m.setattr(sp, "limit", lambda *a, **k: real_limit(*a, **k) + off)
        record(lemma1.prove())
    with monkeypatch.context() as m:      # (17) printed without its misprint
        m.setattr(lemma1, "paper_17", lambda V, g1, g2, mm, nn, lam: lemma1.paper_formula(
            V, g1, g2, mm, nn) + 0 * lam)
        record(lemma1.prove())
    assert real_17 is lemma1.paper_17
    assert sorted(set(range(n_steps)) - failing) == []
