"""Bad arguments and bad files: every command answers with one line and exit status 2, fast.

Each row of :data:`BAD` is one bad invocation and a fragment its message must contain (the
option or the value). The placeholders ``{tmp}`` (an empty folder), ``{txt}`` (a text file that
is not TOML), ``{bin}`` (a binary file), ``{dir}`` (a folder named ``dir.toml``), ``{exp}`` (a
valid experiment without ``[falsify]``) and ``{fexp}`` (a valid experiment with one) are filled
in per test. Valid parts of a row are kept small (``--limit 1``, tiny horizons) so that a row
whose check regresses costs little before it fails the time limit.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fvsafc import __version__
from fvsafc.cli import main

#: Seconds one refused invocation may take in-process (no tuning, compiling or simulating).
MAX_SECONDS = 2.0

EXPERIMENT = """\
[experiment]
name = "tiny"

[plant]
example = "example1"

[simulation]
t_final = 0.01

[sweep]
seeds = 2
"""

FALSIFY = EXPERIMENT + """
[falsify]
maxiter = 1
popsize = 1
t_final = 0.01

[falsify.bounds]
"plant.x1" = [-0.1, 0.1]
"""

SMALL_SIM = ["--t-final", "0.01"]
SMALL_BENCH = ["--batch", "1", "--repeat", "1", "--no-fresh", "--no-bounds", "--t-final", "0.01",
               "--pc-horizon", "0.01"]
SMALL_FALSIFY = ["--maxiter", "1", "--popsize", "1"]
SMALL_COMPARE = ["--seeds", "1", "--controller", "fvsafc", "--t-final", "0.01",
                 "--tuning-t-final", "0.01"]
EX1_C1 = ["--k1", "170", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3"]

#: (argv, fragment of the message): one bad input per row.
BAD = [
    # the command itself
    (["bogus"], "'bogus'"),
    (["--bogus"], "--bogus"),
    # --format without --plot: no figure would be written, silently
    (["simulate", "example1", "--t-final", "0.01", "--format", "svg"], "--format svg"),
    (["bound", "example1", "--format", "pdf"], "--plot DIR"),
    (["compare", "example1", "--format", "svg"], "--format svg"),
    # bench: counts, horizons
    (["bench", *SMALL_BENCH, "--batch", "0"], "--batch"),
    (["bench", *SMALL_BENCH, "--repeat", "-3"], "--repeat"),
    (["bench", *SMALL_BENCH, "--batch", "ten"], "'ten'"),
    (["bench", *SMALL_BENCH, "--t-final", "-1"], "--t-final"),
    (["bench", *SMALL_BENCH, "--t-final", "nan"], "'nan'"),
    (["bench", *SMALL_BENCH, "--t-final", "0.0005"], "--t-final 0.0005"),
    (["bench", *SMALL_BENCH, "--pc-horizon", "inf"], "--pc-horizon"),
    # One period gave python-control a single time point: IndexError inside it.
    (["bench", *SMALL_BENCH, "--pc-horizon", "0.001"], "must be at least two control periods"),
    (["bench", *SMALL_BENCH, "--sweep", "-1"], "--sweep"),
    (["bench", *SMALL_BENCH, "--strict", "--repeat"], "--repeat"),
    # bound: numbers (the theory's checks), the plot file
    (["bound", "--k1", "x", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3", "--s0", "1"],
     "--k1"),
    (["bound", "--k1", "0", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3", "--s0", "1"],
     "k1 must be > 0, got 0"),
    (["bound", *EX1_C1, "--s0", "nan"], "s0 must be finite, got nan"),
    (["bound", "--k1", "inf", "--k2", "60", "--omega1", "1.1", "--omega2", "0.3", "--s0", "1"],
     "k1 must be finite"),
    (["bound", *EX1_C1], "--s0"),
    (["bound", *EX1_C1, "--s0", "1", "--plot", "{txt}"], "is a file, not a folder"),
    (["bound", "example1", "--s0", "1"], "cannot be combined with EXAMPLE|FILE"),
    (["bound", "nonexistent.toml"], "no such file"),
    (["bound", *EX1_C1, "--s0", "1", "--plot", ""], "argument --plot: must be a path, got ''"),
    # cache: actions
    (["cache"], "ACTION"),
    (["cache", "frob"], "'frob'"),
    (["cache", "info", "--bogus"], "--bogus"),
    (["cache", "info", "--bogus"], "fvsafc cache: error: unrecognized arguments: --bogus"),
    # compare: counts, horizons, variants, the plot folder
    (["compare", "example2", *SMALL_COMPARE, "--seeds", "0"], "--seeds"),
    # A seed past 2^63 - 1 was taken and refused by the run without naming the option.
    (["compare", "example2", *SMALL_COMPARE, "--seed", str(2 ** 63)],
     f"argument --seed: must be an integer in [0, {2 ** 63 - 1}], got '{2 ** 63}'"),
    (["simulate", "example1", "--t-final", "0.01", "--seed", str(2 ** 63)],
     f"argument --seed: must be an integer in [0, {2 ** 63 - 1}], got '{2 ** 63}'"),
    (["compare", "example2", *SMALL_COMPARE, "--seeds", "-2"], "'-2'"),
    (["compare", "example2", *SMALL_COMPARE, "--seeds", "2.5"], "'2.5'"),
    (["compare", "example2", *SMALL_COMPARE, "--t-final", "-1"], "--t-final"),
    (["compare", "example2", *SMALL_COMPARE, "--t-final", "nan"], "'nan'"),
    (["compare", "example2", *SMALL_COMPARE, "--tuning-t-final", "0"], "--tuning-t-final"),
    (["compare", "example2", *SMALL_COMPARE, "--t-final", "0.0005"], "--t-final 0.0005"),
    (["compare", "example2", *SMALL_COMPARE, "--variant", "varying"], "--variant 'varying'"),
    (["compare", "example3"], "'example3'"),
    (["compare", "example2", *SMALL_COMPARE, "--plot", "{txt}/figures"], "--plot"),
    (["compare", "example2", *SMALL_COMPARE, "--plot", " "], "--plot: must be a path, got ' '"),
    # falsify: the file, counts, the seed, the replay file
    (["falsify", "{tmp}/missing.toml", *SMALL_FALSIFY], "no such file"),
    (["falsify", "{dir}", *SMALL_FALSIFY], "is a directory"),
    (["falsify", "{txt}", *SMALL_FALSIFY], "not valid TOML"),
    (["falsify", "{bin}", *SMALL_FALSIFY], "not a text file"),
    (["falsify", "{exp}", *SMALL_FALSIFY], "no [falsify] table"),
    (["falsify", "{fexp}", *SMALL_FALSIFY, "--seed", "-1"], "--seed"),
    (["falsify", "{fexp}", *SMALL_FALSIFY, "--seed", str(2 ** 32)], str(2 ** 32)),
    (["falsify", "{fexp}", "--maxiter", "0"], "--maxiter"),
    (["falsify", "{fexp}", "--popsize", "-1"], "--popsize"),
    (["falsify", "{fexp}", "--maxiter", "nan"], "'nan'"),
    # A file's missing folder is not made (a mistyped path), and the message says so.
    (["falsify", "{fexp}", *SMALL_FALSIFY, "--save", "{tmp}/missing/worst.toml"],
     "does not exist (a file's folder is not created, so that a mistyped path is not made: "
     "create it first)"),
    (["falsify", "{fexp}", *SMALL_FALSIFY, "--save", "{dir}"], "is a directory"),
    # An empty --save read as not given: the worst case was written to the file's default.
    (["falsify", "{fexp}", *SMALL_FALSIFY, "--save", ""], "--save: must be a path, got ''"),
    # prove: names
    (["prove", "nosuch"], "nosuch"),
    (["prove", "lemma1", "nosuch"], "nosuch"),
    (["prove", "--bogus"], "--bogus"),
    # report: counts, the output folder
    (["report", "--quick", "--seeds", "0"], "--seeds"),
    (["report", "--quick", "--seeds", "x"], "'x'"),
    (["report", "--quick", "--out", "{txt}"], "--out"),
    (["report", "--quick", "--out", "{txt}/sub"], "is a file"),
    # An empty --out read as not given: the whole report was written into reports/.
    (["report", "--quick", "--out", ""], "argument --out: must be a path, got ''"),
    # simulate: example or file, numbers, the plot folder
    (["simulate", "{tmp}/missing.toml"], "no such file"),
    (["simulate", "{dir}"], "is a directory"),
    (["simulate", "{txt}"], "not valid TOML"),
    (["simulate", "{bin}"], "not a text file"),
    (["simulate", "example3"], "'example3'"),
    (["simulate", "example1", *SMALL_SIM, "--seed", "-1"], "--seed"),
    (["simulate", "example1", *SMALL_SIM, "--seed", "1.5"], "'1.5'"),
    (["simulate", "example1", "--t-final", "nan"], "--t-final"),
    (["simulate", "example1", "--t-final", "-1"], "'-1'"),
    (["simulate", "example1", *SMALL_SIM, "--dt", "0"], "--dt"),
    (["simulate", "example1", *SMALL_SIM, "--substeps", "0"], "--substeps"),
    (["simulate", "example1", "--t-final", "0.0005"], "--t-final 0.0005"),
    (["simulate", "example1", *SMALL_SIM, "--spring-k", "3"], "--spring-k"),
    (["simulate", "example2", *SMALL_SIM, "--spring-k", "nan"], "--spring-k"),
    (["simulate", "example2", *SMALL_SIM, "--variant", "varying"], "--variant 'varying'"),
    (["simulate", "example1", "--controller", "linear-smc", "--t-final", "0"], "--t-final"),
    (["simulate", "example1", *SMALL_SIM, "--plot", "{txt}"], "--plot"),
    (["simulate", "example1", *SMALL_SIM, "--save", ""], "--save: must be a path, got ''"),
    (["simulate", "example1", *SMALL_SIM, "--harness"], "--harness writes the C library's inputs"),
    (["simulate", "example1", *SMALL_SIM, "--plot", ""], "--plot: must be a path, got ''"),
    # An option of another command is named under this one's name, not as "fvsafc: error".
    (["simulate", "example1", *SMALL_SIM, "--seeds", "2"],
     "fvsafc simulate: error: unrecognized arguments: --seeds 2"),
    # show: the file it writes
    (["show", "example1", "--save", ""], "--save: must be a path, got ''"),
    (["show", "example1", "--force"], "--force overwrites the file of --save; add --save FILE"),
    # A template that may hold the user's edits is not written over (--force does).
    (["show", "example1", "--save", "{txt}"], "the file exists (it may hold your edits); give "
     "another name, or add --force to overwrite it"),
    # sweep: the file, counts, the store, the summary folder, the scheduler
    (["sweep", "{tmp}/missing.toml"], "no such file"),
    (["sweep", "{dir}"], "is a directory"),
    (["sweep", "{txt}"], "not valid TOML"),
    (["sweep", "{exp}", "--workers", "0"], "--workers"),
    (["sweep", "{exp}", "--limit", "-1"], "--limit"),
    (["sweep", "{exp}", "--limit", "nan"], "'nan'"),
    (["sweep", "{exp}", "--limit", "1", "--store", "{tmp}/missing/x.sqlite"], "does not exist"),
    (["sweep", "{exp}", "--limit", "1", "--store", "{dir}"], "is a directory"),
    (["sweep", "{exp}", "--limit", "1", "--summary", "{txt}"], "--summary"),
    (["sweep", "{exp}", "--limit", "1", "--store", ""], "--store: must be a path, got ''"),
    (["sweep", "{exp}", "--limit", "1", "--summary", ""], "--summary: must be a path, got ''"),
    (["sweep", "{exp}", "--limit", "1", "--export", ""], "--export: must be a path, got ''"),
    # The table was written over the store it was read from: every stored case was lost.
    (["sweep", "{exp}", "--limit", "1", "--store", "{tmp}/s.csv", "--export", "{tmp}/s.csv"],
     "--export '{tmp}/s.csv': is the result store, which the table would replace"),
    (["sweep", "{exp}", "--limit", "1", "--scheduler", "tcp://127.0.0.1:1"], "127.0.0.1:1"),
    (["sweep", "{exp}", "--limit", "1", "--scheduler", "tcp://127.0.0.1:port"], "--scheduler"),
    # verify: claims, profile, the output folder
    (["verify", "-q", "--only", "nosuch"], "nosuch"),
    # An empty --only ran (and wrote) the whole ledger, as if --only had been left out.
    (["verify", "-q", "--only", ""], "--only: no claim id in ''"),
    (["verify", "-q", "--only", " , "], "--only: no claim id in ' , '"),
    (["verify", "-q", "--profile", "bogus"], "'bogus'"),
    (["verify", "-q", "--only", "lemma2", "--out", "{txt}"], "--out"),
    (["verify", "-q", "--only", "lemma2", "--out", "{txt}/sub"], "is a file"),
    (["verify", "-q", "--only", "lemma2", "--out", ""], "--out: must be a path, got ''"),
    (["verify", "-q", "--seeds=2"], "fvsafc verify: error: unrecognized arguments: --seeds=2"),
]

COMMANDS = ("bench", "bound", "cache", "compare", "falsify", "prove", "report", "simulate",
            "sweep", "verify")


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("cli-errors")
    (root / "empty").mkdir()
    (root / "notes.toml").write_text("this is not [TOML\n")
    (root / "blob.toml").write_bytes(b"\xff\xfe\x00\x89PNG")
    (root / "dir.toml").mkdir()
    (root / "tiny.toml").write_text(EXPERIMENT)
    (root / "tiny_falsify.toml").write_text(FALSIFY)
    return {"tmp": str(root / "empty"), "txt": str(root / "notes.toml"),
            "bin": str(root / "blob.toml"), "dir": str(root / "dir.toml"),
            "exp": str(root / "tiny.toml"), "fexp": str(root / "tiny_falsify.toml")}


@pytest.fixture(scope="module", autouse=True)
def warm_imports():
    """Import what the commands import, once: the time limit is for the checks, not imports."""
    import fvsafc.audit.ledger  # noqa: F401
    import fvsafc.experiments.falsify  # noqa: F401
    import fvsafc.experiments.sweep  # noqa: F401
    import fvsafc.simulation.setup  # noqa: F401
    import fvsafc.studies.compare  # noqa: F401
    from fvsafc.cli import build_parser

    build_parser()


def call(argv: list[str]) -> int:
    """``fvsafc.cli.main(argv)`` -> exit status, whether returned or raised."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1


def test_every_command_has_bad_inputs_in_the_table():
    counts = {name: sum(1 for argv, _ in BAD if argv[0] == name) for name in COMMANDS}
    assert all(n >= 3 for n in counts.values()), counts


@pytest.mark.parametrize("argv,fragment", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2_and_fast(argv, fragment, files, capsys):
    argv = [a.format(**files) for a in argv]
    start = time.perf_counter()
    code = call(argv)
    seconds = time.perf_counter() - start
    out, err = capsys.readouterr()
    assert code == 2, (code, err)
    assert "Traceback" not in out + err
    assert err.startswith("fvsafc") and err.endswith("\n") and err.count("\n") == 1, err
    assert fragment.format(**files) in err, err
    assert seconds < MAX_SECONDS, f"{seconds:.1f} s: {err}"


def test_nothing_is_written_by_a_refused_invocation(files):
    assert sorted(p.name for p in Path(files["tmp"]).iterdir()) == []
    assert sorted(p.name for p in Path(files["dir"]).iterdir()) == []
    assert not list(Path(files["exp"]).parent.glob("*.sqlite"))


def test_version(capsys):
    assert call(["--version"]) == 0
    assert capsys.readouterr().out == f"fvsafc {__version__}\n"
    assert __version__ == "0.1.0"


# ----------------------------------------------------------------------------- the safety net
def _patch_run(monkeypatch, exc: BaseException):
    from fvsafc.cli import cache

    def run(args):
        raise exc

    monkeypatch.setattr(cache, "run", run)


def test_a_parameter_error_escaping_a_command_is_one_line(monkeypatch, capsys):
    from fvsafc.common.errors import ParameterError

    _patch_run(monkeypatch, ParameterError("mu2 must lie in (1, 2), got 2.3"))
    assert call(["cache", "info"]) == 2
    assert capsys.readouterr().err == "fvsafc cache: mu2 must lie in (1, 2), got 2.3\n"


def test_an_os_error_on_a_path_is_one_line(monkeypatch, capsys):
    _patch_run(monkeypatch, PermissionError(13, "Permission denied", "/some/file"))
    assert call(["cache", "info"]) == 2
    err = capsys.readouterr().err
    assert err == "fvsafc cache: error: cannot access '/some/file': Permission denied\n"


@pytest.mark.parametrize(("option", "path"), [("--save", "/proc/x.csv"),
                                              ("--plot", "/proc/figures")])
def test_a_folder_that_takes_no_file_is_refused_before_the_run(capsys, monkeypatch, option,
                                                               path):
    # /proc passes the permission bits for root (as every folder does: here for any user),
    # yet takes no new file: the write failed only after the run ("cannot access
    # '/proc/x.csv': No such file or directory").
    monkeypatch.setattr("fvsafc.cli._args.os.access", lambda *args, **kwargs: True)
    start = time.perf_counter()
    assert call(["simulate", "example1", "--t-final", "0.01", option, path]) == 2
    assert time.perf_counter() - start < MAX_SECONDS
    assert capsys.readouterr().err == (
        f"fvsafc simulate: error: {option} '{path}': folder '/proc' takes no new file (creating "
        "one there failed: No such file or directory)\n")


def test_a_write_that_fails_after_the_work_is_one_line(capsys, monkeypatch, tmp_path):
    # A write that fails after the checks (a full disk, a folder removed meanwhile) names the
    # option whose value the path is. It was a traceback (sweep --export, falsify --save,
    # simulate --save).
    from fvsafc.cli import simulate

    def full(res, path, harness):
        raise OSError(28, "No space left on device", path)

    monkeypatch.setattr(simulate, "_save", full)
    path = str(tmp_path / "x.csv")
    assert call(["simulate", "example1", "--t-final", "0.01", "--save", path]) == 2
    err = capsys.readouterr().err
    assert err == (f"fvsafc simulate: error: cannot access --save '{path}': No space left on "
                   "device\n")


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    _patch_run(monkeypatch, KeyboardInterrupt())
    assert call(["cache", "info"]) == 130
    assert capsys.readouterr().err == "fvsafc cache: interrupted\n"


@pytest.mark.parametrize("exc", [RuntimeError("a bug"), OSError("no path: a bug")])
def test_other_exceptions_keep_their_traceback(monkeypatch, exc):
    _patch_run(monkeypatch, exc)
    with pytest.raises(type(exc)):
        main(["cache", "info"])


@pytest.mark.parametrize("module", ["fvsafc", "fvsafc.cli"])
def test_no_traceback_from_a_fresh_process(tmp_path, module):
    proc = subprocess.run([sys.executable, "-m", module, "simulate", "nonexistent.toml"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr == "fvsafc simulate: error: EXAMPLE|FILE 'nonexistent.toml': no such file\n"
    assert proc.stdout == ""


# ----------------------------------------------------------------------------- sweep --scheduler
def test_a_silent_listener_is_not_a_scheduler_and_fails_fast(files, monkeypatch, capsys):
    import socket

    from fvsafc.cli import sweep

    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT_S", 0.5)
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        start = time.perf_counter()
        assert call(["sweep", files["exp"], "--limit", "1", "--scheduler", address]) == 2
        assert time.perf_counter() - start < MAX_SECONDS
    err = capsys.readouterr().err
    assert err == f"fvsafc sweep: error: --scheduler {address!r}: no dask scheduler answered " \
                  "within 0.5 s\n"


def test_a_loopback_scheduler_still_runs_the_sweep(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    path = tmp_path / "tiny.toml"
    path.write_text(EXPERIMENT)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert call(["sweep", str(path), "--scheduler", cluster.scheduler_address,
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cases_done"] == out["cases_total"] == 2
    assert out["executor"] == f"dask {cluster.scheduler_address}"


def test_a_cache_dir_that_is_a_file_is_one_line(files, monkeypatch, capsys):
    monkeypatch.setenv("FVSAFC_CACHE_DIR", files["txt"])
    assert call(["cache", "info"]) == 2
    assert capsys.readouterr().err == (f"fvsafc cache: error: FVSAFC_CACHE_DIR {files['txt']!r}: "
                                       "is a file, not a folder\n")


def test_a_summary_of_a_sweep_that_ran_no_case_says_so_and_succeeds(tmp_path, capsys):
    root = Path(__file__).resolve().parents[1]
    path = tmp_path / "tiny.toml"
    path.write_text((root / "analysis" / "sweeps" / "example1_seeds.toml").read_text())
    code = main(["sweep", str(path), "--limit", "0", "--store", str(tmp_path / "s.sqlite"),
                     "--summary", str(tmp_path / "summary")])
    out = capsys.readouterr().out
    assert code == 0
    assert "summary: none written" in out and "no cases" in out
    # The count line says what --limit 0 did and what the store holds, not "0/0 cases".
    assert (f"example1_seeds: --limit 0, nothing run; {tmp_path / 's.sqlite'} holds no case of "
            "the file's 10000 cases\n") in out
    # Nothing run, nothing made: no empty store left behind.
    assert not (tmp_path / "s.sqlite").exists()
    assert main(["sweep", str(path), "--limit", "3", "--store", str(tmp_path / "s.sqlite")]) == 0
    assert "3/3 cases (the first 3 of the file's 10000, --limit)" in capsys.readouterr().out
    assert main(["sweep", str(path), "--limit", "0", "--store", str(tmp_path / "s.sqlite")]) == 0
    assert (f"--limit 0, nothing run; {tmp_path / 's.sqlite'} holds 3 ok of the file's 10000 "
            "cases") in capsys.readouterr().out


def test_small_cli_slips_are_refused_or_done_once(tmp_path, capsys, monkeypatch):
    # --out "" wrote into the current folder, --t-final without --check was ignored, and a
    # proof named twice ran twice.
    from fvsafc.cli import main

    assert call(["export", "c", "example1", "--out", ""]) == 2
    assert "argument --out: must be a path, got ''" in capsys.readouterr().err
    assert main(["export", "c", "example1", "--out", str(tmp_path / "c"), "--t-final", "1"]) == 2
    assert "--t-final sets the horizon of --check only" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    import fvsafc.cli.prove as prove_cli
    from fvsafc.audit import proof_runner

    seen = []
    monkeypatch.setattr(prove_cli, "run_proofs",
                        lambda names: seen.append(names) or proof_runner.run_proofs(names))
    name = proof_runner.proof_names()[0]
    main(["prove", name, name, "--json"])
    capsys.readouterr()
    assert seen == [[name]]


def test_controllers_that_are_not_a_list_of_loop_controllers_are_named():
    import sympy as sp

    from fvsafc.common.errors import ParameterError
    from fvsafc.examples.paper import get_example
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = get_example("example1")
    for bad in (ctrls[0], None, ["fvsafc", "fvsafc"], sp.Integer(2)):
        with pytest.raises(ParameterError, match="controllers must be a list of one "
                                                 "LoopController per loop"):
            simulate(plant, bad, 0.1)


def test_an_overflowing_s0_and_a_reference_that_is_not_finite_are_named(capsys):
    # They said "V0 must be finite, got inf" (a value the user never gave) and "a reference
    # or its derivatives is not finite on the time grid" (which loop, which derivative, when?).
    from dataclasses import replace

    import sympy as sp

    from fvsafc.cli import main
    from fvsafc.common.errors import ParameterError
    from fvsafc.examples.paper import get_example
    from fvsafc.model.plant import t
    from fvsafc.simulation.setup import reference_table

    assert main(["bound", "--k1", "1", "--k2", "1", "--omega1", "1.1", "--omega2", "0.5",
                 "--s0", "1e300"]) == 2
    assert "s0 must satisfy s0^2/2 < 1.8e308 (V0 finite), got 1e+300" in capsys.readouterr().err
    _, ctrls = get_example("example1")
    bad = [ctrls[0], replace(ctrls[1], reference=1 / (t - sp.Rational(1, 100)))]
    with pytest.raises(ParameterError, match=r"the reference of loop 2 \(1/\(t - 1/100\)\): xd "
                                             r"is not finite at t = 0.01 s"):
        reference_table(bad, 100, 1e-3)


@pytest.mark.parametrize(("argv", "head"), [
    (["example1", "--dt", "0.003"], "--t-final 10 with --dt 0.003"),
    (["example1", "--t-final", "0.0105"], "--t-final 0.0105"),
])
def test_a_horizon_off_the_control_grid_names_the_options_given(capsys, argv, head):
    # With --dt alone, the message named only the horizon the user had not touched.
    assert call(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fvsafc simulate: error: {head}: t_final must be a whole number of "
                          "control periods dt = ")


def test_prove_verbose_with_json_is_refused_before_any_proof(monkeypatch, capsys):
    # --json prints the certificates in full: --verbose was ignored without a word.
    import fvsafc.cli.prove as prove_cli

    monkeypatch.setattr(prove_cli, "run_proofs",
                        lambda names: pytest.fail("a proof ran"))
    assert main(["prove", "lemma1", "--json", "--verbose"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--verbose" in err and "--json" in err, err
