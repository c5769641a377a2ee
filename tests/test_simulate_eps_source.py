"""``simulate --eps-source`` with a controller that has no fuzzy estimators is refused.

Nothing of such a run reads eps (9), so the option changed nothing, yet the header and the
saved metadata said ``linear-smc (eps measured)``.
"""

from __future__ import annotations

from conftest import one_loop_file  # noqa: E402

from fvsafc.cli import main


def test_eps_source_for_a_controller_without_estimators_is_refused(tmp_path, capsys):
    text = one_loop_file().replace("[controller]\n", "[controller]\nkind = \"linear-smc\"\n"
                                                     "c = 5.0\nK = 10.0\nPhi = 0.05\n")
    text = "\n".join(line for line in text.splitlines()
                     if not line.startswith(("sigma", "mu", "k1", "k2", "omega", "lambda")))
    path = tmp_path / "smc.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--t-final", "0.1"]) == 0   # the file runs as it is
    capsys.readouterr()
    assert main(["simulate", str(path), "--t-final", "0.1", "--eps-source", "measured"]) == 2
    err = capsys.readouterr().err
    assert err == ("fvsafc simulate: error: --eps-source measured: controller linear-smc has no "
                   "fuzzy estimators, so no adaptive law reads eps (9); it applies to the fuzzy "
                   "controllers\n"), err
