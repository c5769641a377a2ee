"""The controller as generated C99: it compiles without a warning, computes what the simulator
computes in the closed loop (u, s, weights at round-off level), and a changed derivation or a
dropped precision flag is caught by the check."""

from __future__ import annotations

import json
import math
import platform
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from fvsafc.cli import main
from fvsafc.codegen.c_export import HEADER, SOURCE
from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.laws import law_functions_source
from fvsafc.deploy.c_build import CFLAGS, CController, compile_shared, compiler
from fvsafc.deploy.check import TOLERANCE, check, deployment
from fvsafc.deploy.closed_loop import MIRRORED, mirror, run_closed_loop
from fvsafc.deploy.tables import controller_library
from fvsafc.derive import symbolic
from fvsafc.examples import paper as examples

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc) on the PATH")

#: A user plant of one loop: a damped pendulum with a time-varying delayed coupling, eps
#: measured (the filter of the C library), gains in the style of Example 1.
PENDULUM = """
[experiment]
name = "damped-pendulum"
description = "damped pendulum, delayed coupling with time-varying delay, measured eps"

[plant]
loops = 1
f = ["-a*sin(x1) - c*x1dot"]
g = ["0.5*tanh(x1_tau)"]
tau = ["0.2 + 0.1*sin(t)^2"]
d = ["0.1*sin(3*t)"]
x0 = [0.5, 0.0]

[plant.parameters]
a = 9.8
c = 0.2

[controller]
kind = "fvsafc"
eps_source = "measured"
centres = [-1.0, 0.0, 1.0]
reference = ["0.25*sin(t)"]

[[controller.loop]]
sigma1 = 0.06
sigma2 = 0.01
mu1 = 1.2
mu2 = 1.1
k1 = 230.0
k2 = 185.0
omega1 = 1.1
omega2 = 0.4
lambda1 = 0.01
lambda2 = 0.01

[simulation]
t_final = 1.0
seed = 1
"""


@pytest.fixture(scope="module")
def pendulum(tmp_path_factory):
    path = tmp_path_factory.mktemp("plant") / "pendulum.toml"
    path.write_text(PENDULUM, encoding="utf-8")
    return str(path)


def _passes(result: dict) -> None:
    assert result["passed"], result["reasons"]
    double = result["double"]
    loop = double["closed_loop"]
    assert loop["status"] == "ok" and loop["steps"] == result["steps"] > 0
    for run in (loop, double["shadow"]):
        for key in ("u", "s", "v_norm"):
            assert run["deviation"][key]["relative"] <= TOLERANCE
        # Real traces, not zeros (||v|| is 0 for a loop without a fuzzy part).
        assert run["deviation"]["u"]["scale"] > 0 and run["deviation"]["s"]["scale"] > 0
    # Under the simulator's own u the plant retraces the simulator's run exactly.
    assert double["shadow"]["deviation"]["x"]["max_abs"] == 0.0
    # A closed loop at round-off is on the simulator's trajectory: nothing is mirrored.
    assert double["mirror"] is None and result["float"]["mirror"] is None
    assert double["ns_per_step"] > 0 and result["float"]["ns_per_step"] > 0
    # Finite controls everywhere: no step is named, and no note says otherwise.
    for build in ("double", "float"):
        assert result[build]["first_nonfinite_u"] == {"closed_loop": None, "shadow": None}
    assert "not finite" not in result["note"]


def test_the_mirror_steps_the_simulators_controller_on_the_c_closed_loops_inputs(pendulum,
                                                                                tmp_path):
    # The measured eps reads the control held over the previous period: in a closed loop the
    # C's own u. Fed what the C read, the simulator's controller gives the C's traces.
    dep = deployment(pendulum)
    s = dep.simulation
    files = controller_library(dep.plant, dep.controllers, dt=s["dt"], title=dep.title)
    assert dep.controllers[0].eps_source == "measured"
    ctrl = CController(compile_shared(files, tmp_path), dep.plant.n_loops, dep.plant.n_states,
                       dep.weights.shape[2])
    run = run_closed_loop(dep.plant, dep.controllers, ctrl, dep.weights, t_final=1.0,
                          dt=s["dt"], substeps=s["substeps"], seed=s["seed"],
                          divergence_bound=s["divergence_bound"])
    ours = mirror(dep.controllers, dep.weights, run, dt=s["dt"])
    assert set(ours) == set(MIRRORED) and ours["u"].shape == (run["steps"], 1) == (1000, 1)
    for key in MIRRORED:
        scale = np.max(np.abs(ours[key]))
        assert scale > 0, key
        assert np.max(np.abs(ours[key] - run[key][:run["steps"]])) <= 1e-12 * scale, key


@pytest.mark.parametrize("target", ["example1", "example2"])
def test_check_passes_on_the_examples(target):
    _passes(check(deployment(target), t_final=1.0, repeats=1))


def test_check_passes_on_a_delay_free_plant_fed_the_current_state():
    # The header asks x_tau row i = x(t_k) of a loop with tau = 0; the check fed the C the
    # simulator's x(t_k - h) and could not see that the two differed (u by ~1e-4).
    plant_file = Path(__file__).parents[1] / "analysis" / "plants" / "delay_free.toml"
    _passes(check(deployment(str(plant_file)), t_final=1.0, repeats=1))


def test_check_passes_on_a_user_plant_with_measured_eps(pendulum):
    result = check(deployment(pendulum), repeats=1)
    _passes(result)
    assert result["t_final"] == 1.0


def test_check_says_where_the_float_build_of_a_singular_law_stops_being_finite(tmp_path):
    # The classic terminal surface makes (15)'s counterpart singular at e = 0 (|e|^(gamma-1),
    # gamma < 1): the double build follows the simulator, the float one meets the singular
    # point within 4 s of this run; the check still passes (it judges the double build) but
    # names the step.
    head, tail = PENDULUM.split("[[controller.loop]]")
    gains = {"beta": 2.0, "gamma": 0.6, "k1": 20.0, "k2": 10.0, "omega1": 1.2, "omega2": 0.5,
             "lambda1": 0.05, "lambda2": 0.05}
    text = (head.replace('kind = "fvsafc"', 'kind = "sliding"\nsurface = "terminal"')
            + "[[controller.loop]]\n" + "".join(f"{k} = {v!r}\n" for k, v in gains.items())
            + tail[tail.index("[simulation]"):]).replace("t_final = 1.0", "t_final = 4.0")
    path = tmp_path / "terminal.toml"
    path.write_text(text, encoding="utf-8")
    result = check(deployment(str(path)), repeats=1)
    assert result["passed"], result["reasons"]
    assert result["double"]["first_nonfinite_u"] == {"closed_loop": None, "shadow": None}
    k = result["float"]["first_nonfinite_u"]["shadow"]
    assert isinstance(k, int) and 0 < k < result["steps"]
    assert f"not finite from step {k} " in result["note"]
    assert result["float"]["shadow"]["deviation"]["u"]["relative"] == math.inf


@pytest.mark.parametrize("kind,gains", [
    ("gd-fuzzy", {"c": 10.0, "K": 100.0, "Phi": 0.2, "gamma": 300.0}),   # gradient law, sat
    ("linear-smc", {"c": 10.0, "K": 100.0, "Phi": 0.2}),                  # no fuzzy part
])
def test_check_passes_for_the_baselines(tmp_path, kind, gains):
    head, tail = PENDULUM.split("[[controller.loop]]")
    text = (head.replace('kind = "fvsafc"', f'kind = "{kind}"') + "[[controller.loop]]\n"
            + "".join(f"{k} = {v!r}\n" for k, v in gains.items())
            + tail[tail.index("[simulation]"):])
    path = tmp_path / f"{kind}.toml"
    path.write_text(text.replace("t_final = 1.0", "t_final = 0.5"), encoding="utf-8")
    dep = deployment(str(path))
    assert dep.controllers[0].surface == "linear"
    _passes(check(dep, repeats=1))


@pytest.mark.slow
def test_cli_check_example1_over_10_s_at_round_off(tmp_path, capsys):
    out = tmp_path / "lib"
    assert main(["export", "c", "example1", "--out", str(out), "--check", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert sorted(p.rsplit("/", 1)[-1] for p in res["files"]) == sorted([HEADER, SOURCE])
    c = res["check"]
    assert c["t_final"] == 10.0 and c["steps"] == 10_000
    assert c["double"]["closed_loop"]["deviation"]["u"]["relative"] <= 1e-9
    assert c["passed"]


def test_float_build_is_single_precision_and_close():
    """-DFVSAFC_FLOAT must change the arithmetic (a flag that did nothing would give the
    double's 1e-16) while the closed loop stays near the double one."""
    result = check(deployment("example2"), t_final=0.5, repeats=1)
    loop, shadow = result["float"]["closed_loop"], result["float"]["shadow"]
    assert loop["status"] == "ok"
    assert 1e-9 < loop["deviation"]["u"]["relative"] < 5e-2
    assert 1e-9 < loop["deviation"]["x"]["relative"] < 1e-2
    assert 1e-9 < shadow["deviation"]["u"]["relative"] < 1e-2


@pytest.mark.parametrize("single", [False, True], ids=["double", "float"])
def test_generated_files_compile_alone_without_warnings(tmp_path, pendulum, single):
    for target in ("example1", pendulum):
        dep = deployment(target)
        d = tmp_path / ("ex1" if target == "example1" else "user")
        d.mkdir()
        # A title that would close the header's comment early must not break the build.
        files = controller_library(dep.plant, dep.controllers, dt=1e-3, title="a */ b /* c")
        for name, text in files.items():
            (d / name).write_text(text)
        flags = [*CFLAGS, *(["-DFVSAFC_FLOAT"] if single else [])]
        proc = subprocess.run(f"{compiler()} {' '.join(flags)} -c {d}/*.c -o {d}/lib.o",
                              shell=True, capture_output=True, text=True, check=False)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_the_state_is_the_callers_alone(tmp_path):
    """No global state: two instances stepped alternately give each its own run."""
    dep = deployment("example1")
    so = compile_shared(controller_library(dep.plant, dep.controllers, dt=1e-3), tmp_path)
    n_rules = dep.weights.shape[2]
    a, b = (CController(so, 2, 4, n_rules) for _ in range(2))
    rng = np.random.default_rng(0)
    x = np.ascontiguousarray(rng.normal(size=(20, 4)))
    x_tau = np.ascontiguousarray(rng.normal(size=(20, 2, 4)))
    ref = np.ascontiguousarray(rng.normal(size=(20, 2, 3)))
    lumped = np.ascontiguousarray(rng.normal(size=(20, 2)))

    def steps(ctrl, k0, k1, u):
        for k in range(k0, k1):
            assert ctrl.step(x[k].ctypes.data, x_tau[k].ctypes.data, ref[k].ctypes.data,
                             lumped[k].ctypes.data, u[k].ctypes.data) == 0

    ua, ub, alone = (np.zeros((20, 2)) for _ in range(3))
    a.init(dep.weights, x[0])
    b.init(np.zeros_like(dep.weights), x[0])
    for k in range(20):
        steps(a, k, k + 1, ua)
        steps(b, k, k + 1, ub)
    c = CController(so, 2, 4, n_rules)
    c.init(dep.weights, x[0])
    steps(c, 0, 20, alone)
    np.testing.assert_array_equal(ua, alone)
    assert not np.array_equal(ua, ub)
    # NULL weights are zeros; a NULL x0 (it had crashed) starts the eps filter at 0.
    c.lib.fvsafc_init(c.state.ctypes.data, None, x[0].ctypes.data)
    assert not np.any(c.views["v"])
    c.lib.fvsafc_init(c.state.ctypes.data, dep.weights.ctypes.data, None)
    assert np.array_equal(c.views["v"], dep.weights) and not np.any(c.views["z"])


def _mutated_law(original, monkeypatch):
    """derive_control_law with the exponent 2 - mu2 of (15) changed to 2.02 - mu2."""
    def mutated(surface="fast_terminal", reaching="two_power"):
        deriv = original(surface, reaching)
        u = deriv.u.replace(lambda x: x.is_Pow and x.exp == 2 - symbolic.mu2,
                            lambda x: x.base ** (x.exp + sp.Rational(1, 50)))
        assert u != deriv.u
        return type(deriv)(deriv.surface, deriv.reaching, deriv.s, deriv.sdot,
                           deriv.input_gain, deriv.target, u, deriv.closed_loop, deriv.params)
    monkeypatch.setattr(symbolic, "derive_control_law", mutated)


def test_a_changed_exponent_in_the_derivation_fails_the_check(monkeypatch):
    dep = deployment("example1")
    law_functions_source()   # the simulator keeps the derivation it was built from
    before = controller_library(dep.plant, dep.controllers, dt=1e-3)
    _mutated_law(symbolic.derive_control_law, monkeypatch)
    files = controller_library(dep.plant, dep.controllers, dt=1e-3)
    assert files[SOURCE] != before[SOURCE]
    result = check(dep, files, t_final=0.5, repeats=1)
    assert not result["passed"]
    assert any(r.startswith("shadow: relative deviation of u") for r in result["reasons"])


def test_a_changed_adaptive_exponent_fails_the_check(monkeypatch):
    dep = deployment("example2")
    law_functions_source()
    rate = symbolic.adaptive_law_rate
    monkeypatch.setattr(symbolic, "adaptive_law_rate", lambda: rate().subs(
        symbolic.alpha1 / symbolic.alpha2, symbolic.alpha1 / symbolic.alpha2 + sp.Rational(1, 10)))
    result = check(dep, controller_library(dep.plant, dep.controllers, dt=1e-3), t_final=0.5,
                   repeats=1)
    assert not result["passed"]
    assert any("v_norm" in r for r in result["reasons"])


def test_cli_refuses_a_missing_file_in_one_line(tmp_path, capsys):
    assert main(["export", "c", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no such file" in err


def test_cli_refuses_a_horizon_off_the_grid(tmp_path, capsys):
    assert main(["export", "c", "example1", "--out", str(tmp_path / "o"), "--check",
                 "--t-final", "0.0005"]) == 2
    assert "--t-final" in capsys.readouterr().err


#: What the header gives the printed functions, in double precision.
_C_PRELUDE = "\n".join([
    "#include <float.h>", "#include <math.h>", "typedef double fvsafc_real;",
    "#define FVSAFC_REAL_MIN DBL_MIN", "#define fvsafc_pow pow", "#define fvsafc_fabs fabs",
    "#define fvsafc_sqrt sqrt"]) + "\n"


def _helpers_of(body):
    from fvsafc.codegen.c_printer import C_HELPERS

    return "".join(text for h, text in C_HELPERS.items() if f"{h}(" in body)


def _c_and_numba(tmp_path, name, inputs, expr):
    """The expression compiled through the C printer and through the numba printer."""
    import ctypes

    from fvsafc.codegen import loader, printer
    from fvsafc.codegen.c_printer import c_function_source

    body = c_function_source(name, inputs, [expr], static=False)
    so = compile_shared({f"{name}.c": _C_PRELUDE + _helpers_of(body) + body}, tmp_path / name,
                        name=name)
    cfun = getattr(ctypes.CDLL(str(so)), name)
    cfun.argtypes = [ctypes.c_double] * len(inputs)
    cfun.restype = ctypes.c_double
    mod = loader.load_module(f"ctest_{name}", printer.MODULE_HEADER + "\n\n" +
                             printer.function_source(name, [(x.name, x) for x in inputs], expr))
    return cfun, getattr(mod, name)


def test_printed_c_rounds_as_the_compiled_laws(tmp_path):
    """Every law of the simulator, printed as C, gives the numba-compiled law's bits."""
    from fvsafc.control.laws import PAIRS, law_arguments

    rng = np.random.default_rng(5)
    for surface, reaching in PAIRS:
        deriv = symbolic.derive_control_law(surface, reaching)
        args = law_arguments(surface, reaching)
        cfun, nfun = _c_and_numba(tmp_path, f"u_{surface}_{reaching}", args, deriv.u)
        for _ in range(200):
            point = [*rng.normal(scale=2.0, size=6), *rng.uniform(0.05, 3.0, len(args) - 6)]
            if surface == "fast_terminal":
                point[8:10] = [rng.uniform(1.5, 2.5), rng.uniform(1.05, 1.95)]   # mu1 > mu2
            assert cfun(*point) == nfun(*point), (surface, reaching, point)


def test_printed_c_steps_round_as_the_compiled_steps(tmp_path):
    """(s, u) in one pass, powers shared, printed as C: the compiled step's bits, on both
    routes of the shared powers (normal operands, and 0 or subnormal ones where pow serves)."""
    import ctypes

    from fvsafc.codegen.c_printer import c_function_source
    from fvsafc.control.laws import PAIRS, law_module

    rng = np.random.default_rng(8)
    special = [0.0, -0.0, 5e-324, -1e-310, 1e-300, 3e-160]
    mod = law_module()
    for surface, reaching in PAIRS:
        deriv = symbolic.derive_control_law(surface, reaching)
        name = f"step_{surface}_{reaching}"
        body = c_function_source(name, deriv.step_inputs, deriv.step_outputs(),
                                 out_names=("s", "u"), static=False)
        so = compile_shared({f"{name}.c": _C_PRELUDE + _helpers_of(body) + body},
                            tmp_path / name, name=name)
        cfun = getattr(ctypes.CDLL(str(so)), name)
        n_in = len(deriv.step_inputs)
        cfun.argtypes = [ctypes.c_double] * n_in + [ctypes.POINTER(ctypes.c_double)] * 2
        nfun = getattr(mod, name)
        for k in range(300):
            point = [*rng.normal(scale=2.0, size=5), *rng.uniform(0.05, 3.0, n_in - 5)]
            if surface == "fast_terminal":
                point[7:9] = [rng.uniform(1.5, 2.5), rng.uniform(1.05, 1.95)]   # mu1 > mu2
            if k % 3 == 0:
                point[k % 2] = special[(k // 3) % len(special)]
            s_c, u_c = ctypes.c_double(), ctypes.c_double()
            cfun(*point, ctypes.byref(s_c), ctypes.byref(u_c))
            s_n, u_n = nfun(*point)
            assert (s_c.value, u_c.value) == (s_n, u_n), (surface, reaching, point)


def test_printed_c_integer_powers_are_numbas(tmp_path):
    """x**n: numba multiplies by squaring for |n| <= 4 and calls pow beyond; so must the C."""
    x, y = sp.symbols("x y", real=True)
    expr = (x ** 2 + y * x ** 3 - x ** 4 / y + x ** -2 + x ** -3 + y ** 7 + x ** -5
            + sp.sqrt(y ** 2 + 1) + sp.Min(x, y) * sp.Max(x, 1) + sp.Rational(1, 3) * sp.sign(y))
    cfun, nfun = _c_and_numba(tmp_path, "powers", (x, y), expr)
    for a, b in np.random.default_rng(6).normal(scale=3.0, size=(500, 2)):
        assert cfun(a, b) == nfun(a, b), (a, b)


@pytest.mark.parametrize("argv,fragment", [
    (["export", "py", "example1", "--out", "{tmp}/o"], "invalid choice: 'py'"),
    (["export", "c", "example3", "--out", "{tmp}/o"], "neither an example"),
    (["export", "c", "example1", "--out", "{file}"], "is a file"),
    (["export", "c", "example1"], "--out"),
    # A check over the memory ceiling had written both files before it was refused.
    (["export", "c", "example1", "--out", "{tmp}/o", "--check", "--t-final", "1e6"],
     "check run needs"),
])
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, fragment):
    (tmp_path / "f.txt").write_text("x")
    argv = [a.format(tmp=tmp_path, file=tmp_path / "f.txt") for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err
    assert err.strip().count("\n") == 0 or err.startswith("usage")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


def test_c_law_agrees_with_the_casadi_export(tmp_path):
    """The two exports of (15), C and casadi, agree to rounding at random points."""
    from fvsafc.control.laws import casadi_law, law_arguments

    deriv = symbolic.derive_control_law("fast_terminal", "two_power")
    args = law_arguments("fast_terminal", "two_power")
    cfun, _ = _c_and_numba(tmp_path, "u_paper", args, deriv.u)
    fun = casadi_law("fast_terminal", "two_power")
    rng = np.random.default_rng(7)
    for _ in range(100):
        e, edot, fhat, ghat, xdd = rng.normal(size=5)
        gains = (0.5, 0.01, 1.2, 1.1, 170.0, 60.0, 1.1, 0.3)
        s = float(fun(e, edot, 0.0, fhat, ghat, xdd, *gains, 0.0)[0])
        point = (e, edot, s, fhat, ghat, xdd, *gains)
        u_casadi = float(fun(*point, 0.0)[1])
        assert cfun(*point) == pytest.approx(u_casadi, rel=1e-12, abs=1e-12)


def test_a_non_finite_input_changes_nothing_and_a_non_finite_control_keeps_the_weights(
        tmp_path):
    # One NaN input made every weight NaN (through the filter and the adaptive law): the
    # controller returned 1 on every later step. Now the step refuses the input (2) and the
    # next finite step is the one a controller that never saw it takes.
    dep = deployment("example1")
    so = compile_shared(controller_library(dep.plant, dep.controllers, dt=1e-3), tmp_path)
    n_rules = dep.weights.shape[2]
    rng = np.random.default_rng(1)
    x = np.ascontiguousarray(rng.normal(size=(3, 4)))
    x_tau = np.ascontiguousarray(rng.normal(size=(3, 2, 4)))
    ref = np.ascontiguousarray(rng.normal(size=(3, 2, 3)))
    lumped = np.ascontiguousarray(rng.normal(size=(3, 2)))
    hit, clean = CController(so, 2, 4, n_rules), CController(so, 2, 4, n_rules)
    for c in (hit, clean):
        c.init(dep.weights, x[0])
    u_hit, u_clean = np.zeros((3, 2)), np.zeros((3, 2))

    def step(c, k, u, xk=None, refk=None):
        xk = x[k] if xk is None else xk
        refk = ref[k] if refk is None else refk
        return c.step(xk.ctypes.data, x_tau[k].ctypes.data, refk.ctypes.data,
                      lumped[k].ctypes.data, u[k].ctypes.data)

    assert step(hit, 0, u_hit) == step(clean, 0, u_clean) == 0
    before = hit.state.copy()
    for bad in ("x", "ref"):
        poisoned = (x[1] if bad == "x" else ref[1]).copy()
        poisoned.flat[1] = np.nan
        assert step(hit, 1, u_hit, **({"xk": poisoned} if bad == "x" else
                                      {"refk": poisoned})) == 2
        np.testing.assert_array_equal(hit.state, before)
    for k in (1, 2):
        assert step(hit, k, u_hit) == step(clean, k, u_clean) == 0
    np.testing.assert_array_equal(u_hit, u_clean)
    np.testing.assert_array_equal(hit.state, clean.state)
    # A finite but huge state gives a non-finite control: 1, with the weights kept finite.
    huge = np.full(4, 1e300)
    assert step(hit, 2, u_hit, xk=huge) == 1
    assert np.all(np.isfinite(hit.views["v"]))


CPP_MAIN = r"""
#include <cstdio>
#include "fvsafc_controller.h"

int main() {
    static fvsafc_state st;
    fvsafc_real x[FVSAFC_N_STATES] = {0.5, 0.0, 0.2, 0.0};
    fvsafc_real x_tau[FVSAFC_N_LOOPS * FVSAFC_N_STATES] = {0};
    fvsafc_real ref[FVSAFC_N_LOOPS * 3] = {0};
    fvsafc_real lumped[FVSAFC_N_LOOPS] = {0};
    fvsafc_real u[FVSAFC_N_LOOPS];
    fvsafc_init(&st, nullptr, x);
    const int r = fvsafc_step(&st, x, x_tau, ref, lumped, u);
    std::printf("%d %.17g %.17g %a\n", r, (double)u[0], (double)u[1], (double)FVSAFC_DT);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("c++") is None, reason="no C++ compiler (.ci/run installs g++)")
def test_a_cpp_program_links_the_controller_through_its_header(tmp_path):
    # The header had no extern "C" block: a C++ caller's names were mangled and did not link.
    dep = deployment("example1")
    for name, text in controller_library(dep.plant, dep.controllers, dt=1e-3).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "main.cpp").write_text(CPP_MAIN)
    cmds = [f"{compiler()} -std=c99 -O2 -c {tmp_path / SOURCE} -o {tmp_path / 'c.o'}",
            # FVSAFC_DT used: it was a hexadecimal literal, not C++ before C++17.
            f"c++ -std=c++11 -pedantic -Wall -Wextra -Werror -I{tmp_path} "
            f"{tmp_path / 'main.cpp'} "
            f"{tmp_path / 'c.o'} -lm -o {tmp_path / 'main'}"]
    for cmd in cmds:
        proc = subprocess.run(cmd, shell=True, capture_output=True, text=True, check=False)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    out = subprocess.run([str(tmp_path / "main")], capture_output=True, text=True, check=True)
    code, *u, dt = out.stdout.split()
    assert code == "0" and all(math.isfinite(float(v)) for v in u)
    assert float.fromhex(dt) == 1e-3   # the decimal literal is the period to the bit


@pytest.mark.parametrize("flag", ["-ffast-math", "-ffinite-math-only"])
def test_a_fast_math_build_is_refused_by_the_compiler(tmp_path, flag):
    # -ffast-math folds the finiteness tests away: one NaN input made every weight NaN, rc 0.
    dep = deployment("example1")
    for name, text in controller_library(dep.plant, dep.controllers, dt=1e-3).items():
        (tmp_path / name).write_text(text)
    cmd = [compiler(), "-std=c99", flag, "-c", str(tmp_path / SOURCE), "-o", str(tmp_path / "c.o")]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode != 0 and "must not be built with -ffast-math" in proc.stderr


def test_the_float_build_computes_in_float():
    # Bare double constants (2.0 - mu2, a filter time) made the float build compute in double;
    # every number of the printed C is in the working precision, which -Wdouble-promotion
    # in CFLAGS enforces on every build.
    assert "-Wdouble-promotion" in CFLAGS
    dep = deployment("example1")
    src = controller_library(dep.plant, dep.controllers, dt=1e-3)[SOURCE]
    assert "(fvsafc_real)2.0 - mu2" in src and "mu1 - (fvsafc_real)1.0" in src


@pytest.mark.parametrize("cc, fragment", [
    ("/nonexistent/cc", "CC='/nonexistent/cc' does not start with a program found on the PATH"),
    ("'gcc", "CC=\"'gcc\" does not start with a program"),
    (None, "no C compiler (cc) on the PATH")])
def test_a_missing_compiler_is_named_as_the_user_set_it(tmp_path, capsys, monkeypatch, cc,
                                                        fragment):
    # CC=/nonexistent said "no C compiler (cc) on the PATH", which is not what was wrong.
    if cc is None:
        monkeypatch.delenv("CC", raising=False)
        monkeypatch.setenv("PATH", str(tmp_path))
    else:
        monkeypatch.setenv("CC", cc)
    assert main(["export", "c", "example1", "--out", str(tmp_path / "o"), "--check"]) == 2
    assert fragment in capsys.readouterr().err


def test_a_write_that_cannot_be_made_names_the_destination(tmp_path):
    from fvsafc.common.files import write_text_atomic

    target = tmp_path / "no" / "x.csv"
    with pytest.raises(FileNotFoundError, match=f"No such file or directory: '{target}'") as info:
        write_text_atomic(target, "x")
    # A filename lets the command line report it in one line (without it: a traceback).
    assert info.value.filename == str(target)


@pytest.mark.skipif(platform.machine() != "x86_64", reason="checks x86-64 FMA instructions")
def test_gcc_outside_iso_mode_does_not_fuse_multiply_adds(tmp_path):
    # gnu17 with -mfma contracted a*b + c into one rounding: s moved by 1e-16 from the
    # simulator's, whose compiled laws round twice.
    dep = deployment("example1")
    for name, text in controller_library(dep.plant, dep.controllers, dt=1e-3).items():
        (tmp_path / name).write_text(text)
    probe = subprocess.run([compiler(), "--version"], capture_output=True, text=True)
    if "Free Software Foundation" not in probe.stdout:
        pytest.skip("cc is not GCC")
    cmd = [compiler(), "-std=gnu17", "-O2", "-mfma", "-S", "-o", "-", str(tmp_path / SOURCE)]
    asm = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert "vfmadd" in subprocess.run(
        [compiler(), "-std=gnu17", "-O2", "-mfma", "-S", "-o", "-", "-x", "c", "-"],
        input="double f(double a, double b, double c) { return a * b + c; }\n",
        capture_output=True, text=True, check=True).stdout   # the probe can see a fusion
    assert "vfmadd" not in asm and "vfmsub" not in asm and "vfnmadd" not in asm


@pytest.mark.parametrize("make", [
    lambda r: controller.linear_smc(5.0, 50.0, r, Phi=0.1),
    lambda r: controller.gd_fuzzy(5.0, 50.0, 0.1, r, Phi=0.1,
                                  basis=FuzzyBasis.uniform(4), n_states=4),
], ids=["linear-smc", "gd-fuzzy"])
def test_a_loop_whose_law_never_reads_eps_does_not_need_lumped(tmp_path, make):
    # linear-smc and gd-fuzzy with the oracle eps asked for lumped (FVSAFC_NEEDS_LUMPED 1):
    # NULL crashed and a NaN lumped stopped the step (rc 2), though u and the weights never
    # read eps. They now step the same without it; eps is reported NaN.
    plant = examples.example1()
    ctrls = [make(r) for r in examples.example1_references()]
    files = controller_library(plant, ctrls, dt=1e-3)
    assert "#define FVSAFC_NEEDS_LUMPED 0" in files[HEADER]
    so = compile_shared(files, tmp_path)
    n_rules = ctrls[0].basis_f.n_rules if ctrls[0].uses_fuzzy else 1
    rng = np.random.default_rng(2)
    x = np.ascontiguousarray(rng.normal(size=(30, 4)))
    x_tau = np.ascontiguousarray(rng.normal(size=(30, 2, 4)))
    ref = np.ascontiguousarray(rng.normal(size=(30, 2, 3)))
    lumped = np.ascontiguousarray(rng.normal(size=(30, 2)))
    v0 = rng.uniform(0.0, 1.0, (2, 2, n_rules))
    runs = []
    for given in (True, False):
        c = CController(so, 2, 4, n_rules)
        c.init(v0, x[0])
        u = np.zeros((30, 2))
        eps = []
        for k in range(30):
            assert c.step(x[k].ctypes.data, x_tau[k].ctypes.data, ref[k].ctypes.data,
                          lumped[k].ctypes.data if given else None, u[k].ctypes.data) == 0
            eps.append(np.array(c.views["eps"]))
        runs.append((u, np.array(c.views["v"]), np.array(eps)))
    (u1, v1, eps1), (u2, v2, eps2) = runs
    np.testing.assert_array_equal(u1, u2)
    np.testing.assert_array_equal(v1, v2)
    assert np.all(np.isfinite(eps1)) and np.all(np.isnan(eps2))


def test_cc_may_be_a_command_with_arguments(tmp_path, monkeypatch):
    # CC='ccache gcc' (or 'gcc -m64') was refused as "not a program found on the PATH".
    monkeypatch.setenv("CC", f"env FVSAFC_PROBE=1 {compiler()}")
    dep = deployment("example1")
    so = compile_shared(controller_library(dep.plant, dep.controllers, dt=1e-3), tmp_path)
    assert so.exists() and CController(so, 2, 4, dep.weights.shape[2]).n_rules == 81
