"""Shared helpers: atomic writes leave the old file on failure, JSON-safe values, formatting."""

from __future__ import annotations

import json
import math
import os
import stat

import numpy as np
import pytest

from fvsafc.common.files import (
    save_figure_atomic,
    write_atomic,
    write_json_atomic,
    write_text_atomic,
)
from fvsafc.common.formatting import fmt
from fvsafc.common.jsonsafe import json_safe


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "out.txt"
    write_text_atomic(path, "old")

    def boom(fh):
        fh.write("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_atomic(path, boom)
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_a_missing_folder_is_an_error_unless_asked_for(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_text_atomic(tmp_path / "no" / "x.txt", "x")
    assert write_text_atomic(tmp_path / "a" / "b.txt", "x", parents=True).read_text() == "x"


@pytest.mark.skipif(os.name != "posix", reason="POSIX file modes")
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_a_written_file_has_the_mode_the_umask_gives(tmp_path, mask, mode):
    # The temporary file behind an atomic write is created 0600; the file must not keep that.
    old = os.umask(mask)
    try:
        paths = [write_text_atomic(tmp_path / "a.html", "x"),
                 write_json_atomic(tmp_path / "d.json", {"a": 1}),
                 write_atomic(tmp_path / "b.bin", lambda fh: fh.write(b"1"), binary=True)]
    finally:
        os.umask(old)
    assert [stat.S_IMODE(p.stat().st_mode) for p in paths] == [mode] * 3


def test_json_is_strict_and_keeps_finite_numbers_exact(tmp_path):
    data = {"t": math.inf, "nan": float("nan"), "arr": np.array([1.5, -np.inf]),
            "n": np.int64(3), "x": np.float64(0.1), "ok": np.bool_(True), 2: (1, 2)}
    path = write_json_atomic(tmp_path / "d.json", data)
    back = json.loads(path.read_text())       # json.loads accepts NaN; strict parse below
    json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"non-JSON {c}"))
    assert back == {"t": None, "nan": None, "arr": [1.5, None], "n": 3, "x": 0.1, "ok": True,
                    "2": [1, 2]}
    assert json_safe([np.float32(0.5)]) == [0.5]


def test_json_safe_keeps_the_type_of_each_value():
    # Exact floats, ints and strings take a shortcut; bool (an int) and subclasses do not.
    class Text(str):
        pass

    values = [0.25, -0.0, math.inf, -math.inf, float("nan"), 7, True, False, np.bool_(False),
              np.int32(-4), np.float16(1.5), "s", Text("t"), None, 2**70, object]
    got = json_safe(values)
    want = [0.25, -0.0, None, None, None, 7, True, False, False, -4, 1.5, "s", Text("t"), None,
            2**70, str(object)]
    assert [(type(g), g) for g in got] == [(type(w), w) for w in want]
    assert math.copysign(1.0, got[1]) == -1.0


def test_fmt_names_what_is_not_a_number():
    assert fmt(0.123456) == "0.1235"
    assert fmt(1234567.0, 3) == "1.23e+06"
    assert fmt(math.inf) == "never"
    assert fmt(-math.inf) == "-inf"
    assert fmt(None, none="n/a") == "n/a"
    assert fmt(float("nan"), none="n/a") == "n/a"
    assert fmt(np.float64(2.0)) == "2"
    assert fmt("text") == "text"


def test_figure_format_follows_the_suffix(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    svg = save_figure_atomic(fig, tmp_path / "f.svg")
    png = save_figure_atomic(fig, tmp_path / "f.png")
    assert svg.read_text().lstrip().startswith("<?xml")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------------------- staged folders
def _tree(folder) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): p.read_text() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_a_staged_folder_publishes_the_new_files_and_removes_only_its_stale_ones(tmp_path):
    # A rerun into the same folder left the last plant's figures behind.
    from fvsafc.common.files import MANIFEST, staged_folder

    out = tmp_path / "report"
    out.mkdir()
    (out / "notes.txt").write_text("the user's own")
    with staged_folder(out) as stage:
        (stage / "figures").mkdir()
        (stage / "figures" / "a.png").write_text("a1")
        (stage / "index.md").write_text("first")
        assert not (out / "index.md").exists()   # nothing published while it is built
    assert _tree(out) == {MANIFEST: "figures/a.png\nindex.md\n", "figures/a.png": "a1",
                          "index.md": "first", "notes.txt": "the user's own"}
    with staged_folder(out) as stage:
        (stage / "figures").mkdir()
        (stage / "figures" / "b.png").write_text("b2")
        (stage / "index.md").write_text("second")
    assert _tree(out) == {MANIFEST: "figures/b.png\nindex.md\n", "figures/b.png": "b2",
                          "index.md": "second", "notes.txt": "the user's own"}
    assert not list(out.glob(".stage-*"))


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_an_interrupted_stage_leaves_the_folder_as_it_was(tmp_path, exc):
    # Ctrl-C during a rerun had left index.md of the old gains beside the new ledger.
    from fvsafc.common.files import staged_folder

    out = tmp_path / "report"
    with staged_folder(out) as stage:
        (stage / "index.md").write_text("old")
        (stage / "ledger.md").write_text("old")
    before = _tree(out)
    with pytest.raises(exc), staged_folder(out) as stage:
        (stage / "ledger.md").write_text("new")
        raise exc()
    assert _tree(out) == before and not list(out.glob(".stage-*"))


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_a_failed_first_build_removes_the_folders_it_created(tmp_path, exc):
    # A report that failed on its first run left an empty reports/NAME/, which reads as a
    # result; a folder that existed before, or holds someone else's file, stays.
    from fvsafc.common.files import staged_folder

    out = tmp_path / "new" / "deeper" / "report"
    with pytest.raises(exc), staged_folder(out) as stage:
        (stage / "index.md").write_text("new")
        raise exc()
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "new").mkdir()
    (tmp_path / "new" / "notes.txt").write_text("mine")
    with pytest.raises(exc), staged_folder(out) as stage:
        raise exc()
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == [
        "new", "new/notes.txt"]
    # A successful build keeps what it created.
    with staged_folder(out) as stage:
        (stage / "index.md").write_text("done")
    assert (out / "index.md").read_text() == "done"


def test_a_stage_left_by_a_killed_build_is_removed_by_the_next(tmp_path):
    # A build killed outright (SIGKILL) cannot remove its stage: every such build left a
    # .stage-... folder in the output folder for good. A live process's stage stays.
    import os
    import subprocess
    import sys

    from fvsafc.common.files import _stage_prefix, staged_folder

    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    out = tmp_path / "out"
    dead = out / f"{_stage_prefix()}{int(gone.stdout)}-abc"
    alive = out / f"{_stage_prefix()}{os.getppid()}-def"
    for stage in (dead, alive):
        stage.mkdir(parents=True)
        (stage / "half.png").write_text("x")
    with staged_folder(out) as stage:
        (stage / "index.md").write_text("new")
    assert not dead.exists() and (alive / "half.png").exists()
    assert (out / "index.md").read_text() == "new"
