"""What a notebook does, through the public API, in fresh interpreters: build, run, plot,
export, with MPLBACKEND unset and set (no Jupyter needed).

The library must not choose a matplotlib backend (``matplotlib.use("Agg")`` at import killed
inline plots in Jupyter): with MPLBACKEND=svg the backend stays svg after every fvsafc plotting
module is imported and a figure drawn, and with it unset nothing has resolved a backend at
import.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_NOTEBOOK = r"""
import json, sys
from pathlib import Path
import matplotlib
import fvsafc.simulation.plots, fvsafc.studies.compare, fvsafc.experiments.sweep  # noqa
backend_at_import = matplotlib.rcParams._get_backend_or_none()
import control
from fvsafc.examples.paper import get_example
from fvsafc.simulation.simulator import simulate

out = Path(sys.argv[1])
plant, ctrls = get_example("example2")
res = simulate(plant, ctrls, 0.4, seed=1, throw=True)
figs = {panel: res.plot(panel) for panel in ("tracking", "error", "surface", "control")}
figs["error"].savefig(out / "error.svg")
df = res.to_timeresponse().to_pandas()
cplot = res.to_timeresponse().plot()
saved = res.save(out / "run.npz")
print(json.dumps({
    "backend_at_import": backend_at_import, "backend": matplotlib.get_backend(),
    "figures": [type(f).__name__ for f in figs.values()],
    "axes": [len(f.axes) for f in figs.values()],
    "columns": list(df.columns), "rows": len(df), "u2_last": float(df["u2"].iloc[-1]),
    "u2_last_run": float(res.u[-1, 1]), "control_plot": type(cplot).__name__,
    "saved": str(saved)}))
"""


def _notebook(tmp_path, backend):
    pytest.importorskip("pandas")
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    if backend is not None:
        env["MPLBACKEND"] = backend
    env.pop("DISPLAY", None)
    proc = subprocess.run([sys.executable, "-c", _NOTEBOOK, str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _check_run(out, tmp_path):
    assert out["figures"] == ["Figure"] * 4
    assert out["axes"][0] == 2 and out["axes"][1] >= 4     # two loops; error: e, e' per loop
    assert out["columns"][:3] == ["time", "u1", "u2"]
    assert {"x1", "x1dot", "x2dot", "e2dot", "s1", "vnorm2"} <= set(out["columns"])
    assert out["rows"] == 400 and out["u2_last"] == out["u2_last_run"]
    assert out["control_plot"] == "ControlPlot"
    assert (tmp_path / "error.svg").read_text().lstrip().startswith("<?xml")
    assert (tmp_path / "run.npz").stat().st_size > 0


def test_a_notebook_with_its_own_backend_keeps_it(tmp_path):
    out = _notebook(tmp_path, "svg")
    assert out["backend_at_import"] == "svg" and out["backend"] == "svg"
    _check_run(out, tmp_path)


def test_a_notebook_without_mplbackend_gets_no_backend_forced_at_import(tmp_path):
    out = _notebook(tmp_path, None)
    assert out["backend_at_import"] is None       # nothing chose one at import
    _check_run(out, tmp_path)


def test_the_command_line_picks_agg_only_when_mplbackend_is_unset(monkeypatch):
    from fvsafc.cli import main

    monkeypatch.delenv("MPLBACKEND", raising=False)
    with pytest.raises(SystemExit):
        main(["--version"])
    assert os.environ["MPLBACKEND"] == "Agg"
    monkeypatch.setenv("MPLBACKEND", "svg")
    with pytest.raises(SystemExit):
        main(["--version"])
    assert os.environ["MPLBACKEND"] == "svg"
