"""``export c --out DIR`` writes its library whole or not at all: where ``DIR`` held a folder
named ``fvsafc_controller.c``, the header was written, then the source failed ("cannot access
'DIR/.fvsafc_controller.c.XXXX.tmp' -> ...: Is a directory"), leaving a new header beside no
source (or an old one). Both places are now checked first, by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from fvsafc.cli import main
from fvsafc.codegen.c_export import HEADER, SOURCE

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", [HEADER, SOURCE])
def test_a_folder_in_place_of_a_library_file_is_refused_before_writing(tmp_path, capsys, name):
    out = tmp_path / "lib"
    (out / name).mkdir(parents=True)
    plant = ROOT / "analysis" / "plants" / "pendulum.toml"
    assert main(["export", "c", str(plant), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f"fvsafc export: error: --out '{out}': '{out / name}' is a directory or "
                   f"another file than a regular one; the library writes its {name} there\n")
    assert sorted(p.name for p in out.iterdir()) == [name]
