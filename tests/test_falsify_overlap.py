"""Two paths of ``[falsify.bounds]`` that set the same value are refused before the search.

``controller.k1`` and ``controller.loop1.k1`` on a one-loop plant: the later overrode the
earlier without a word, and the worst case reported a k1 its run did not have.
"""

from __future__ import annotations

import pytest

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.falsify import falsify

FILE = """\
[plant]
example = "example1"

[simulation]
t_final = 0.01

[falsify]
maxiter = 1
popsize = 1
t_final = 0.01

[falsify.bounds]
{bounds}
"""


@pytest.mark.parametrize("bounds, message", [
    ('"controller.k1" = [160.0, 180.0]\n"controller.loop2.k1" = [240.0, 260.0]',
     "'controller.k1' and 'controller.loop2.k1' both set k1 of loop 2"),
    ('"controller.loop1.k2" = [50.0, 70.0]\n"controller.k2" = [50.0, 70.0]',
     "'controller.loop1.k2' and 'controller.k2' both set k2 of loop 1"),
])
def test_paths_setting_the_same_value_are_refused(tmp_path, monkeypatch, bounds, message):
    import fvsafc.experiments.falsify as module

    monkeypatch.setattr(module, "evaluate", lambda *a, **k: pytest.fail("a run was made"))
    path = tmp_path / "search.toml"
    path.write_text(FILE.format(bounds=bounds))
    with pytest.raises(ParameterError, match=message):
        falsify(path, out=tmp_path / "worst.toml")
    assert not (tmp_path / "worst.toml").exists()


def test_paths_of_distinct_loops_are_searched(tmp_path):
    path = tmp_path / "search.toml"
    path.write_text(FILE.format(bounds='"controller.loop1.k1" = [160.0, 180.0]\n'
                                       '"controller.loop2.k1" = [240.0, 260.0]'))
    res = falsify(path, out=tmp_path / "worst.toml")
    assert set(res.best) == {"controller.loop1.k1", "controller.loop2.k1"}
    assert (tmp_path / "worst.toml").is_file()
