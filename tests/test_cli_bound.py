"""``fvsafc bound``: the reaching-phase report, in-process through :func:`fvsafc.cli.main`."""

from __future__ import annotations

import json
import re

import pytest

from fvsafc.cli import main
from fvsafc.theory import bounds

EX1_C1 = ["--k1", "170", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3"]


def run_json(capsys, argv):
    assert main(["bound", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("s0", [0.0, 1.0, -3.0, 300.0])
def test_json_matches_bounds_functions(capsys, s0):
    rep = run_json(capsys, [*EX1_C1, "--s0", str(s0)])
    assert {"exact", "paper", "fixed_time", "crossover_V0"} <= set(rep)
    betas = bounds.reaching_betas(170, 60, 1.1, 0.3)
    V0 = s0 ** 2 / 2
    assert rep["V0"] == V0
    assert [rep[k] for k in ("beta1", "beta2", "a", "b")] == list(betas)
    assert rep["exact"] == bounds.reaching_time(s0, 170, 60, 1.1, 0.3)
    assert rep["exact"] == pytest.approx(bounds.settling_time(V0, *betas), rel=1e-13, abs=0)
    assert rep["paper"] == bounds.settling_time_paper(V0, *betas)
    assert rep["fixed_time"] == bounds.fixed_time_bound(*betas)
    assert rep["crossover_V0"] == bounds.crossover_V0(*betas)
    assert rep["paper_valid"] is (V0 <= rep["crossover_V0"])


def test_text_report_names_the_verdict(capsys):
    assert main(["bound", *EX1_C1, "--s0", "300"]) == 0
    out = capsys.readouterr().out
    assert "crossover" in out and "NO: P < T" in out
    assert main(["bound", *EX1_C1, "--s0", "1"]) == 0
    assert "yes: P >= T" in capsys.readouterr().out


def test_omega1_at_most_one_reports_exact_time_only(capsys):
    rep = run_json(capsys, ["--k1", "170", "--k2", "60", "--omega1", "0.9", "--omega2", "0.3",
                            "--s0", "1"])
    assert rep["exact"] == bounds.reaching_time(1.0, 170, 60, 0.9, 0.3)
    assert rep["paper"] is None and rep["fixed_time"] is None and rep["crossover_V0"] is None


def test_plot_is_written_atomically_as_png(tmp_path, capsys):
    path = tmp_path / "reaching_bound.png"
    assert main(["bound", *EX1_C1, "--s0", "1", "--plot", str(tmp_path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left
    assert f"wrote {path}" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["--k1", "-1", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3", "--s0", "1"],
     "k1 must be > 0, got -1"),
    (["--k1", "170", "--k2", "60", "--omega1", "0.2", "--omega2", "0.3", "--s0", "1"],
     "omega1 must be > omega2 = 0.3, got 0.2"),
    (["--k1", "170", "--k2", "60", "--omega1", "1.1", "--omega2", "1.5", "--s0", "1"],
     "omega2 must lie in (0, 1), got 1.5"),
    (["--k1", "170", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3", "--s0", "nan"],
     "s0 must be finite, got nan"),
])
def test_bad_parameters_exit_2_with_one_line(capsys, argv, needle):
    assert main(["bound", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [["--k1", "x", "--k2", "1", "--omega1", "1.1", "--omega2", "0.3",
                                   "--s0", "1"], ["--k1", "1"], ["example1", "--k1", "1"]])
def test_malformed_command_line_exits_2_with_one_line(capsys, argv):
    try:
        code = main(["bound", *argv])
    except SystemExit as info:
        code = info.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("fvsafc bound: error:") and err.count("\n") == 1


def test_plot_into_a_file_exits_2(tmp_path, capsys):
    target = tmp_path / "x.png"
    target.write_text("")
    assert main(["bound", *EX1_C1, "--s0", "1", "--plot", str(target)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_a_file_with_units_prints_e0_and_its_rate_in_them(capsys, tmp_path):
    # bound FILE printed 'e(0) = 0.2, e'(0) = -0.5' for a plant in m and rad, whose figures
    # and tables are labelled with its units.
    path = tmp_path / "two.toml"
    path.write_text("""
[plant]
loops = 2
f = ["-x1dot", "-x2dot"]
g = ["0", "0"]
tau = ["0", "0"]
x0 = [0.2, 0.0, 0.1, 0.0]
units = ["m", "rad"]
[controller]
reference = ["0", "0.5*t"]
sigma1 = 0.5
sigma2 = 0.05
mu1 = 1.3
mu2 = 1.2
k1 = 120
k2 = 60
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
""")
    assert main(["bound", str(path)]) == 0
    out = capsys.readouterr().out
    assert "loop 1: e(0) = 0.2 m, e'(0) = 0 m/s" in out, out
    assert "loop 2: e(0) = 0.1 rad, e'(0) = -0.5 rad/s" in out, out
    # s of (2) is in the error's unit and V = s^2/2 in its square, crossover included.
    loop1, loop2 = out.split("\nloop 2: ")
    assert re.search(r"s0 = [0-9.e+-]+ m\n", loop1) and re.search(r"V0 = s0\^2/2 = \S+ m\^2\n",
                                                                    loop1), loop1
    assert re.search(r"V0\*\s+= \S+ m\^2\s+\(\|s0\*\| = \S+ m\)", loop1), loop1
    assert re.search(r"s0 = [0-9.e+-]+ rad\n", loop2) and " rad^2" in loop2, loop2
    assert run_json(capsys, [str(path)])["units"] == ["m", "rad"]


@pytest.mark.parametrize(("s0", "printed"), [("1e-300", "5.000000000e-601"),
                                             ("-1e-160", "5.000000000e-321")])
def test_an_underflowing_v0_is_printed_exactly_from_s0(capsys, s0, printed):
    # s0^2/2 below the normal range is 0 or a subnormal of few digits: the report prints the
    # exact value rather than "V0 = 0" beside a nonzero exact time.
    assert main(["bound", *EX1_C1, f"--s0={s0}"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "V0 = s0^2/2" in ln)
    assert printed in line and "below float64's normal range" in line


def test_a_normal_v0_is_printed_plainly(capsys):
    assert main(["bound", *EX1_C1, "--s0", "3"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "V0 = s0^2/2" in ln)
    assert line.strip() == "V0 = s0^2/2 = 4.5"


@pytest.mark.parametrize("k1, k2, name", [("1e308", "60", "k1"), ("170", "1.7e308", "k2")])
def test_a_gain_whose_beta_overflows_is_named_in_one_line(capsys, k1, k2, name):
    # k1 = 1e308 printed numpy's overflow warning (two lines of bounds.py) and then
    # "beta1 must be finite, got inf": an inner quantity, not the option given.
    argv = ["--k1", k1, "--k2", k2, "--omega1", "1.1", "--omega2", "0.3", "--s0", "1"]
    assert main(["bound", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Warning" not in err, err
    assert f"{name} must be <= " in err and f"got {float(k1 if name == 'k1' else k2):g}" in err


def test_a_file_loop_whose_beta_overflows_is_named_by_its_loop(capsys, tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("""
[plant]
loops = 2
f = ["-x1dot", "-x2dot"]
g = ["0", "0"]
tau = ["0", "0"]
x0 = [0.2, 0.0, 0.1, 0.0]
[controller]
reference = ["0", "0"]
sigma1 = 0.5
sigma2 = 0.05
mu1 = 1.3
mu2 = 1.2
k2 = 60
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.05
lambda2 = 0.05
[[controller.loop]]
k1 = 120
[[controller.loop]]
k1 = 1e308
""")
    assert main(["bound", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Warning" not in err, err
    assert "loop 2: k1 must be <= " in err and "got 1e+308" in err, err


@pytest.mark.parametrize("omega1", ["1e300", "2100"])
def test_an_exponent_whose_power_overflows_is_named_not_the_gain(capsys, omega1):
    # 2^((1+omega1)/2) itself overflows: the message was "k1 must be <= 0 ..., got 170" after
    # numpy's overflow warning, naming a gain no value of which would do.
    argv = ["--k1", "170", "--k2", "60", "--omega1", omega1, "--omega2", "0.3", "--s0", "1"]
    assert main(["bound", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Warning" not in err, err
    assert "omega1 must be < 2047" in err and f"got {float(omega1):g}" in err, err
