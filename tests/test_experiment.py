"""Experiment files: the schema rejects bad files naming file, key and reason; a user plant
written as text runs exactly like the built-in one; cases are reproducible single runs."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fvsafc.cli import main as cli_main
from fvsafc.examples import paper as examples
from fvsafc.experiments import experiment
from fvsafc.experiments.experiment import (
    ExperimentError,
    build,
    config_document,
    dumps_toml,
    load_experiment,
    parse_experiment,
    simulate_config,
)
from fvsafc.simulation.plots import PANELS
from fvsafc.simulation.simulator import module_source, plant_module, simulate

ROOT = Path(__file__).resolve().parents[1]
ANALYSIS = sorted((ROOT / "analysis").glob("*/*.toml"))


def _gains(i: int) -> str:
    return "\n".join(f"{k} = {v!r}" for k, v in examples.EXAMPLE1_GAINS[i].as_dict().items())


#: Example 1 (39)-(42) written as text: must run exactly like examples.example1().
USER_EXAMPLE1 = f'''
[experiment]
name = "user-example1"

[plant]
loops = 2
f = ["a1*sin(x1)*x2dot", "-a2*sin(x2)*x1dot"]
g = ["(b1*x1dot_tau*sin(x1_tau) + b2)*x1dot_tau + b3*sin(x1_tau)*(x1dot_tau + x2dot_tau)*x2dot_tau",
     "-b4*sin(x2_tau)*x1_tau*x1dot_tau + (b5*cos(x2_tau) - b6)*x2dot_tau"]
tau = ["0.7*cos(t) + 2", "0.7*cos(t) + 2"]
d = ["0.5*sin(2*t)*exp(-0.5*t)", "0.5*cos(2*t)*exp(-0.3*t)"]
x0 = [0.2, 0.5, 0.6, 0.4]

[plant.parameters]
a1 = 0.5
a2 = 0.3
b1 = 0.4
b2 = 3.0
b3 = 0.1
b4 = 0.4
b5 = 5.0
b6 = 2.0

[controller]
kind = "fvsafc"
centres = [-1.5, 0.0, 1.5]
reference = ["(0.3*sin(5*t) + 0.6)*(2 + 0.5*exp(-0.5*t^2))",
             "-(0.4*sin(3*t) + 0.8)*(2 - 0.5*exp(-0.5*t^2))"]

[[controller.loop]]
{_gains(0)}

[[controller.loop]]
{_gains(1)}

[simulation]
t_final = 1.0
seed = 3
'''

SHORT_EXAMPLE1 = '''
[plant]
example = "example1"
[simulation]
t_final = 0.5
'''


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analysis_files_are_valid(path):
    exp = load_experiment(path)
    assert exp.n_cases >= 1


def test_seeds_file_is_10000_cases_of_example1():
    exp = load_experiment(ROOT / "analysis" / "sweeps" / "example1_seeds.toml")
    assert exp.n_cases == 10_000
    assert exp.config["plant"]["example"] == "example1"
    assert set(exp.random) == {"plant.x0"}


def test_user_plant_runs_exactly_like_the_builtin_example():
    exp = parse_experiment(USER_EXAMPLE1, "user.toml")
    cfg = exp.resolve({}, 3)
    plant, ctrls = examples.get_example("example1")
    # Parsed text prints the very source of the built-in plant: one compiled module for both.
    assert module_source(build(cfg).plant) == module_source(plant)
    user = simulate_config(cfg)
    ref = simulate(plant, ctrls, 1.0, seed=3)
    np.testing.assert_allclose(user.x, ref.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(user.u, ref.u, rtol=1e-12, atol=1e-9)


def test_parameters_in_f_and_g_are_runtime_coefficients():
    """Sweeping a coefficient reuses one compiled module: the source has no values."""
    a = parse_experiment(USER_EXAMPLE1, "user.toml")
    p1 = build(a.resolve({"plant.b2": 3.0})).plant
    p2 = build(a.resolve({"plant.b2": 7.5})).plant
    assert p1.coefficients["b2"] != p2.coefficients["b2"]
    assert module_source(p1) == module_source(p2)
    assert plant_module(p1) is plant_module(p2)


def test_simulate_command_runs_a_file(tmp_path, capsys):
    from fvsafc.cli import main

    path = tmp_path / "short.toml"
    path.write_text(SHORT_EXAMPLE1)
    assert main(["simulate", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    plant, ctrls = examples.get_example("example1")
    ref = simulate(plant, ctrls, 0.5, seed=0)
    assert out["rms"] == pytest.approx(list(ref.metrics.rms), rel=1e-12)
    assert out["experiment"] == "short"
    # The text table: every column starts where its heading does, whatever the digits.
    assert main(["simulate", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    head = next(line for line in lines if line.startswith("metric "))
    starts = [head.index("loop 1"), head.index("loop 2")]
    for line in lines[lines.index(head) + 1:]:
        if line.startswith("wrote"):
            break
        assert [line[k - 1] for k in starts] == [" ", " "] and line[starts[1]] != " ", line


def test_case_seed_draws_the_weights_simulate_draws():
    exp = parse_experiment(SHORT_EXAMPLE1 + "[sweep]\nseeds = {start = 5, count = 2}\n", "s.toml")
    case = list(exp.cases())[1]
    assert case.seed == 6
    res = simulate_config(exp.resolve(case.params, case.seed))
    plant, ctrls = examples.get_example("example1")
    ref = simulate(plant, ctrls, 0.5, seed=0, weights=None)
    assert res.metrics.rms != ref.metrics.rms      # another seed, other weights
    from fvsafc.experiments.experiment import initial_weights

    ref6 = simulate(plant, ctrls, 0.5, seed=0, weights=initial_weights(6, 2, 81))
    assert res.metrics.rms == ref6.metrics.rms


def test_random_draws_depend_on_the_seed_only():
    text = SHORT_EXAMPLE1 + '''
[sweep]
seeds = 4
[sweep.random]
"plant.x0" = {spread = [0.1, 0.2, 0.3, 0.4]}
"controller.loop1.k1" = {uniform = [100, 200]}
'''
    a, b = parse_experiment(text, "a.toml"), parse_experiment(text, "b.toml")
    for seed in range(4):
        assert a.draw(seed) == b.draw(seed)
    d = a.draw(2)
    assert 100 <= d["controller.loop1.k1"] <= 200
    lo = np.array([0.2, 0.5, 0.6, 0.4]) - [0.1, 0.2, 0.3, 0.4]
    assert np.all(np.array(d["plant.x0"]) >= lo)
    assert a.draw(1) != a.draw(2)
    cfg = a.resolve({}, 2)
    assert cfg["controller"]["loop"][0]["k1"] == d["controller.loop1.k1"]
    assert cfg["controller"]["loop"][1]["k1"] == 250.0


def test_keys_distinguish_cases_and_experiments():
    text = SHORT_EXAMPLE1 + '[sweep]\nseeds = 3\n[sweep.grid]\n"controller.k1" = [150, 170]\n'
    exp = parse_experiment(text, "k.toml")
    keys = [c.key for c in exp.cases()]
    assert len(keys) == len(set(keys)) == 6
    # The file name and the seed count are not part of a case's identity.
    other = parse_experiment(text.replace("seeds = 3", "seeds = 5"), "elsewhere.toml")
    assert [c.key for c in other.cases()][:3] == keys[:3]
    changed = parse_experiment(text.replace("t_final = 0.5", "t_final = 1.0"), "k.toml")
    assert not set(c.key for c in changed.cases()) & set(keys)


def test_toml_writer_round_trips():
    doc = {"a": {"x": 1, "y": 2.5, "s": 'q"uote', "v": [1.0, -2e-7, float("inf")],
                 "inner": {"z": True}},
           "b": {"loop": [{"k": 1}, {"k": 2}]}, "top": "level"}
    assert tomllib.loads(dumps_toml(doc)) == doc


def test_a_case_written_out_replays_itself(tmp_path):
    text = SHORT_EXAMPLE1 + '''
[sweep]
seeds = {start = 7, count = 1}
[sweep.random]
"plant.x0" = {spread = 0.3}
[sweep.grid]
"controller.loop2.k2" = [35.0]
'''
    exp = parse_experiment(text, "r.toml")
    case = next(exp.cases())
    cfg = exp.resolve(case.params, case.seed)
    path = tmp_path / "replay.toml"
    path.write_text(dumps_toml(config_document(cfg, name="replay")))
    again = load_experiment(path)
    assert again.n_cases == 1
    cfg2 = again.resolve({}, None)
    assert cfg2["plant"] == cfg["plant"]
    assert cfg2["controller"] == cfg["controller"]
    assert cfg2["simulation"] == cfg["simulation"]
    assert simulate_config(cfg2).metrics == simulate_config(cfg).metrics
    assert cli_main(["simulate", str(path), "--json"]) == 0


def test_a_spread_of_a_gain_shared_by_every_loop_draws_around_it():
    # It was refused for any file ("the loops' nominal values differ"), also when they agree.
    root = Path(__file__).parents[1]
    text = (root / "analysis" / "plants" / "coupled.toml").read_text()
    text += '\n[sweep]\nseeds = 20\n[sweep.random]\n"controller.k1" = {spread = 12.0}\n'
    exp = parse_experiment(text, "coupled.toml")
    drawn = [exp.draw(c.seed)["controller.k1"] for c in exp.cases()]
    assert len(set(drawn)) == 20 and all(108.0 <= k <= 132.0 for k in drawn)
    cfg = exp.resolve({}, 0)
    assert [loop["k1"] for loop in cfg["controller"]["loop"]] == [drawn[0]] * 2
    # Example 1's loops have their own paper gains: no one nominal value.
    with pytest.raises(ExperimentError, match=r"spread needs one nominal value, and the loops' "
                                              r"k1 differ \(\[.*\]\); draw "
                                              r"controller.loopI.k1"):
        parse_experiment(SHORT_EXAMPLE1 + '[sweep.random]\n"controller.k1" = {spread = 1.0}\n')


# --------------------------------------------------------------------------- bad files
BAD = [
    ("[plant]\nexample = 'example1'\n[bogus]\nx = 1\n",
     ["(top level)", "unknown key(s) ['bogus']"]),
    ("[plant]\nexample = 'example1'\ncolour = 1\n", ["plant:", "unknown key(s) ['colour']"]),
    ("[plant]\nexample = 'example3'\n", ["plant.example", "must be one of"]),
    ("[plant]\nexample = 'example1'\n[controller]\nk1 = 'big'\n",
     ["controller.k1", "must be a number, got str 'big'"]),
    ("[plant]\nexample = 'example1'\n[controller]\nmu2 = 2.3\n",
     ["controller.mu2", "mu2 must lie in (1, 2), got 2.3"]),
    ("[plant]\nexample = 'example1'\n[controller]\nk2 = -4\n", ["k2 must be > 0, got -4"]),
    ("[plant]\nexample = 'example1'\n[controller]\nalpha1 = 2\n",
     ["alpha1 must be an odd positive integer, got 2"]),
    ("[plant]\nexample = 'example1'\n[controller]\nalpha1 = 3.0\n",
     ["controller.alpha1", "must be an integer, got float"]),
    ("[plant]\nexample = 'example1'\n[controller]\nkind = 'pid'\n", ["controller.kind"]),
    ("[plant]\nexample = 'example1'\n[controller]\nkind = 'linear-smc'\n",
     ["controller.loop[1]", "missing gain(s) ['c', 'K', 'Phi']"]),
    ("[plant]\nexample = 'example1'\n[controller]\ngamma = 1.0\n",
     ["controller.gamma", "not a gain of controller kind 'fvsafc'"]),
    ("[plant]\nexample = 'example1'\ntau = ['0.7*cos(t) +', '2']\n",
     ["plant.tau[0]", "cannot parse '0.7*cos(t) +'", "end of text"]),
    ("[plant]\nexample = 'example1'\ntau = ['2', '2', '2']\n",
     ["plant.tau", "one entry per loop (2), got 3"]),
    ("[plant]\nexample = 'example1'\ntau = ['x1 + 2', '2']\n",
     ["plant.tau[0]", "unknown name 'x1'"]),
    ("[plant]\nloops = 1\nf = ['x1_tau']\ng = ['0']\ntau = ['1']\nx0 = [0, 0]\n"
     "[controller]\nreference = ['0']\n", ["plant.f[0]", "unknown name 'x1_tau'"]),
    ("[plant]\nloops = 1\nf = ['x1']\ng = ['0']\ntau = ['1']\nx0 = [0, 0]\n",
     ["controller.reference", "missing"]),
    ("[plant]\nloops = 1\nf = ['x1']\ng = ['0']\ntau = ['1']\n", ["plant.x0", "missing"]),
    ("[plant]\nloops = 1\nf = ['eval(x1)']\ng = ['0']\ntau = ['1']\nx0 = [0, 0]\n"
     "[controller]\nreference = ['0']\n", ["plant.f[0]", "unknown function 'eval'"]),
    ("[plant]\nexample = 'example1'\nx0 = [1, 2]\n", ["plant.x0", "must have 4 entries"]),
    ("[plant]\nexample = 'example1'\n[plant.parameters]\nsin = 1\n",
     ["plant.parameters.sin", "taken by"]),
    ("[plant]\nexample = 'example1'\n[simulation]\nt_final = 0.0105\n",
     ["simulation.t_final", "whole number of control periods"]),
    ("[plant]\nexample = 'example1'\n[simulation]\nseed = -1\n", ["simulation.seed", ">= 0"]),
    ("[plant]\nexample = 'example1'\n[sweep]\nseeds = 0\n", ["sweep.seeds", ">= 1"]),
    ("[plant]\nexample = 'example1'\n[sweep.grid]\n'plant.tau' = [1, 2]\n",
     ["sweep.grid.'plant.tau'", "not sweepable"]),
    # A swept gain's refusal names the path as the sweep spells it (and the loop it failed).
    ("[plant]\nexample = 'example1'\n[sweep.grid]\n'controller.k1' = [100, -1]\n",
     ["sweep.grid point", ": controller.k1 must be > 0, got -1 (loop 1)"]),
    ("[plant]\nexample = 'example1'\n[sweep.grid]\n'controller.loop2.omega2' = [0.5, 1.5]\n",
     ["sweep.grid point", ": controller.loop2.omega2 must lie in (0, 1), got 1.5"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n"
     "'controller.loop1.k2' = {uniform = [-5.0, 10.0]}\n",
     ["sweep.random.'controller.loop1.k2' = -5", ": controller.loop1.k2 must be > 0, got -5"]),
    ("[plant]\nexample = 'example1'\n[sweep.grid]\n'controller.loop3.k1' = [100]\n",
     ["controller.loopI.GAIN (I in 1..2)"]),
    ("[plant]\nexample = 'example1'\n[sweep.grid]\n'controller.k1' = [100, 100]\n",
     ["values must be distinct"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n'plant.x1' = {beta = [1, 2]}\n",
     ["sweep.random.'plant.x1'", "must be one of"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n'plant.x1' = {uniform = [2, 1]}\n",
     ["lo <= hi"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n"
     "'controller.omega2' = {uniform = [0.5, 1.5]}\n",
     ["omega2 must lie in (0, 1), got 1.5"]),
    ("[plant]\nexample = 'example1'\n[falsify]\nmaxiter = 3\n", ["falsify.bounds", "missing"]),
    ("[plant]\nexample = 'example1'\n[falsify.bounds]\n'plant.x1' = [1, -1]\n", ["lo < hi"]),
    ("[plant]\nexample = 'example1'\n[simulation\n", ["not valid TOML"]),
    ("[controller]\nkind = 'fvsafc'\n", ["plant", "missing"]),
    ("[plant]\nexample = 'example1'\ntau = ['0.15 - 0.1*t', '2']\n",
     ["plant.tau:", "delay tau_1(t) must be >= 0", "at t = 1.5"]),
    ("[plant]\nexample = 'example1'\ntau = ['2', '0.2 + 0.1*sin(20*t)']\n",
     ["plant.tau:", "delay tau_2(t) must grow slower than time", "d tau/dt = 2"]),
    ("[plant]\nexample = 'example1'\ntau = ['sqrt(0.01 - t)', '2']\n",
     ["plant.tau:", "delay tau_1(t) is not finite"]),
    ("[plant]\nexample = 'example1'\nd = ['0', 'dd*dd*sin(t)']\n[plant.parameters]\n"
     "dd = 1e200\n", ["plant.d:", "disturbance d_2(t) is not finite"]),
    ("[plant]\nexample = 'example1'\ntau = ['0.15 + 0.05*sin(dd*dd*t)', '2']\n"
     "[plant.parameters]\ndd = 1e308\n", ["plant.tau:", "delay tau_1(t) is not finite"]),
    ("[plant]\nexample = 'example1'\n[falsify]\nseed = 4294967296\n"
     "[falsify.bounds]\n'plant.x1' = [0, 1]\n", ["falsify.seed", "<= 4294967295"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n'plant.x0' = {spread = 0.3}\n"
     "'plant.x1' = {uniform = [0.2, 0.8]}\n", ["sweep:", "'plant.x0' and 'plant.x1' both set x1"]),
    ("[plant]\nexample = 'example1'\n[sweep.random]\n'plant.x0' = {spread = 0.3}\n"
     "[sweep.grid]\n'plant.x2dot' = [0.1, 0.2]\n", ["'plant.x0' and 'plant.x2dot'"]),
    ("[plant]\nexample = 'example1'\nd = ['grav*sin(t)', '0']\n[plant.parameters]\n"
     "grav = 9.81\ngarv = 1.0\n", ["plant.parameters.garv", "is used by no expression"]),
    ("[plant]\nloops = 1\nf = ['sqrt(x1 - 1)']\ng = ['0']\ntau = ['1']\nx0 = [0.5, 0]\n",
     ["plant.f[0]", "is complex", "at the initial state (x1 = 0.5, x1dot = 0"]),
    ("[plant]\nloops = 1\nf = ['0']\ng = ['1/(x1_tau - 0.5)']\ntau = ['1']\nx0 = [0.5, 0]\n",
     ["plant.g[0]", "is not finite at the initial state"]),
    ("[plant]\nloops = 1\nf = ['x1*1e200*1e200']\ng = ['0']\ntau = ['1']\nx0 = [0.5, 0]\n",
     ["plant.f[0]", "constant beyond the float range"]),
    ("[plant]\nexample = 'example1'\n[sweep]\nseeds = 100000000000\n",
     ["sweep:", "100000000000 cases would take ~", "years", "FVSAFC_MAX_SWEEP_SECONDS"]),
    ("[plant]\nexample = 'example1'\n[controller]\nkind = 'sliding'\nsurface = 'terminal'\n"
     "beta = 2.0\ngamma = 1.4\n", ["gamma of the terminal surface must lie in (0, 1), got 1.4"]),
    ("[plant]\nexample = 'example1'\n[plant.noise]\nlow = 1.0\nhigh = -1.0\n",
     ["plant.noise.high", "must be >= plant.noise.low = 1, got -1"]),
    ("[experiment]\nname = '../evil'\n[plant]\nexample = 'example1'\n",
     ["experiment.name", "must be a file name", "'../evil'"]),
    ("[experiment]\nname = 'a/b'\n[plant]\nexample = 'example1'\n", ["experiment.name"]),
    ("[experiment]\nname = '.hidden'\n[plant]\nexample = 'example1'\n", ["experiment.name"]),
    ("[experiment]\nname = ''\n[plant]\nexample = 'example1'\n", ["experiment.name"]),
    ("[plant]\nexample = 'example1'\n[controller]\ncentres = [-1.0, 0.0, 0.0]\n",
     ["controller.centres", "must be distinct", "got 0 twice"]),
    # A subnormal width was refused by the basis without the key ("widths must have ...").
    ("[plant]\nexample = 'example1'\n[controller]\nwidth = 1e-320\n",
     ["controller.width: must have a finite reciprocal 1/width", "got 9.99989e-321"]),
]


@pytest.mark.parametrize("text, fragments", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_files_are_rejected_with_file_key_and_reason(tmp_path, text, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ExperimentError) as info:
        load_experiment(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: "), msg
    for fragment in fragments:
        assert fragment in msg, msg


def test_bad_file_exits_2_from_the_cli(tmp_path, capsys):
    from fvsafc.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(BAD[4][0])
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "mu2 must lie in (1, 2)" in err
    assert main(["sweep", str(path)]) == 2


# --------------------------------------------------------------------------- the split modules
def test_public_names_stay_importable_from_experiment():
    from fvsafc.experiments import build as build_mod
    from fvsafc.experiments import config, schema, toml_writer

    # Other modules import these from fvsafc.experiments.experiment.
    for name in ("Case", "Experiment", "ExperimentError", "Built", "build", "initial_weights",
                 "load_experiment", "parse_experiment", "n_rules", "simulate_config",
                 "dumps_toml", "config_document", "case_key", "CONTROLLER_KINDS",
                 "FORMAT_VERSION", "_assign"):
        assert hasattr(experiment, name), name
    assert set(experiment.__all__) <= set(dir(experiment))
    assert experiment.Experiment is config.Experiment
    assert experiment.build is build_mod.build
    assert experiment.parse_experiment is schema.parse_experiment
    assert experiment.dumps_toml is toml_writer.dumps_toml
    assert experiment._assign is config.assign


def test_controller_kinds_are_the_controller_registry():
    from fvsafc.control.registry import CONTROLLERS

    assert experiment.CONTROLLER_KINDS == {n: s.gains.names for n, s in CONTROLLERS.items()}
    for kind, gains in experiment.CONTROLLER_KINDS.items():
        text = SHORT_EXAMPLE1 + f"[controller]\nkind = '{kind}'\n"
        required = CONTROLLERS[kind].gains.required
        if required:
            missing = re.escape(f"missing gain(s) {list(required)}")
            with pytest.raises(ExperimentError, match=missing):
                parse_experiment(text, "k.toml")
        own = "".join(f"{g} = 2.0\n" for g in required)
        cfg = parse_experiment(text + own, "k.toml").resolve({})
        if CONTROLLERS[kind].gains.partial:   # sliding: the gains of its (default) pair
            from fvsafc.control.registry import sliding_gain_names

            gains = sliding_gain_names("fast_terminal", "two_power")
        assert tuple(cfg["controller"]["loop"][0]) == gains
        assert [c.name for c in build(cfg).controllers] == [kind, kind]


def test_gd_fuzzy_takes_the_files_filter_time():
    text = SHORT_EXAMPLE1 + """[controller]
kind = "gd-fuzzy"
eps_source = "measured"
filter_time = 0.02
c = 10.0
K = 100.0
Phi = 0.2
gamma = 300.0
"""
    ctrls = build(parse_experiment(text, "gd.toml").resolve({})).controllers
    assert [c.filter_time for c in ctrls] == [0.02, 0.02]
    assert [c.eps_source for c in ctrls] == ["measured", "measured"]


def test_only_integer_gains_are_integer_paths():
    # A plant parameter may share a gain's name: it is a real number, drawn like any other.
    text = SHORT_EXAMPLE1.replace("[simulation]", 'd = ["alpha1*sin(t)", "0"]\n[simulation]') \
        + """[plant.parameters]
alpha1 = 0.5
[sweep]
seeds = 2
[sweep.random]
"plant.alpha1" = {uniform = [0.0, 1.0]}
"""
    exp = parse_experiment(text, "p.toml")
    assert 0.0 <= exp.draw(1)["plant.alpha1"] <= 1.0
    with pytest.raises(ExperimentError, match="cannot be drawn at random"):
        parse_experiment(SHORT_EXAMPLE1 + "[sweep.random]\n"
                         "'controller.alpha1' = {uniform = [1, 3]}\n", "a.toml")


SHARED_OVERRIDDEN = """
[plant]
example = "example1"
[controller]
{shared}
[[controller.loop]]
{key} = {v1}
[[controller.loop]]
{key} = {v2}
"""


def test_a_shared_gain_every_loop_overrides_is_still_checked():
    bad = SHARED_OVERRIDDEN.format(shared="mu2 = 2.0", key="mu2", v1=1.1, v2=1.3)
    msg = r"controller\.mu2: .*mu2 must lie in \(1, 2\), got 2"
    with pytest.raises(ExperimentError, match=msg):
        parse_experiment(bad)
    ok = parse_experiment(SHARED_OVERRIDDEN.format(shared="k1 = 100.0", key="k1", v1=170, v2=250))
    cfg = ok.resolve(next(ok.cases(limit=1)).params, 0)
    assert [loop["k1"] for loop in cfg["controller"]["loop"]] == [170.0, 250.0]


USER_PLANT = """
[plant]
loops = 1
f = ["-9.8*sin(x1) - 0.2*x1dot"]
g = ["0.5*tanh(x1_tau)"]
tau = ["0.2"]
x0 = [0.5, 0.0]
[controller]
reference = ["sin(t)/4"]
sigma1 = 0.06
sigma2 = 0.01
mu1 = 1.4
mu2 = 1.3
k1 = 230
k2 = 185
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.01
lambda2 = 0.01
"""


def test_a_user_plant_file_defaults_alpha1_alpha2_to_3_5_as_the_api_does():
    exp = parse_experiment(USER_PLANT)
    loop = exp.resolve(next(exp.cases(limit=1)).params, 0)["controller"]["loop"][0]
    assert (loop["alpha1"], loop["alpha2"]) == (3, 5)
    with pytest.raises(ExperimentError, match="alpha"):
        parse_experiment(USER_PLANT + "alpha1 = 4\n")   # even: not an odd integer


DIVERGING = (USER_PLANT.replace('f = ["-9.8*sin(x1) - 0.2*x1dot"]', 'f = ["50*x1^3 + 10*x1dot"]')
             .replace('tau = ["0.2"]', 'tau = ["0.15 + 0.05*sin(t)"]')
             + "[simulation]\nt_final = 2.0\ndivergence_bound = 1.0\n")


def test_a_divergence_bound_the_initial_state_exceeds_is_refused_at_its_key():
    # It was read, and every run then stopped "diverged at t = 0".
    with pytest.raises(ExperimentError, match=r"simulation\.divergence_bound: must bound the "
                       r"initial state .* \|x0\| of x1 is 0\.5, got 0\.4"):
        parse_experiment(USER_PLANT + "[simulation]\ndivergence_bound = 0.4\n")
    # At |x0| itself the state is within the bound.
    parse_experiment(USER_PLANT + "[simulation]\ndivergence_bound = 0.5\n")


def test_a_run_failing_at_its_first_step_says_its_figures_and_file_are_not_written(
        tmp_path, capsys):
    # They were skipped without a word: the user looked for files that were never written.
    from fvsafc.cli import main

    path = tmp_path / "first.toml"
    path.write_text(USER_PLANT.replace("k1 = 230", "k1 = 1e300"))
    code = main(["simulate", str(path), "--plot", str(tmp_path), "--save",
                 str(tmp_path / "run.csv")])
    err = capsys.readouterr().err
    assert code == 1 and "simulation diverged at t = 0.0010 s" in err
    assert ("fvsafc simulate: no figures and no file written: the run failed at its first "
            "step (1 sample before the failure)\n") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["first.toml"]


def test_a_diverged_simulate_still_writes_its_figures_and_traces_up_to_the_failure(tmp_path,
                                                                                   capsys):
    # They were not written at all, leaving nothing to inspect.
    from fvsafc.cli import main
    from fvsafc.experiments.build import simulate_config

    path = tmp_path / "d.toml"
    path.write_text(DIVERGING)
    res = simulate_config(load_experiment(path).resolve({}, 0), throw=False)
    assert res.status == "diverged" and res.t.size > 1
    code = main(["simulate", str(path), "--plot", str(tmp_path), "--save",
                 str(tmp_path / "run.csv")])
    err = capsys.readouterr().err
    assert code == 1 and err.rstrip().endswith(res.message.strip())
    assert f"wrote {tmp_path / 'run.csv'} (up to the failure)" in err
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(
        f"d_{panel}.png" for panel in PANELS)
    data = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=3)
    np.testing.assert_array_equal(data[:, 0], res.t)
