"""A delay, disturbance or reference with a pole between two instants of the run's grid.

``tan(t)`` is finite at every control instant (tan(1.570) = 1256, tan(1.571) = -4909), so the
grid check passed it, and the run then "diverged at t = 1.5710 s" without naming the
reference. The file check now locates the pole, where sympy solves for it and, where it
cannot, by a sign change of the unsolved denominator between instants.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp
from conftest import one_loop_file  # noqa: E402
from scipy.optimize import brentq

from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.file_checks import first_break
from fvsafc.experiments.schema import parse_experiment
from fvsafc.model.plant import t


def _file(reference="0.2*sin(t)", d="0.1*sin(w*t)", tau="0.1", t_final=3.0) -> str:
    return one_loop_file(reference=reference, d=d, tau=tau, t_final=t_final,
                         plant_tables="[plant.parameters]\nw = 3.0")


@pytest.mark.parametrize("key, value, at", [
    ("reference", "0.2*tan(t)", math.pi / 2),
    ("d", "0.1/(cos(w*t) + 0.5)", 2 * math.pi / 9),
    ("reference", "0.1/(sin(t) + cos(t^2))", 1.7275),
])
def test_a_pole_between_instants_is_refused_naming_the_key_and_the_time(key, value, at):
    with pytest.raises(ExperimentError) as info:
        parse_experiment(_file(**{key: value}), "p.toml")
    msg = str(info.value)
    name = {"reference": "controller.reference", "d": "plant.d"}[key]
    assert msg.startswith(f"p.toml: {name}[0]: ") and "is not continuous at t = " in msg
    # Solved poles to the digits printed; an unsolved one to the grid (0.5 ms).
    assert float(msg.split("at t = ")[1].split(" s")[0]) == pytest.approx(at, abs=5e-4)
    assert "\n" not in msg


def test_an_unsolved_denominator_is_found_by_its_sign_change():
    # sympy leaves sin t + cos t^2 = 0 unsolved; its first root is 1.72757 s, located between
    # the grid's instants by bisection.
    root = brentq(lambda x: math.sin(x) + math.cos(x * x), 1.7, 1.75, xtol=1e-15)
    at = first_break(1 / (sp.sin(t) + sp.cos(t ** 2)), 3.0, 6001)
    assert at == pytest.approx(root, abs=1e-12)
    # tan(3 sin t) breaks where 3 sin t = pi/2.
    assert first_break(sp.tan(3 * sp.sin(t)), 3.0, 6001) == pytest.approx(
        math.asin(math.pi / 6), abs=5e-4)


@pytest.mark.parametrize("key, value", [
    ("reference", "0.2*tan(t)"),                         # the pole lies after the run
    ("reference", "(2 + exp(-t^2/2)/2)*(0.3*sin(5*t) + 0.6)"),
    ("d", "1/(sin(w*t) + 1.5)"),                         # a denominator without root
    ("d", "0.1*step(t - 1)*w"),                          # a step is a disturbance by design
    ("d", "1/(exp(t) + w*sin(3*t))"),                    # unsolved by sympy, and no root
    ("tau", "0.1 + 0.05*sqrt(1 + t^2)"),
])
def test_continuous_functions_pass(key, value):
    exp = parse_experiment(_file(**{key: value}, t_final=1.5), "p.toml")
    assert exp.config["controller"]["reference"]


def test_off_the_main_thread_the_sign_changes_alone_decide(monkeypatch):
    # sympy's analysis has no time limit there (no SIGALRM): it is not called at all.
    import threading

    from fvsafc.experiments import continuity

    asked = []

    def domain(expr, symbol, run):
        asked.append(threading.current_thread() is threading.main_thread())
        return run

    monkeypatch.setattr(continuity, "continuous_domain", domain)
    found = {}
    expr = sp.tan(t) * 2   # a new expression: not in the cache
    worker = threading.Thread(target=lambda: found.update(at=first_break(expr, 3.0, 6001)))
    worker.start()
    worker.join()
    assert asked == []
    # The sign change of cos t alone, bisected between the instants around pi/2.
    assert found["at"] == pytest.approx(math.pi / 2, rel=1e-12)
    assert first_break(sp.tan(t) * 3, 3.0, 6001) == pytest.approx(math.pi / 2, rel=1e-12)
    assert asked == [True]


def test_a_delay_with_a_pole_is_named_before_the_memory_ceiling():
    # Near the pole the delay, and the history it needs, is huge: refused as "~192 GB" before.
    with pytest.raises(ExperimentError, match=r"plant\.tau\[0\]: .* is not continuous at "
                                              r"t = 2\.50025 s"):
        parse_experiment(_file(tau="0.1 + 0.01/(t - 2.50025)^2"), "p.toml")


def test_the_message_writes_the_expression_as_the_file_does():
    # It printed sympy's form: Piecewise((1, t >= 1/2), (0, True))/(t - 6001/4000).
    with pytest.raises(ExperimentError) as info:
        parse_experiment(_file(d="step(t - 0.5)/(t - 1.50025)*w"), "p.toml")
    assert "plant.d[0]: 3*step(t - 0.5)/(t - 1.50025) is not continuous at t = 1.50025 s" \
        in str(info.value)


@pytest.mark.parametrize("f, g, key, part, at", [
    # A pole of time alone in f or g breaks the plant whatever the state.
    ("-2*x1 - 0.5*x1dot + 0.1*tan(t)", "0.2*tanh(x1_tau)", "plant.f[0]", "tan(t)", math.pi / 2),
    ("-2*x1 - 0.5*x1dot", "0.2*x1_tau/(t - 1.50025)", "plant.g[0]", "(t - 1.50025)", 1.50025),
    ("-2*x1 - 0.01*x1dot/(sin(t) - 0.5)", "0.2*tanh(x1_tau)", "plant.f[0]", "sin(t)",
     math.pi / 6),
])
def test_a_pole_of_time_alone_in_f_or_g_is_refused(f, g, key, part, at):
    text = one_loop_file(f=f).replace('g = ["0.2*tanh(x1_tau)"]', f'g = ["{g}"]')
    with pytest.raises(ExperimentError) as info:
        parse_experiment(text, "fg.toml")
    msg = str(info.value)
    assert msg.startswith(f"fg.toml: {key}: its part ") and part in msg.split(" is not")[0]
    assert float(msg.split("at t = ")[1].split(" s")[0]) == pytest.approx(at, abs=5e-4)


@pytest.mark.parametrize("f", [
    "-2*x1 - 0.5*x1dot + 0.3*sin(5*t)",        # continuous parts of time
    "-2*x1 - 0.5*x1dot + 0.01/(x1 - t - 9)",   # a pole that moves with the state: the run's
    "-2*x1 - 0.5*x1dot + 0.1/(t - 5)",         # a pole after the run [0, 3]
])
def test_f_without_a_pole_of_time_alone_in_the_run_passes(f):
    parse_experiment(one_loop_file(f=f), "fg.toml")


def test_the_parts_of_time_alone():
    from fvsafc.experiments.continuity import time_parts
    from fvsafc.model.plant import delayed, state

    x1, x1dot = state(1)
    x1_tau = delayed(1)[0]
    assert time_parts(-x1 + sp.tan(t)) == [sp.tan(t)]
    assert time_parts(x1dot / (t - 1)) == [1 / (t - 1)]
    assert set(time_parts(x1_tau * sp.sin(t) + sp.cos(t) * x1)) == {sp.sin(t), sp.cos(t)}
    assert time_parts(1 / (x1 - t)) == [-t]   # the pole moves with x1: only -t is of time
    assert time_parts(x1 ** 2 + x1dot) == []


def test_the_time_factors_of_a_product_are_one_part():
    # x1 step(t - 2)/(t - 1.50025) is 0 before t = 2: no break, as the same factor in d is
    # none. Its factors were analysed one by one, and 1/(t - 1.50025) alone refused the file.
    from fvsafc.experiments.continuity import time_parts
    from fvsafc.model.plant import state

    x1, x1dot = state(1)
    step = sp.Piecewise((1, t > 2), (0, True))
    assert time_parts(x1 * step / (t - 1)) == [step / (t - 1)]
    assert time_parts(x1dot * sp.sin(t) * sp.cos(t)) == [sp.sin(t) * sp.cos(t)]
    parse_experiment(one_loop_file(f="-2*x1 - 0.5*x1dot + 0.1*x1*step(t - 2)/(t - 1.50025)"),
                     "fg.toml")
    # A break of the product is still refused.
    with pytest.raises(ExperimentError, match=r"plant\.f\[0\]: its part .* at t = 1\.5"):
        parse_experiment(one_loop_file(f="-2*x1 - 0.5*x1dot + 0.1*x1*step(t - 1)/(t - 1.50025)"),
                         "fg.toml")


def test_a_square_root_is_written_as_the_file_writes_it():
    # The exponent 1/2 had been turned into a decimal: "0.1*(-t + 1.7)**0.5".
    with pytest.raises(ExperimentError) as info:
        parse_experiment(one_loop_file(f="-2*x1 - 0.5*x1dot + 0.1*sqrt(1.7 - t)"), "fg.toml")
    msg = str(info.value)
    assert "its part 0.1*sqrt(-t + 1.7) is not continuous at t = 1.7 s" in msg, msg
