"""The shared law module: compiled once for every plant, loaded from the cache by a fresh process
without deriving the laws again; indexed modules and source digests in the cache."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

from fvsafc.codegen import loader
from fvsafc.control.laws import law_module
from fvsafc.examples import paper as examples
from fvsafc.simulation.compiled import module_source, plant_module

ROOT = Path(__file__).resolve().parents[1]

# A sweep case in a fresh process whose derivation refuses to run: everything it needs (the
# laws, the plant's loop, the s(0) column) must come from the cache.
NO_DERIVATION = """
import fvsafc.derive.symbolic as symbolic

def refuse(*args, **kwargs):
    raise AssertionError("the laws were derived again")

symbolic.derive_control_law = refuse
symbolic.adaptive_law_rate = refuse
from fvsafc.experiments.experiment import load_experiment
from fvsafc.experiments.sweep import run_cases

exp = load_experiment({file!r})
c = next(exp.cases(1))
row = run_cases(exp.source, exp.file, [(c.index, c.seed, c.params, c.key)])[0]
print(row["status"], row["s0"][0] != 0.0)
"""


def test_a_plant_module_calls_the_shared_law_module():
    plant, _ = examples.get_example("example2")
    source = module_source(plant)
    law_file = Path(law_module().__file__).name
    assert law_file in source
    # The laws are not compiled again in the plant's module.
    assert "def law_dispatch" not in source and "def u_fast_terminal_two_power" not in source
    loop = plant_module(plant).loop_module
    assert loop.law_dispatch is law_module().law_dispatch
    assert loop.adaptive_rate is law_module().adaptive_rate


def test_a_fresh_process_runs_a_sweep_case_without_deriving_the_laws():
    file = ROOT / "analysis" / "sweeps" / "example1_seeds.toml"
    warm = subprocess.run([sys.executable, "-c", NO_DERIVATION.replace(
        "symbolic.derive_control_law = refuse\nsymbolic.adaptive_law_rate = refuse\n", "")
        .format(file=str(file))], capture_output=True, text=True, cwd=ROOT)
    assert warm.returncode == 0, warm.stderr   # fills the cache if it is empty
    out = subprocess.run([sys.executable, "-c", NO_DERIVATION.format(file=str(file))],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok", "True"]


def test_an_indexed_module_is_generated_once_and_again_when_its_file_is_gone(tmp_path,
                                                                            monkeypatch):
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path))
    calls = []

    def source(value):
        def make():
            calls.append(value)
            return f"VALUE = {value}\n"
        return make

    first = loader.load_indexed("probe", "k1", source(1))
    assert (first.VALUE, calls) == (1, [1])
    assert loader.load_indexed("probe", "k1", source(2)).VALUE == 1 and calls == [1]
    assert loader.load_indexed("probe", "k2", source(3)).VALUE == 3 and calls == [1, 3]
    # A removed module file is regenerated (the index alone proves nothing).
    Path(first.__file__).unlink()
    sys.modules.pop(first.__name__)
    assert loader.load_indexed("probe", "k1", source(4)).VALUE == 4 and calls == [1, 3, 4]


def test_the_source_digest_follows_an_edited_file(tmp_path, monkeypatch):
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path / "cache"))
    extra = tmp_path / "template.py"
    extra.write_text("x = 1\n")
    before = loader.source_digest("fvsafc.common.errors", also=[extra])
    assert loader.source_digest("fvsafc.common.errors", also=[extra]) == before  # memo
    extra.write_text("x = 22\n")
    after = loader.source_digest("fvsafc.common.errors", also=[extra])
    assert after != before
    # The memo returns what a full computation gives.
    assert after == loader._source_digest(Path(loader.__file__).resolve().parents[1],
                                          "fvsafc.common.errors", "", [extra.resolve()])


def test_a_plant_module_generated_in_another_cache_directory_finds_its_laws(tmp_path,
                                                                            monkeypatch):
    from fvsafc.simulation import compiled

    plant, _ = examples.get_example("example1")
    law_module()   # loaded from the first cache directory
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(compiled, "_MODULES", {})
    mod = plant_module(plant).loop_module   # generated in the new directory (imported once
    assert (tmp_path / "generated" / Path(law_module().__file__).name).exists()   # per process)
    # The copy in the new directory imports on its own: its laws are found beside it.
    path = tmp_path / "generated" / Path(mod.__file__).name
    spec = importlib.util.spec_from_file_location("fvsafc_probe_plant_copy", path)
    copy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(copy)
    assert copy.law_dispatch is law_module().law_dispatch


def test_the_first_run_of_a_plant_says_it_compiles_a_cached_one_that_it_loads(tmp_path):
    # The progress line of a 10-40 s first compile had read "loading the compiled loop".
    from types import SimpleNamespace

    from fvsafc.simulation.compiled import loop_cached

    mod = SimpleNamespace(__file__=str(tmp_path / "fvsafc_gen_sim_abc.py"))
    assert not loop_cached(mod)
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "fvsafc_gen_sim_abc.run_core-465.py311.1.nbc").write_bytes(b"")
    (tmp_path / "__pycache__" / "fvsafc_gen_sim_other.run-360.py311.1.nbc").write_bytes(b"")
    assert not loop_cached(mod)             # another module's, and not run's own code
    (tmp_path / "__pycache__" / "fvsafc_gen_sim_abc.run-360.py311.1.nbc").write_bytes(b"")
    assert loop_cached(mod)


def test_validate_says_what_a_first_run_would_compile(tmp_path, monkeypatch, capsys):
    import json

    from fvsafc.cli import main
    from fvsafc.simulation.compiled import first_run_compiles, plant_compiled
    from fvsafc.simulation.simulator import simulate

    plant, ctrls = examples.get_example("example2")
    simulate(plant, ctrls, 0.01)              # this cache now holds the loop
    assert plant_compiled(plant) and first_run_compiles(plant) == (False, False)
    # A plant this cache has not seen: the loop is shared, only its f and g compile.
    text = (ROOT / "analysis" / "plants" / "pendulum.toml").read_text()
    new = tmp_path / "pendulum_new.toml"
    # A term of its own (its digits from the clock), so no earlier run left it in the cache.
    new.write_text(text.replace('f = ["', f'f = ["{time.time_ns() % 10**9 + 1}e-24*x1 + ', 1))
    assert new.read_text() != text
    assert main(["validate", str(new), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert (run["compiles_loop"], run["compiles_plant"], run["loop_compiled"]) == (
        False, True, False)
    assert main(["validate", str(new)]) == 0
    assert "the first run also compiles the plant's f and g" in capsys.readouterr().out
    monkeypatch.setenv("FVSAFC_CACHE_DIR", str(tmp_path / "empty"))
    assert not plant_compiled(plant)          # an empty cache: a first run compiles both
    assert first_run_compiles(plant) == (True, True)
    assert main(["validate", str(new), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert (run["compiles_loop"], run["loop_compiled"]) == (True, False)
    assert main(["validate", str(new)]) == 0
    assert "the first run also compiles the closed loop" in capsys.readouterr().out
