"""The overrides of :func:`fvsafc.experiments.falsify.falsify` are checked before the search.

``maxiter=0`` and ``popsize=0`` were taken as "not given" (the file's values ran), a negative
``maxiter`` ran one generation, a float popsize was a TypeError inside scipy and an
out-of-range seed scipy's ValueError.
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
maxiter = 3
popsize = 2
t_final = 0.01

[falsify.bounds]
"plant.x1" = [-0.1, 0.1]
"""


@pytest.mark.parametrize("override, message", [
    ({"maxiter": 0}, "maxiter must be an integer >= 1, got 0"),
    ({"maxiter": -3}, "maxiter must be an integer >= 1, got -3"),
    ({"maxiter": True}, "maxiter must be an integer >= 1, got True"),
    ({"popsize": 0}, "popsize must be an integer >= 1, got 0"),
    ({"popsize": 2.5}, "popsize must be an integer >= 1, got 2.5"),
    ({"seed": -1}, r"seed must be an integer in \[0, 4294967295\], got -1"),
    ({"seed": 2 ** 40}, r"seed must be an integer in \[0, 4294967295\], got 1099511627776"),
])
def test_an_override_out_of_range_is_refused_by_name(tmp_path, monkeypatch, override,
                                                     message):
    import fvsafc.experiments.falsify as module

    def no_run(*args, **kwargs):
        pytest.fail("a run was made")

    monkeypatch.setattr(module, "evaluate", no_run)
    path = tmp_path / "search.toml"
    path.write_text(FILE)
    with pytest.raises(ParameterError, match=message):
        falsify(path, out=tmp_path / "worst.toml", **override)
    assert not (tmp_path / "worst.toml").exists()
