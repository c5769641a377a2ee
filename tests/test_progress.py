"""Progress on stderr: shown on a terminal (or when forced), silent in pipes and under --json."""

from __future__ import annotations

import time

from fvsafc.common import progress


def test_silent_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    monkeypatch.delenv("FVSAFC_PROGRESS", raising=False)
    assert not progress.enabled()               # pytest's captured stderr is no terminal
    with progress.bar(3, "cases", unit="case") as b:
        b.update(2)
        b.update(1)
    assert b.n == 3 and capsys.readouterr().err == ""


def test_forced_on_it_shows_rate_and_count(capsys, monkeypatch):
    monkeypatch.setenv("FVSAFC_PROGRESS", "1")
    with progress.bar(4, "sweep-x", unit="case") as b:
        b.update(4)
        b.refresh()                             # updates within mininterval draw lazily
    err = capsys.readouterr().err
    assert "sweep-x" in err and "4/4" in err and "case/s" in err


def test_quiet_wins_over_forcing_so_json_output_stays_alone(capsys, monkeypatch):
    monkeypatch.setenv("FVSAFC_PROGRESS", "1")
    with progress.quiet():
        assert not progress.enabled()
        with progress.bar(2, "hidden") as b:
            b.update(2)
        with progress.activity("hidden too"):
            pass
    assert progress.enabled()
    with progress.quiet(False):
        assert progress.enabled()
    assert capsys.readouterr().err == ""


def test_an_activity_shows_its_elapsed_time_while_it_runs(capsys, monkeypatch):
    monkeypatch.setenv("FVSAFC_PROGRESS", "1")
    monkeypatch.setattr(progress, "_TICK_S", 0.05)
    with progress.activity("compiling loop-y"):
        time.sleep(0.3)
    err = capsys.readouterr().err
    assert err.count("compiling loop-y ... 00:00") >= 2     # refreshed, not drawn once
