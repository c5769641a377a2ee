"""A NaN or inf from one loop's f or g is named as such, not as the first state it reached.

Within one control period a non-finite f_2 spreads through the coupled states (f_1 reads
x2dot), so the first non-finite component of x(t_k+1) is x1 and the message named loop 1.
The compiled loop now replays that period from x(t_k) and names the first f_i or g_i that
was not finite, with the stage time; the reference simulator keeps the same record as it
runs. Here the plant's term is infinite for t > T_INF = 1.3002 s: with dt = 1 ms and one RK4 step
the first stage after it is the midpoint 1.3005 s of the period from 1.300 s, and the state
at 1.301 s is the first one that is not finite.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp
from conftest import FILE_GAINS  # noqa: E402

from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.reference_sim import reference_simulate
from fvsafc.simulation.result import SimulationDiverged
from fvsafc.simulation.simulator import simulate, simulate_batch

T_INF = 1.3002
X0 = (0.2, 0.0, -0.1, 0.0)


def _inf_after(when: float) -> sp.Expr:
    """0 before ``when``, 1e300 * 1e300 = inf after: finite at every control instant up to
    1.300 s. Two factors, so that no one literal is infinite (which a plant refuses) and the
    product overflows in the compiled code and in Python alike (a power would raise there)."""
    return (sp.Piecewise((sp.Float(1e300), t_sym > sp.Float(when)), (0, True))
            * sp.Piecewise((sp.Float(1e300), t_sym > sp.Float(when) - sp.Float(1e-9)),
                           (0, True)))


def _plant(culprit: int, function: str) -> Plant:
    """Two loops, each f reading the other loop's velocity; loop ``culprit``'s f or g is
    infinite after T_INF."""
    x, xt = state(2), delayed(2)
    f = [-2 * x[0] - x[1] + x[3] / 2, -2 * x[2] - x[3] + x[1] / 2]
    g = [sp.tanh(xt[0]) / 10, sp.tanh(xt[2]) / 10]
    (f if function == "f" else g)[culprit] += _inf_after(T_INF)
    return Plant(name=f"culprit-{function}{culprit + 1}", f=tuple(f), g=tuple(g),
                 tau=(sp.Rational(1, 50),) * 2, x0=X0)


def _controllers():
    basis = FuzzyBasis.uniform(2, centres=(-1.0, 0.0, 1.0), width=1.0)
    return [controller.gd_fuzzy(8.0, 20.0, 0.5, sp.sin(t_sym) / 10, basis=basis, n_states=4,
                                f_inputs=(2 * i, 2 * i + 1), g_inputs=(2 * i, 2 * i + 1))
            for i in range(2)]


@pytest.mark.parametrize("culprit", [0, 1])
@pytest.mark.parametrize("function", ["f", "g"])
def test_the_loop_whose_function_was_not_finite_is_named(culprit, function):
    plant = _plant(culprit, function)
    res = simulate(plant, _controllers(), 2.0)
    err = res.error
    assert res.status == "diverged" and isinstance(err, SimulationDiverged)
    assert (err.loop, err.function, err.state) == (culprit, function, -1)
    assert err.at == pytest.approx(1.3005, abs=1e-12)
    assert err.time == pytest.approx(1.301, abs=1e-12) and math.isinf(err.value)
    assert res.message == (f"simulation diverged at t = 1.3010 s: loop {culprit + 1}, the "
                           f"plant's {function}_{culprit + 1} at t = 1.3005 s = inf "
                           "(not finite)")
    # The samples before the failed period are kept, as for any divergence.
    assert res.t.shape == (1301,) and np.all(np.isfinite(res.x))
    assert res.as_dict()["failure"] == {"time": err.time, "loop": culprit + 1, "state": -1,
                                        "function": function, "at": err.at}


def test_the_first_non_finite_state_is_of_the_other_loop():
    # What made the message wrong: the first non-finite component of x(1.301 s) is loop 1's
    # (x1' = x1dot reads x1dot + h k3 in the last stage) although loop 2's f produced the inf.
    res = simulate(_plant(1, "f"), _controllers(), 2.0)
    bad = np.flatnonzero(~np.isfinite(res.x_final))
    assert bad[0] // 2 == 0 and res.error.loop == 1


@pytest.mark.parametrize("culprit", [0, 1])
def test_reference_simulator_names_the_same_function_loop_and_times(culprit):
    plant, ctrls = _plant(culprit, "f"), _controllers()
    compiled = simulate(plant, ctrls, 1.5)
    with pytest.raises(SimulationDiverged) as info:
        reference_simulate(plant, ctrls, 1.5)
    assert str(info.value) == compiled.message
    assert (info.value.loop, info.value.function) == (culprit, "f")


def test_a_batch_case_names_the_function_too():
    plant, ctrls = _plant(1, "g"), _controllers()
    single = simulate(plant, ctrls, 1.5)
    w = np.random.default_rng(0).uniform(0, 1, (2, 2, 9))
    batch = simulate_batch(plant, ctrls, np.array([X0, X0]), np.array([w, w]), 1.5)
    assert batch.status.tolist() == ["diverged", "diverged"]
    assert all("loop 2, the plant's g_2 at t = 1.3005 s = inf" in m for m in batch.message)
    assert single.message.startswith("simulation diverged at t = 1.3010 s: loop 2, the plant's g_2")


def test_a_divergence_beyond_the_bound_still_names_the_state():
    # A finite value that crossed the bound is not replayed: the state is what left it.
    x, xt = state(1), delayed(1)
    plant = Plant(name="culprit-bound", f=(25 * x[0],), g=(0 * xt[0],), tau=(sp.Integer(1),),
                  x0=(1.0, 0.0))
    res = simulate(plant, [controller.open_loop()], 3.0, divergence_bound=1e3)
    assert res.error.function == "" and res.error.state == 1
    assert "state x1dot (x[1])" in res.message


def test_cli_json_carries_the_function(tmp_path, capsys):
    from fvsafc.cli import main

    exp = tmp_path / "nan.toml"
    exp.write_text(f"""
[plant]
loops = 2
f = ["-2*x1 - x1dot + x2dot/2", "-2*x2 - x2dot + x1dot/2 + sqrt(x2 + 1.3002 - t)"]
g = ["0.1*tanh(x1_tau)", "0.1*tanh(x2_tau)"]
tau = ["0.02", "0.02"]
d = ["0", "0"]
x0 = [0.2, 0.0, -0.1, 0.0]

[controller]
reference = ["0.1*sin(t)", "0"]
{FILE_GAINS}
[simulation]
t_final = 2.0
""")
    assert main(["simulate", str(exp), "--json"]) == 1
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (out["loop"], out["function"], out["state"]) == (2, "f", -1)
    # sqrt's argument reaches 0 where t = 1.3002 + x2, x2 near its reference 0 (a pole of
    # time alone, sqrt(1.3002 - t), is refused when the file is read).
    assert out["at"] == pytest.approx(1.3, abs=0.05) and out["time"] > out["at"]


@pytest.mark.parametrize("term", ["sqrt", "log"])
def test_reference_simulator_names_a_domain_error_of_the_state_as_the_compiled_loop(term):
    # f_2 reads sqrt (log) of 0.5 - x1, not a real number once x1 tracks past 0.5: the
    # compiled plant gives NaN there and names f_2; Python's math raised "math domain error"
    # from inside the reference simulator's step instead.
    x, xt = state(2), delayed(2)
    bad = getattr(sp, term)(sp.Rational(1, 2) - x[0]) / 10
    plant = Plant(name=f"culprit-domain-{term}",
                  f=(-2 * x[0] - x[1] + x[3] / 2, -2 * x[2] - x[3] + x[1] / 2 + bad),
                  g=(sp.tanh(xt[0]) / 10, sp.tanh(xt[2]) / 10), tau=(sp.Rational(1, 50),) * 2,
                  x0=X0)
    basis = FuzzyBasis.uniform(2, centres=(-1.0, 0.0, 1.0), width=1.0)
    ctrls = [controller.gd_fuzzy(8.0, 20.0, 0.5, ref, basis=basis, n_states=4,
                                 f_inputs=(2 * i, 2 * i + 1), g_inputs=(2 * i, 2 * i + 1))
             for i, ref in enumerate((4 * sp.sin(t_sym) / 5, sp.Integer(0)))]
    compiled = simulate(plant, ctrls, 1.0)
    assert (compiled.error.loop, compiled.error.function) == (1, "f")
    with pytest.raises(SimulationDiverged) as info:
        reference_simulate(plant, ctrls, 1.0)
    assert (info.value.loop, info.value.function) == (1, "f")
    assert info.value.time == compiled.error.time and info.value.at == compiled.error.at


def test_a_loop_without_delay_names_f_and_g_together():
    # tau_2 = 0: the run evaluates g_2 with f_2 (its sampled-data form), so which of the two
    # went non-finite is not known; the message named f_2 for an inf the user wrote in g_2.
    x, xt = state(2), delayed(2)
    plant = Plant(name="culprit-free", f=(-2 * x[0] - x[1] + x[3] / 2, -2 * x[2] - x[3] + x[1] / 2),
                  g=(sp.tanh(xt[0]) / 10, sp.tanh(xt[2]) / 10 + _inf_after(T_INF)),
                  tau=(sp.Rational(1, 50), sp.Integer(0)), x0=X0)
    res = simulate(plant, _controllers(), 2.0)
    assert (res.error.loop, res.error.function) == (1, "f+g")
    assert "loop 2, the plant's f_2 + g_2 at t = 1.3005 s = inf" in res.message
    with pytest.raises(SimulationDiverged) as info:
        reference_simulate(plant, _controllers(), 1.5)
    assert str(info.value) == res.message


def test_the_first_in_time_is_named_when_two_functions_break_in_one_period():
    # f_1 is inf from 1.3002 s (first met at the midpoint 1.3005 s), g_2 from 1.3008 s (met at
    # the period's end 1.301 s, but evaluated before the midpoint's f): f_1 came first.
    x, xt = state(2), delayed(2)
    plant = Plant(name="culprit-two", f=(-2 * x[0] - x[1] + x[3] / 2 + _inf_after(1.3002),
                                        -2 * x[2] - x[3] + x[1] / 2),
                  g=(sp.tanh(xt[0]) / 10, sp.tanh(xt[2]) / 10 + _inf_after(1.3008)),
                  tau=(sp.Rational(1, 50),) * 2, x0=X0)
    res = simulate(plant, _controllers(), 2.0)
    assert (res.error.loop, res.error.function) == (0, "f")
    assert res.error.at == pytest.approx(1.3005, abs=1e-12)
    with pytest.raises(SimulationDiverged) as info:
        reference_simulate(plant, _controllers(), 1.5)
    assert str(info.value) == res.message
