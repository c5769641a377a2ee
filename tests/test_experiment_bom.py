"""An experiment file saved with a UTF-8 byte-order mark is refused in words a user can act
on, not as tomllib's "Invalid statement (at line 1, column 1)" of an invisible character."""

from __future__ import annotations

import pytest

from fvsafc.experiments.experiment import ExperimentError, load_experiment, parse_experiment

TEXT = '[plant]\nexample = "example1"\n'


def test_a_byte_order_mark_is_named(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + TEXT.encode())
    with pytest.raises(ExperimentError) as err:
        load_experiment(path)
    message = str(err.value)
    assert "byte-order mark" in message and "without BOM" in message
    assert "Invalid statement" not in message and "\n" not in message
    assert parse_experiment(TEXT, "ok.toml").config["plant"]
