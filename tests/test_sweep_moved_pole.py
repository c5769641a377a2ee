"""A swept parameter that moves a pole of the disturbance into the run gives an invalid case.

The file check analyses the base configuration only. With ``d = 0.01/(t - c)`` and ``c``
swept over [5, 1.50025], the second case's pole lies between two instants of the grid: it
was stored as ``ok``, the run having stepped over the pole. It is now ``invalid``, with the
reason the file check would give.
"""

from __future__ import annotations

import sqlite3

from fvsafc.experiments.schema import parse_experiment
from fvsafc.experiments.sweep import run_sweep

FILE = """
[experiment]
name = "moved_pole"
[plant]
loops = 1
f = ["-x1 - 0.1*x1dot"]
g = ["0.2*tanh(x1_tau)"]
tau = ["0.1"]
d = ["0.01/(t - c)"]
x0 = [0.0, 0.0]
[plant.parameters]
c = 5.0
[controller]
reference = ["0.1*sin(t)"]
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
[simulation]
t_final = 2.0
[sweep]
seeds = 1
[sweep.grid]
"plant.c" = [5.0, 1.50025]
"""


def test_a_pole_moved_into_the_run_is_an_invalid_case(tmp_path):
    exp = parse_experiment(FILE, str(tmp_path / "moved_pole.toml"))
    store = tmp_path / "s.sqlite"
    rep = run_sweep(exp, store=store)
    assert rep.statuses_stored == {"invalid": 1, "ok": 1}
    db = sqlite3.connect(store)
    rows = dict(db.execute("SELECT params, status || ': ' || message FROM cases").fetchall())
    db.close()
    assert rows['{"plant.c": 5.0}'] == "ok: "
    moved = rows['{"plant.c": 1.50025}']
    # A sweep's cases are checked by the sign changes alone: the instant before the pole.
    assert moved.startswith("invalid: plant.d[0]: ") and "not continuous at t = 1.5 s" in moved


def test_a_square_root_moved_into_the_run_is_an_invalid_case(tmp_path):
    # sqrt(c - t) of a part of f of time alone: the file check refuses c = 1.2 (sympy finds
    # the end of its domain), but a sweep's cases were checked by the sign changes of the
    # bases of negative powers, tangents and logarithms alone, so c = 1.2 ran and "diverged"
    # at the plant's f_1 instead of being stored invalid with the reason.
    text = (FILE.replace('f = ["-x1 - 0.1*x1dot"]', 'f = ["-x1 - 0.1*x1dot + 0.01*sqrt(c - t)"]')
            .replace('d = ["0.01/(t - c)"]', 'd = ["0"]')
            .replace('"plant.c" = [5.0, 1.50025]', '"plant.c" = [5.0, 1.2, 0.0]'))
    exp = parse_experiment(text, str(tmp_path / "moved_root.toml"))
    store = tmp_path / "s.sqlite"
    rep = run_sweep(exp, store=store)
    assert rep.statuses_stored == {"invalid": 2, "ok": 1}
    db = sqlite3.connect(store)
    rows = dict(db.execute("SELECT params, status || ': ' || message FROM cases").fetchall())
    db.close()
    assert rows['{"plant.c": 5.0}'] == "ok: "
    assert rows['{"plant.c": 1.2}'].startswith("invalid: plant.f[0]: its part ")
    assert "not continuous at t = 1.2 s" in rows['{"plant.c": 1.2}']
    # A root at t = 0 itself (sqrt(-t) is 0 there, not a real number after): at the first
    # instant.
    assert "not continuous at t = 0 s" in rows['{"plant.c": 0.0}']


def test_a_square_root_of_time_that_stays_real_passes():
    import sympy as sp

    from fvsafc.experiments.continuity import first_break
    from fvsafc.model.plant import t

    assert first_break(sp.sqrt(t), 3.0, 6001, solve=False) is None
    assert first_break(sp.sqrt(3.5 - t) * sp.sin(t), 3.0, 6001, solve=False) is None
    assert first_break((t - 1) ** 2 * sp.sqrt(1 + t), 3.0, 6001, solve=False) is None
    assert first_break(sp.sqrt(1.7 - t), 3.0, 6001, solve=False) == 1.7
