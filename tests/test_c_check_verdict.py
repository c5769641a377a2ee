"""The verdict of ``fvsafc export c --check``: the code is judged by the shadow run (the C fed
the simulator's very inputs), the closed loop against the loop's own sensitivity to round-off.
A sensitive closed loop exits 3, a wrong C exits 1 however sensitive the loop."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from fvsafc.cli import main
from fvsafc.codegen.c_export import SOURCE
from fvsafc.deploy import tables
from fvsafc.deploy.c_build import compiler
from fvsafc.deploy.check import (
    CHECKED,
    SENSITIVITY_FACTOR,
    TOLERANCE,
    check,
    deployment,
    verdict,
)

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
    # ||v|| within the tolerance).
    assert verdict(_dev(7.76e-8, 1.49e-11, 1.03e-14), EXACT, PERTURBED) == (
        "sensitive", [], ["u 7.8e-08 (1.1x)"])
    # Each of u, s and ||v|| against its own movement.
    assert verdict(_dev(7.76e-8, 1.2e-9, 1.03e-14), EXACT, PERTURBED)[2] == [
        "u 7.8e-08 (1.1x)", "s 1.2e-09 (85x)"]
    assert verdict(_dev(7.76e-8, 2e-9, 1.03e-14), EXACT, PERTURBED)[0] == "failed"
    # A C with k1 off by 2.6e-9 (measured): its closed loop is within what the sensitivity
    # explains, its shadow run is not; the shadow decides.
    result, reasons, _ = verdict(_dev(4.99e-6, 9.46e-10, 1.51e-12), _dev(1.29e-9, 0.0, 1.75e-16),
                                 PERTURBED)
    assert result == "failed"
    assert reasons == ["shadow: relative deviation of u 1.29e-09 exceeds 1e-09"]
    # Beyond SENSITIVITY_FACTOR times the simulator's own movement: not explained.
    over = 1.01 * SENSITIVITY_FACTOR * PERTURBED["u"]["relative"]
    result, reasons, _ = verdict(_dev(over), EXACT, PERTURBED)
    assert result == "failed" and reasons[0].startswith("closed loop: relative deviation of u")
    assert verdict(_dev(0.99 * over), EXACT, PERTURBED)[0] == "sensitive"
    # A loop that a last-bit change does not move explains nothing beyond the tolerance, and a
    # NaN passes nowhere.
    assert verdict(_dev(1e-8), EXACT, _dev(0.0))[0] == "failed"
    assert verdict(_dev(math.nan), EXACT, PERTURBED)[0] == "failed"
    assert verdict(EXACT, _dev(math.nan), PERTURBED)[0] == "failed"
    assert verdict(EXACT, EXACT, _dev(math.nan))[0] == "passed"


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
