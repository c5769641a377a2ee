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


def _stored(store) -> dict:
    """Each stored case's grid values (JSON) -> "status: message"."""
    db = sqlite3.connect(store)
    try:
        return dict(db.execute("SELECT params, status || ': ' || message FROM cases").fetchall())
    finally:
        db.close()


def test_a_pole_moved_into_the_run_is_an_invalid_case(tmp_path):
    exp = parse_experiment(FILE, str(tmp_path / "moved_pole.toml"))
    store = tmp_path / "s.sqlite"
    rep = run_sweep(exp, store=store)
    assert rep.statuses_stored == {"invalid": 1, "ok": 1}
    rows = _stored(store)
    assert rows['{"plant.c": 5.0}'] == "ok: "
    moved = rows['{"plant.c": 1.50025}']
    # A sweep's cases are checked by the sign changes alone, the root bisected between the
    # instants: the pole itself (it had been the instant before, 1.5 s).
    assert moved.startswith("invalid: plant.d[0]: ") and "not continuous at t = 1.50025 s" in moved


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
    rows = _stored(store)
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


def test_a_pole_of_an_absolute_value_or_on_an_instant_is_found(tmp_path):
    # 1/|t - c| never changes sign: a sweep's cases (sign changes alone) passed its pole, the
    # run stepping over it. A pole on an instant of the grid (c = 1.5) was reported one
    # instant early, at t = 1.499 s.
    text = (FILE.replace('d = ["0.01/(t - c)"]', 'd = ["0.01/abs(t - c) + 0.01/(t - c - 0.2)"]')
            .replace('c = 5.0', 'c = 5.0\nc2 = 5.0')
            .replace('"plant.c" = [5.0, 1.50025]', '"plant.c" = [5.0, 1.50025, 1.5, 1.0]'))
    text = text.replace("0.01/(t - c - 0.2)", "0.01/(t - c2)")
    text = text.replace('"plant.c" = [5.0, 1.50025, 1.5, 1.0]',
                        '"plant.c" = [5.0, 1.50025, 1.5]\n"plant.c2" = [5.0, 0.7]')
    exp = parse_experiment(text, str(tmp_path / "abs_pole.toml"))
    store = tmp_path / "s.sqlite"
    run_sweep(exp, store=store)
    rows = _stored(store)
    assert rows['{"plant.c": 5.0, "plant.c2": 5.0}'] == "ok: "
    for c in ("1.50025", "1.5"):
        got = rows[f'{{"plant.c": {c}, "plant.c2": 5.0}}']
        assert got.startswith("invalid: plant.d[0]: 0.01/abs(t - ")   # as files write it
        assert f"not continuous at t = {c} s" in got
    # The first of two poles is named: 1/(t - c2) on the instant t = 0.7.
    for c in ("5.0", "1.50025", "1.5"):
        got = rows[f'{{"plant.c": {c}, "plant.c2": 0.7}}']
        assert got.startswith("invalid: plant.d[0]: ") and "not continuous at t = 0.7 s" in got
