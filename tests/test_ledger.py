"""The claims ledger and ``fvsafc verify``: a verdict for every claim, the JSON schema, the
Markdown table, exit codes (refutations are findings, errors are failures), atomic writes; and
the driver under it, ``run_property``."""

from __future__ import annotations

import json

import pytest
from hypothesis import strategies as st

from fvsafc import cli
from fvsafc.audit import ledger
from fvsafc.audit.evidence import ClaimSpec, Outcome
from fvsafc.audit.ledger import FILE_CLAIM_KEYS, SCHEMA, VERDICTS, ledger_markdown_section
from fvsafc.audit.strategies import Violation, run_property

#: The claims the issue lists, by id (Theorem 1's three parts, Lemmas 1-2, Remarks 1-3, the
#: boundary layers (33)-(37), and the simulation claims of Section 3).
REQUIRED = {
    "theorem1.bounded", "theorem1.reaching", "theorem1.weights", "lemma1", "lemma2",
    "remark1", "remark2", "remark3", "layers.33-35", "layers.36-37", "layers.closed-loop",
    "reaching.32", "sim.chattering", "sim.overlap", "sim.rms.nominal", "sim.rms.varying",
    "sim.rms.step", "sim.table1",
}


@pytest.fixture(scope="module")
def verified(tmp_path_factory):
    """One full ``fvsafc verify`` (ci profile) into a temporary folder: (exit code, ledger)."""
    out = tmp_path_factory.mktemp("ledger")
    code = cli.main(["verify", "--profile", "ci", "--out", str(out), "--quiet"])
    data = json.loads((out / "ledger.json").read_text())
    return code, data, out


def test_every_listed_claim_is_in_the_ledger():
    assert REQUIRED <= set(ledger.claim_ids())
    assert len(set(ledger.claim_ids())) == len(ledger.CLAIMS)


def test_verify_exits_zero_with_refutations_present(verified):
    code, data, _ = verified
    assert code == 0
    verdicts = {c["id"]: c["verdict"] for c in data["claims"]}
    assert verdicts["lemma1"] == "refuted"
    assert "not reproduced" in verdicts.values()


def test_every_claim_has_a_verdict_and_the_schema_keys(verified):
    _, data, _ = verified
    assert data["schema"] == SCHEMA and data["profile"] == "ci"
    assert {c["id"] for c in data["claims"]} == set(ledger.claim_ids())
    for c in data["claims"]:
        assert tuple(c) == FILE_CLAIM_KEYS
        assert c["verdict"] in VERDICTS, (c["id"], c["verdict"], c["error"])
        assert c["evidence"] and c["command"].startswith("fvsafc verify")
        if c["verdict"] == "holds under":
            assert c["condition"], c["id"]
        if c["verdict"] == "refuted":
            assert c["counterexample"], c["id"]
        if c["verdict"] == "not reproduced":
            assert c["ours"] and c["paper"], c["id"]
    assert sum(data["counts"].values()) == len(data["claims"])


def test_lemma1_counterexample_is_shrunk_and_checked(verified):
    _, data, _ = verified
    c = next(c for c in data["claims"] if c["id"] == "lemma1")
    ce = c["counterexample"]
    assert ce["simulated"] > ce["paper_P"] and ce["V0"] > ce["crossover_V0"]
    assert any(ch["name"].startswith("simulated settling time") and ch["holds"]
               for ch in c["checks"])


def test_interval_certificates_are_recorded(verified):
    _, data, _ = verified
    by_id = {c["id"]: c for c in data["claims"]}
    lemma2 = [x for x in by_id["lemma2"]["certificates"] if x["kind"] == "interval"]
    assert any(x["certified"] for x in lemma2)
    assert any(x["counterexample"] for x in lemma2)          # the p > 2 contrast
    layer = [x for x in by_id["layers.33-35"]["certificates"] if x["kind"] == "interval"]
    assert any(x["certified"] and x["boxes"] >= 1 for x in layer)
    assert by_id["layers.33-35"]["counterexample"]["edot"] == 0.0


def test_simulation_claims_put_ours_beside_the_papers(verified):
    _, data, _ = verified
    by_id = {c["id"]: c for c in data["claims"]}
    rms = by_id["sim.rms.nominal"]
    assert rms["paper"]["rms"] == [0.1152, 0.1591] and len(rms["ours"]["rms"]) == 2
    table = by_id["sim.table1"]
    assert set(table["paper"]) == set(table["ours"]) == {"e1", "e1dot", "e2", "e2dot"}


def test_markdown_table_lists_every_claim(verified):
    _, data, out = verified
    md = (out / "ledger.md").read_text()
    for cid in ledger.claim_ids():
        assert f"(`{cid}`)" in md
    section = ledger.ledger_markdown_section(data)       # from the stored JSON
    assert section.startswith("## Claims ledger")
    assert section.count("\n| ") == len(data["claims"]) + 2   # header, rule, one row each
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*.tmp"))


def test_verify_json_and_only(tmp_path, capsys):
    code = cli.main(["verify", "--only", "lemma2,remark1", "--json", "--quiet",
                     "--out", str(tmp_path)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert [c["id"] for c in printed["claims"]] == ["lemma2", "remark1"]
    assert json.loads((tmp_path / "ledger.json").read_text()) == printed


def test_verify_unknown_claim_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit, match="unknown claim"):
        cli.main(["verify", "--only", "no-such-claim", "--out", str(tmp_path), "--quiet"])


def test_a_check_that_errors_makes_verify_fail(tmp_path, monkeypatch, capsys):
    def broken(ctx):
        raise RuntimeError("simulated breakage")

    def refuted(ctx):
        return Outcome("refuted", "a finding", 1, counterexample={"x": 1})

    specs = (ClaimSpec("ok.refuted", "-", "a refuted claim", refuted),
             ClaimSpec("broken", "-", "a check that raises", broken))
    monkeypatch.setattr(ledger, "CLAIMS", specs)
    assert cli.main(["verify", "--only", "ok.refuted", "--out", str(tmp_path), "-q"]) == 0
    assert cli.main(["verify", "--out", str(tmp_path), "-q"]) == 1
    data = json.loads((tmp_path / "ledger.json").read_text())
    broken_claim = next(c for c in data["claims"] if c["id"] == "broken")
    assert broken_claim["verdict"] == "error" and "simulated breakage" in broken_claim["error"]
    assert "errored" in capsys.readouterr().err


def test_run_property_reports_a_shrunk_counterexample():
    def at_most_one(x):
        if x > 1.0:
            raise Violation(f"x = {x} > 1", x=x)
        return {"x": x}

    res = run_property("x <= 1", st.floats(0, 10), at_most_one, n=50)
    assert not res.holds and res.counterexample["x"] > 1.0
    assert res.counterexample["x"] <= 2.0          # shrunk towards the boundary
    ok = run_property("no condition", st.floats(0, 10), lambda x: {}, n=20)
    assert ok.holds and ok.n_cases == 20 and "holds on 20 examples" in ok.summary


def test_run_property_draws_the_same_examples_whatever_was_imported(tmp_path, monkeypatch):
    # Hypothesis mixes literal constants of every imported local module into its draws, so a
    # module imported in between (here one full of in-range literals, as fvsafc's own modules
    # and the generated plant modules are) would change the examples of the same derandomized
    # property, and the ledger's worst cases would depend on what the process did before.
    import importlib
    import sys

    from fvsafc.audit.strategies import finite_floats

    strategy = st.tuples(*[finite_floats(0.0, 1.0)] * 6)

    def drawn():
        seen = []
        run_property("any", strategy, lambda x: seen.append(x), n=80)
        return seen

    before = drawn()
    literals = ", ".join(f"{k / 997:.17g}" for k in range(1, 400))
    (tmp_path / "many_constants.py").write_text(f"VALUES = [{literals}]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("many_constants")
    try:
        assert drawn() == before
    finally:
        sys.modules.pop("many_constants", None)


@pytest.mark.parametrize("environment, command", [
    ({}, "`fvsafc verify --profile ci`"),
    ({"subject": {"name": "p", "file": "my plants/p.toml"}},
     "`fvsafc verify 'my plants/p.toml' --profile ci`"),
])
def test_the_ledger_s_regenerate_command_names_a_user_plant_s_file(environment, command):
    # A user plant's ledger said `fvsafc verify --profile ci`, which verifies the paper instead.
    text = ledger_markdown_section({"profile": "ci", "claims": [], "environment": environment})
    assert f"Regenerate with {command}." in text


def test_a_partial_ledger_is_written_only_where_asked(tmp_path, monkeypatch, capsys):
    # `fvsafc verify --only X` had replaced the full ledger of reports/ with one claim.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports" / "ledger.md").write_text("the full ledger")
    assert cli.main(["verify", "--only", "lemma2", "-q"]) == 0
    out = capsys.readouterr().out
    assert "not written (--only: a partial ledger; --out DIR writes it)" in out
    assert (tmp_path / "reports" / "ledger.md").read_text() == "the full ledger"
    assert not (tmp_path / "reports" / "ledger.json").exists()
    assert cli.main(["verify", "--only", "lemma2", "-q", "--out", "part"]) == 0
    assert "wrote part/ledger.json" in capsys.readouterr().out
