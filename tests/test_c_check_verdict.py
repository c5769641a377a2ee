"""The verdict of ``fvsafc export c --check``: the code is judged by the shadow run (the C fed
the simulator's very inputs) and, where the closed loop leaves round-off, by the mirror (the
simulator's controller fed the C closed loop's inputs); the closed loop against the loop's own
sensitivity to round-off. A sensitive closed loop exits 3, a wrong C exits 1 however sensitive
the loop."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from fvsafc.cli import main
from fvsafc.codegen.c_export import SOURCE
from fvsafc.deploy import tables
from fvsafc.deploy.c_build import CController, compile_shared, compiler
from fvsafc.deploy.check import (
    CHECKED,
    SENSITIVITY_FACTOR,
    TOLERANCE,
    check,
    deployment,
    verdict,
)
from fvsafc.deploy.closed_loop import run_closed_loop
from fvsafc.simulation.simulator import simulate

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on the PATH")

#: The docs' example plant: its closed loop leaves round-off between 1 and 2 s, at an e'
#: crossing of 0 where |e'|^(2 - mu2) has an unbounded slope.
PLANT = str(Path(__file__).parents[1] / "analysis" / "plants" / "pendulum.toml")
HORIZON = 2.0
#: Its k1, as the C source prints it (an exact hexadecimal literal).
K1 = 230.0


def _dev(u: float, s: float = 0.0, v_norm: float = 0.0) -> dict:
    return {key: {"relative": value} for key, value in (("u", u), ("s", s), ("v_norm", v_norm))}


#: Deviations measured on the pendulum over 2 s (double build): the C at round-off in shadow,
#: the simulator under a last-bit change of its initial weights.
EXACT = _dev(1.58e-17, 0.0, 1.75e-16)
PERTURBED = _dev(7.37e-8, 1.41e-11, 9.60e-15)


def test_verdict_separates_a_sensitive_loop_from_a_wrong_code():
    assert verdict(EXACT, EXACT, PERTURBED) == ("passed", [], [])
    # The pendulum's closed loop: u at 1.05 times what the simulator does to itself (s and
    # ||v|| within the tolerance), the C at round-off on its own trajectory too.
    assert verdict(_dev(7.76e-8, 1.49e-11, 1.03e-14), EXACT, PERTURBED, EXACT) == (
        "sensitive", [], ["u 7.8e-08 (1.1x)"])
    # Each of u, s and ||v|| against its own movement.
    assert verdict(_dev(7.76e-8, 1.2e-9, 1.03e-14), EXACT, PERTURBED, EXACT)[2] == [
        "u 7.8e-08 (1.1x)", "s 1.2e-09 (85x)"]
    assert verdict(_dev(7.76e-8, 2e-9, 1.03e-14), EXACT, PERTURBED, EXACT)[0] == "failed"
    # A C with k1 off by 2.6e-9 (measured): its closed loop is within what the sensitivity
    # explains, its shadow run is not; the shadow decides.
    result, reasons, _ = verdict(_dev(4.99e-6, 9.46e-10, 1.51e-12), _dev(1.29e-9, 0.0, 1.75e-16),
                                 PERTURBED, EXACT)
    assert result == "failed"
    assert reasons == ["shadow: relative deviation of u 1.29e-09 exceeds 1e-09"]
    # Beyond SENSITIVITY_FACTOR times the simulator's own movement: not explained.
    over = 1.01 * SENSITIVITY_FACTOR * PERTURBED["u"]["relative"]
    result, reasons, _ = verdict(_dev(over), EXACT, PERTURBED, EXACT)
    assert result == "failed" and reasons[0].startswith("closed loop: relative deviation of u")
    assert verdict(_dev(0.99 * over), EXACT, PERTURBED, EXACT)[0] == "sensitive"
    # A loop that a last-bit change does not move explains nothing beyond the tolerance, and a
    # NaN passes nowhere.
    assert verdict(_dev(1e-8), EXACT, _dev(0.0), EXACT)[0] == "failed"
    assert verdict(_dev(math.nan), EXACT, PERTURBED, EXACT)[0] == "failed"
    assert verdict(EXACT, _dev(math.nan), PERTURBED)[0] == "failed"
    assert verdict(EXACT, EXACT, _dev(math.nan))[0] == "passed"


def test_verdict_judges_the_code_on_the_c_closed_loops_own_trajectory():
    sensitive_loop = _dev(7.76e-8, 1.49e-11, 1.03e-14)
    # The C wrong where only its own closed loop went: the shadow cannot see it, the mirror
    # does, and the sensitivity does not excuse it.
    result, reasons, _ = verdict(sensitive_loop, EXACT, PERTURBED, _dev(9.15e-9))
    assert result == "failed"
    assert reasons == ["mirror: relative deviation of u 9.15e-09 exceeds 1e-09 (the "
                       "simulator's controller on the C closed loop's own inputs)"]
    assert verdict(sensitive_loop, EXACT, PERTURBED, _dev(1e-17, 2e-9))[0] == "failed"
    assert verdict(sensitive_loop, EXACT, PERTURBED, _dev(math.nan))[0] == "failed"
    # Beyond round-off with nothing that judges the code off the simulator's trajectory.
    result, reasons, _ = verdict(sensitive_loop, EXACT, PERTURBED)
    assert result == "failed" and reasons == [
        "closed loop: u beyond 1e-09 and no mirror on the C's own trajectory to judge the code "
        "there"]
    # At round-off the closed loop is on the simulator's trajectory: the mirror (which the
    # check does not run there) is not consulted.
    assert verdict(EXACT, EXACT, PERTURBED, _dev(1e-3))[0] == "passed"


def _check_json(tmp_path, capsys, *extra):
    code = main(["export", "c", PLANT, "--out", str(tmp_path / "lib"), "--check", "--t-final",
                 str(HORIZON), "--json", *extra])
    captured = capsys.readouterr()
    return code, json.loads(captured.out)["check"], captured.err


def test_the_docs_pendulum_is_sensitive_not_wrong(tmp_path, capsys):
    # Its closed loop drifted 7.8e-8 in u and --check exited 1, as for a wrong C.
    code, c, err = _check_json(tmp_path, capsys)
    d = c["double"]
    loop_u = d["closed_loop"]["deviation"]["u"]["relative"]
    if loop_u <= TOLERANCE:
        pytest.skip("the pendulum's closed loop stayed at round-off with this compiler")
    assert code == 3 and c["verdict"] == "sensitive" and not c["passed"] and c["reasons"] == []
    for key in CHECKED:
        assert d["shadow"]["deviation"][key]["relative"] <= TOLERANCE
    assert d["shadow"]["deviation"]["x"]["max_abs"] == 0.0
    # Its closed loop left the simulator's trajectory; on its own the C is at round-off too.
    assert d["mirror"]["steps"] == c["steps"] and c["float"]["mirror"] is None
    for key in CHECKED:
        assert d["mirror"]["deviation"][key]["relative"] <= TOLERANCE
        assert d["mirror"]["deviation"][key]["scale"] > 0
    own = c["perturbed"]["deviation"]
    assert c["sensitivity"] == own["u"]["relative"] > 0
    assert loop_u <= SENSITIVITY_FACTOR * own["u"]["relative"]
    assert c["sensitive"][0].startswith("u ") and "amplifies round-off" in err
    assert set(own) >= {"u", "s", "v_norm", "fhat", "ghat", "x"}


def test_the_printed_report_names_the_verdict_and_the_simulators_own_row(tmp_path, capsys):
    code = main(["export", "c", PLANT, "--out", str(tmp_path / "lib"), "--check", "--t-final",
                 str(HORIZON)])
    out = capsys.readouterr().out
    rows = {line[:20].strip(): line[20:].split() for line in out.splitlines()}
    assert len(rows["simulator v0 +-1 ulp"]) == 6     # u, s, ||v||, fhat, ghat, x
    if code == 3:
        assert rows["double mirror"][5] == "-"       # x: the closed loop's own, mirrored
    last = out.strip().splitlines()[-1]
    if code == 3:
        assert last.startswith("sensitive: the C agrees with the simulator")
        assert "(exit status 3)" in last
    else:
        assert code == 0 and last.startswith("passed: ")


def test_help_states_the_exit_statuses(capsys):
    with pytest.raises(SystemExit) as info:
        main(["export", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for fragment in ("0 written", "1 --check failed: the C disagrees with the simulator",
                     "2 invalid input", "3 --check: the C agrees with the simulator"):
        assert fragment in text


def _mutate(monkeypatch, old: str, new: str) -> None:
    """The generated source with the literal ``old`` (once in it) replaced by ``new``."""
    original = tables.controller_library

    def mutated(*args, **kwargs):
        files = original(*args, **kwargs)
        assert files[SOURCE].count(old) == 1
        return {**files, SOURCE: files[SOURCE].replace(old, new)}

    monkeypatch.setattr(tables, "controller_library", mutated)


def test_a_wrong_sign_fails_with_status_1_on_the_sensitive_loop(tmp_path, capsys, monkeypatch):
    _mutate(monkeypatch, float.hex(K1), float.hex(-K1))
    code, c, err = _check_json(tmp_path, capsys)
    assert code == 1 and c["verdict"] == "failed" and not c["passed"]
    assert any(r.startswith("shadow: relative deviation of u") for r in c["reasons"])
    assert "check failed" in err


def test_a_gain_off_by_parts_per_billion_fails_on_the_shadow_run(monkeypatch):
    # k1 + 6e-7 (2.6e-9 of it): u moves by 1.3e-9 of its range in shadow, and the closed loop
    # by about what the loop's sensitivity makes of round-off; the shadow judges the code.
    dep = deployment(PLANT)
    files = tables.controller_library(dep.plant, dep.controllers, dt=dep.simulation["dt"],
                                      title=dep.title)
    old = float.hex(K1)
    assert files[SOURCE].count(old) == 1
    files[SOURCE] = files[SOURCE].replace(old, float.hex(K1 + 5 * 2.0 ** -23))
    result = check(dep, files, t_final=HORIZON, repeats=1)
    assert result["verdict"] == "failed" and not result["passed"]
    shadow_u = result["double"]["shadow"]["deviation"]["u"]["relative"]
    assert 1.1 * TOLERANCE < shadow_u < 1e-8
    assert f"shadow: relative deviation of u {shadow_u:.3g} exceeds 1e-09" in result["reasons"]


def test_a_c_wrong_only_off_the_simulators_trajectory_fails_on_the_mirror(tmp_path):
    # The C multiplies u by 1 + 1e-6 at the one state its closed loop reaches when it first
    # leaves the simulator's trajectory (by round-off), and nowhere else: the shadow run, on
    # the simulator's states, never meets it.
    dep = deployment(PLANT)
    s = dep.simulation
    files = tables.controller_library(dep.plant, dep.controllers, dt=s["dt"], title=dep.title)
    sim = simulate(dep.plant, list(dep.controllers), HORIZON, dt=s["dt"],
                   substeps=s["substeps"], seed=s["seed"], weights=dep.weights, band=s["band"],
                   divergence_bound=s["divergence_bound"])
    so = compile_shared(files, tmp_path / "exact")
    ctrl = CController(so, dep.plant.n_loops, dep.plant.n_states, dep.weights.shape[2])
    run = run_closed_loop(dep.plant, dep.controllers, ctrl, dep.weights, t_final=HORIZON,
                          dt=s["dt"], substeps=s["substeps"], seed=s["seed"],
                          divergence_bound=s["divergence_bound"])
    own, theirs = run["inputs"]["x"][:, 0], sim.x[:, 0]
    off = [k for k in range(len(theirs)) if own[k] != theirs[k] and own[k] not in theirs
           and own[k] not in own[:k]]
    if not off:
        pytest.skip("the pendulum's closed loop stayed on the simulator's states with this "
                    "compiler")
    k, kick = off[0], 1e-6
    step = "        u[0] = u_i;\n"
    assert files[SOURCE].count(step) == 1
    files[SOURCE] = files[SOURCE].replace(step, (
        f"        if ((double)x[0] == {float.hex(float(own[k]))}) {{ u_i = (fvsafc_real)"
        f"((double)u_i * (1 + {kick!r})); }}\n" + step))
    result = check(dep, files, t_final=HORIZON, repeats=1)
    d = result["double"]
    for key in CHECKED:
        assert d["shadow"]["deviation"][key]["relative"] <= TOLERANCE, key
    assert result["verdict"] == "failed"
    # The mirror sees the kick, at its size: kick |u_k| over the largest |u| of the mirror.
    rel = d["mirror"]["deviation"]["u"]
    assert rel["max_abs"] == pytest.approx(kick * abs(run["u"][k, 0]), rel=1e-3)
    assert rel["relative"] > TOLERANCE
    assert any(r.startswith(f"mirror: relative deviation of u {rel['relative']:.3g} exceeds")
               for r in result["reasons"])
