"""``fvsafc simulate FILE --json`` of a run that fails prints the keys a SimResult states a
failure with (success, status, message) beside what ran (experiment, file, loops, t_final)
and the files it wrote up to the failure, as a successful run's JSON names them: a script
reads one schema, not a second one for failures."""

from __future__ import annotations

import json

from conftest import FILE_GAINS  # noqa: E402

from fvsafc.cli import main

#: f becomes -inf where x1 + 0.5 - t reaches 0 (log(0)), about t = 0.5 s: the run fails there.
#: (A pole of time alone, log(0.5 - t), is refused when the file is read.)
TEXT = f"""
[experiment]
name = "fails"

[plant]
loops = 1
f = ["-2*x1 - 0.2*x1dot + log(x1 + 0.5 - t)"]
g = ["0.1*x1_tau"]
tau = ["0.2"]
x0 = [0.2, 0.0]

[controller]
reference = ["0.1*sin(t)"]
{FILE_GAINS}
[simulation]
t_final = 1.0
"""


def test_a_failed_run_prints_the_results_schema(tmp_path, capsys):
    path = tmp_path / "fails.toml"
    path.write_text(TEXT, encoding="utf-8")
    saved = tmp_path / "run.csv"
    rc = main(["simulate", str(path), "--json", "--save", str(saved),
               "--plot", str(tmp_path / "figs")])
    out = json.loads(capsys.readouterr().out)
    assert rc == 1
    assert out["success"] is False and out["status"] == "diverged"
    assert out["message"] == out["error"] and "the plant's f_1 at t = 0.5" in out["message"]
    assert out["diverged"] is True and out["loop"] == 1 and 0.5 <= out["time"] <= 0.6
    assert out["experiment"] == "fails" and out["t_final"] == 1.0 and len(out["loops"]) == 1
    assert out["saved"] == str(saved) and saved.exists()
    assert len(out["plots"]) == 4 and all((tmp_path / "figs").joinpath(p.rsplit("/", 1)[-1])
                                         .exists() for p in out["plots"])
    assert not any(key.startswith("_") for key in out)
