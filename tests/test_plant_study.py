"""The whole study on plants that are not the paper's: templates, validation, flags, bounds,
claims, delay-free loops (issue: every command on any experiment file)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fvsafc.cli import main
from fvsafc.examples.paper import get_example
from fvsafc.experiments.build import simulate_config
from fvsafc.experiments.config import ExperimentError
from fvsafc.experiments.schema import load_experiment, parse_experiment
from fvsafc.experiments.subject import example_document, study_subject
from fvsafc.experiments.toml_writer import dumps_toml
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation.reference_sim import reference_simulate
from fvsafc.simulation.simulator import simulate
from fvsafc.theory import bounds

ROOT = Path(__file__).resolve().parents[1]
PENDULUM = str(ROOT / "analysis" / "plants" / "pendulum.toml")
COUPLED = str(ROOT / "analysis" / "plants" / "coupled.toml")
DELAY_FREE = str(ROOT / "analysis" / "plants" / "delay_free.toml")


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


# --------------------------------------------------------------------------- templates
@pytest.mark.parametrize("name,variant", [("example1", "step"), ("example2", "nominal")])
def test_show_writes_an_example_that_runs_bit_for_bit_as_the_example(tmp_path, name, variant):
    path = tmp_path / "copy.toml"
    argv = ["show", name, "--save", str(path)] + (["--variant", variant]
                                                  if variant != "nominal" else [])
    assert main(argv) == 0
    text = path.read_text()
    assert "example =" not in text            # a user plant, every expression written out
    # Edited, the file is kept by a second --save, and replaced with --force.
    path.write_text(text + "# edited\n")
    assert main(argv) == 2 and path.read_text().endswith("# edited\n")
    assert main([*argv, "--force"]) == 0 and path.read_text() == text
    cfg = load_experiment(path).resolve({}, 0)
    cfg["simulation"]["t_final"] = 0.6        # past the step's start would need 5 s: see d
    ours = simulate_config(cfg)
    plant, ctrls = get_example(name, variant=variant)
    ref = simulate(plant, ctrls, 0.6, seed=0)
    assert np.array_equal(ours.u, ref.u) and np.array_equal(ours.x, ref.x)


def test_show_writes_the_step_disturbance_in_the_file_grammar():
    doc = example_document("example1", "step")
    assert all("step(" in d for d in doc["plant"]["d"])
    exp = parse_experiment(dumps_toml(doc), "s.toml")
    plant = study_subject(exp).plant()
    ref, _ = get_example("example1", variant="step")
    for i in range(2):
        for tq in (4.9, 5.0, 5.1):
            a = float(plant.lumped(i)[2].subs(t_sym, tq))
            b = float(ref.lumped(i)[2].subs(t_sym, tq))
            assert a == pytest.approx(b, rel=1e-15, abs=1e-15)


# --------------------------------------------------------------------------- validate
def test_validate_prints_the_loops_after_substitution(capsys):
    assert main(["validate", COUPLED]) == 0
    out = capsys.readouterr().out
    assert "valid experiment 'coupled-masses'" in out
    assert "tau = 3/10 + cos(2*t)/10" in out          # a parameter-free expression, parsed
    assert "81 rules per estimator" in out            # 3 sets on 4 states: 3^4
    d = _json(capsys, ["validate", COUPLED, "--json"])
    assert d["valid"] and d["plant"]["loops"] == 2 and d["sweep"]["cases"] == 1


def test_validate_refuses_a_bad_file_with_exit_1_naming_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(PENDULUM).read_text().replace("k1 = 230", "k1 = -230"))
    assert main(["validate", str(bad)]) == 1
    err = capsys.readouterr().err
    assert str(bad) in err and "k1" in err and err.count("\n") == 1


# --------------------------------------------------------------------------- simulate flags
def test_simulate_flags_apply_over_the_file_and_json_records_what_ran(capsys):
    d = _json(capsys, ["simulate", PENDULUM, "--t-final", "0.5", "--seed", "3", "--json"])
    assert d["t_final"] == 0.5 and d["seed"] == 3 and d["dt"] == 0.001
    assert d["plant"] == "pendulum" and d["loops"][0]["gains"]["k1"] == 230.0
    cfg = load_experiment(PENDULUM).resolve({}, 0)
    cfg["simulation"].update(t_final=0.5, seed=3, weights_seed=3)
    assert d["rms"] == list(simulate_config(cfg).metrics.rms)
    d2 = _json(capsys, ["simulate", PENDULUM, "--t-final", "0.5", "--json"])
    assert d2["rms"] != d["rms"]                       # the seed flag was not ignored
    assert d["weights_seed"] == 3 and d2["weights_seed"] == d2["case"]["seed"]
    # The header names the seeds that ran; a file without random draws has no case seed to
    # name (it had printed the file's weights seed as "case seed" beside --seed's).
    assert main(["simulate", PENDULUM, "--t-final", "0.05", "--seed", "3"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "scenario seed 3, weights seed 3" in head and "case seed" not in head


def test_a_flag_that_cannot_apply_to_a_user_plant_is_an_error(capsys):
    assert main(["simulate", PENDULUM, "--variant", "step"]) == 2
    err = capsys.readouterr().err
    assert "--variant" in err and "user plant" in err


# --------------------------------------------------------------------------- bound
def test_bound_of_a_file_gives_lemma1_at_each_loops_s0(capsys):
    d = _json(capsys, ["bound", COUPLED, "--json"])
    assert [r["loop"] for r in d["loops"]] == [1, 2]
    # s(0) of surface (2) from x0 and the reference, recomputed here from the file's numbers.
    sigma1, sigma2, mu1, mu2 = 0.5, 0.05, 1.3, 1.2
    sig = lambda z, p: math.copysign(abs(z) ** p, z)  # noqa: E731
    for r, (e0, ed0) in zip(d["loops"], [(0.4 - 0.0, 0.0 - 0.5), (-0.3 - 0.3, 0.0 - 0.0)]):
        s0 = e0 + sigma1 * sig(e0, mu1) + sigma2 * sig(ed0, mu2)
        assert r["s0"] == pytest.approx(s0, rel=1e-12)
        assert r["exact"] == pytest.approx(bounds.reaching_time(s0, 120, 60, 1.1, 0.4),
                                           rel=1e-12)
        assert r["paper_valid"] is True and r["crossover_V0"] > r["V0"]


# --------------------------------------------------------------------------- verify
def test_verify_on_a_user_plant_judges_its_claims(tmp_path, capsys):
    d = _json(capsys, ["verify", PENDULUM, "--json", "--out", str(tmp_path), "-q",
                       "--only", "remark2,lemma1,theorem1.reaching"])
    verdicts = {c["id"]: c["verdict"] for c in d["claims"]}
    assert verdicts == {"remark2": "holds", "lemma1": "holds under",
                        "theorem1.reaching": "holds"}
    assert d["environment"]["subject"]["name"] == "pendulum"
    assert (tmp_path / "ledger.json").exists() and (tmp_path / "ledger.md").exists()


def test_remark3_on_a_user_plant_scans_that_plant_s_gains(tmp_path, capsys):
    # Its evidence quoted Example 2's gain scan on every user plant's ledger.
    d = _json(capsys, ["verify", PENDULUM, "--json", "--out", str(tmp_path), "-q",
                       "--only", "remark3"])
    (claim,) = d["claims"]
    assert "pendulum with k1, k2 scaled by 0.5/1/2" in claim["evidence"]
    assert "Example 2" not in claim["evidence"]
    scan = claim["ours"]["gain_scan"]
    assert [r["gain_scale"] for r in scan] == [0.5, 1.0, 2.0] and len(scan[0]["delta"]) == 1
    # Monotone max |u| over the scan, as the verdict requires of it.
    u = [r["max_abs_u"][0] for r in scan]
    assert (claim["verdict"] == "holds") == (u[0] < u[1] < u[2] and
                                            scan[0]["delta"][0] > scan[1]["delta"][0]
                                            > scan[2]["delta"][0])


def test_layers_33_35_on_a_user_plant_certify_that_plant_s_loops(tmp_path, capsys):
    # Its faces and counterexample box were Example 1's and 2's four loops on every user
    # plant's ledger ("the paper's 4 loops").
    from fvsafc.audit import traces
    from fvsafc.theory.bounds import boundary_layer

    d = _json(capsys, ["verify", PENDULUM, "--json", "--out", str(tmp_path), "-q",
                       "--only", "layers.33-35"])
    (claim,) = d["claims"]
    assert claim["verdict"] == "holds under"
    assert "pendulum's 1 loop (D observed)" in claim["evidence"]
    assert "paper" not in claim["evidence"]
    (face,) = claim["ours"]["loops"]
    assert face["example"] == "pendulum" and face["loop"] == 1
    # The face's layer is (33)-(34) at the pendulum's gains and its run's D.
    subject = study_subject(PENDULUM)
    run, ctrls = traces.subject_run(subject, 0)
    D = traces.reaching_analysis(run, ctrls, 0, tail_start=2.5)["D"]   # t_final = 5 s
    k1, k2, omega1, omega2 = traces.loop_gains(ctrls[0])[4:]
    assert face["D"] == D > 0
    assert face["delta"] == boundary_layer(D, k1, k2, omega1, omega2).delta
    # The certificate's box holds the run's states; it was |e'|, |s| <= 10 on every plant,
    # below Example 1's own |e'| = 13.4 of loop 2.
    from fvsafc.audit.analytic_claims import STATE_BOX, state_box

    assert (face["edot_max"], face["s_max"]) == state_box(run, 0)
    ex1, _ = traces.example_run("example1")
    E, S = state_box(ex1, 1)
    assert E == 1.1 * np.abs(ex1.edot[:, 1]).max() > STATE_BOX and S == STATE_BOX


def test_reaching_32_on_a_user_plant_shows_the_printed_bound_beside_its_reading(tmp_path,
                                                                               capsys):
    # The plant ledger judged (32) in N-time only and never showed (32) as printed, which the
    # paper ledger's claim of the same id tests (infinite on a loop whose e' changes sign).
    from fvsafc.audit import traces

    d = _json(capsys, ["verify", PENDULUM, "--json", "--out", str(tmp_path), "-q",
                       "--only", "reaching.32"])
    (claim,) = d["claims"]
    (printed,) = claim["ours"]["printed_32"]
    run, ctrls = traces.subject_run(study_subject(PENDULUM), 0)
    own = traces.reaching_analysis(run, ctrls, 0, tail_start=2.5)
    assert printed["bound32_paper"] == own["bound32_paper"]
    assert printed["vacuous"] == own["vacuous"]
    text = ("vacuous" if own["vacuous"] else f"{own['bound32_paper']:.4g} s")
    assert f"(32) as printed, with k1bar_min, k2bar_min: loop 1: {text}" in claim["evidence"]


def test_verify_refutes_lemma1_where_s0_lies_beyond_the_crossover(tmp_path, capsys):
    # Small reaching gains and a far initial state: V0 > V0*, where (20) is below T(V0).
    # k2/k1 = 0.01 puts V0* near 0.5 (|s0*| ~ 1); x0 = 3 starts beyond it.
    text = (Path(PENDULUM).read_text().replace("k1 = 230", "k1 = 5")
            .replace("k2 = 185", "k2 = 0.05").replace("x0 = [0.5, 0.0]", "x0 = [3.0, 0.0]")
            .replace("t_final = 5.0", "t_final = 0.2"))
    path = tmp_path / "far.toml"
    path.write_text(text)
    d = _json(capsys, ["verify", str(path), "--json", "--out", str(tmp_path), "-q",
                       "--only", "lemma1"])
    claim = d["claims"][0]
    assert claim["verdict"] == "refuted"
    ce = claim["counterexample"]
    assert ce["V0"] > ce["crossover_V0"] and ce["paper_20"] < ce["exact"]


def test_verify_refuses_a_claim_it_does_not_judge_on_a_user_plant(tmp_path, capsys):
    assert main(["verify", PENDULUM, "--only", "sim.table1", "--out", str(tmp_path)]) == 2
    assert "sim.table1" in capsys.readouterr().err


# --------------------------------------------------------------------------- delay-free
def test_a_delay_free_plant_runs_and_matches_an_ode_solution_under_the_held_control():
    subject = study_subject(DELAY_FREE)
    plant, ctrls = subject.plant(), subject.controllers()
    res = simulate(plant, ctrls, 0.5, seed=0, throw=True)
    # Integrate x'' = -x - x^3 - 0.1 x' + 0.3 cos(x) + u with u held over each period.
    x = np.array([1.0, 0.0])
    for k in range(res.t.size - 1):
        u = res.u[k, 0]
        with np.errstate(under="ignore"):
            sol = solve_ivp(lambda _, z, u=u: [z[1], -z[0] - z[0] ** 3 - 0.1 * z[1]
                                               + 0.3 * math.cos(z[0]) + u],
                            (0.0, 1e-3), x, rtol=1e-12, atol=1e-13)
        x = sol.y[:, -1]
        assert np.allclose(x, res.x[k + 1], rtol=0, atol=1e-9), k


def test_a_delay_free_plant_runs_the_same_in_the_reference_simulator():
    subject = study_subject(DELAY_FREE)
    plant, ctrls = subject.plant(), subject.controllers()
    res = simulate(plant, ctrls, 0.3, seed=1, throw=True)
    ref = reference_simulate(plant, ctrls, 0.3, seed=1)
    assert np.allclose(res.u, ref["u"], rtol=1e-12, atol=1e-12)


def test_a_negative_delay_is_still_refused():
    # By the file's check, naming the key (a run refuses it too: test_hardening_delays.py).
    text = Path(DELAY_FREE).read_text().replace('tau = ["0"]', 'tau = ["-0.1"]')
    with pytest.raises(ExperimentError, match=r"neg.toml: plant.tau: delay tau_1\(t\) must be "
                                              r">= 0, got tau_1 = -0.1 at t = 0 s"):
        parse_experiment(text, "neg.toml")


# --------------------------------------------------------------------------- the whole study
@pytest.mark.parametrize("path", [PENDULUM, DELAY_FREE])
def test_compare_on_a_user_plant_tunes_every_baseline_within_the_budget(capsys, path):
    d = _json(capsys, ["compare", path, "--seeds", "2", "--t-final", "1", "--tuning-t-final",
                       "1", "--json"])
    from fvsafc.control.registry import CONTROLLER_NAMES

    assert [r["controller"] for r in d["results"]] == list(CONTROLLER_NAMES)
    assert all(r["n_seeds"] == 2 for r in d["results"])
    for name, tuning in d["tuning"].items():
        # Every loop's max |u| of the tuning run within FVSAFC's on the same run.
        assert all(u <= b * (1 + 1e-12) for u, b in zip(tuning["max_abs_u"], tuning["budget"])), \
            name
    fvsafc = next(r for r in d["results"] if r["controller"] == "fvsafc")
    assert fvsafc["rms"][0] > 0


@pytest.mark.parametrize("path", [PENDULUM, DELAY_FREE])
def test_report_quick_writes_the_whole_study_of_a_user_plant(tmp_path, capsys, path):
    out = tmp_path / "study"
    assert main(["report", path, "--quick", "--out", str(out)]) == 0
    assert f"wrote {out / 'index.md'}" in capsys.readouterr().out
    text = (out / "index.md").read_text()
    for heading in ("## Summary", "## Plant and controller studied",
                    "## Derivation and non-singularity",
                    "## Analytic settling-time analysis", "## Closed-loop runs",
                    "### Reaching in N-time", "## Claims ledger",
                    "## Tuned baselines and ablations", "## Reproducibility"):
        assert heading in text, heading
    assert text.index("**Bottom line:**") < text.index("## Derivation")
    # Neither file states units: nothing is labelled rad; the runs are the file's seeds.
    assert "no units stated (plant.units)" in text and "| RMS e (38) |" in text
    assert "(rad)" not in text and "[rad]" not in text
    assert "2 seeds 0..1: mean [min, max]" in text
    data = json.loads((out / "data.json").read_text())
    # The page states the plant and gains it ran, as validate reads them from the file.
    assert main(["validate", path, "--json"]) == 0
    valid = json.loads(capsys.readouterr().out)
    for mine, theirs in zip(data["studied"]["loops"], valid["plant"]["per_loop"]):
        for key in ("f", "g", "tau", "d", "reference"):
            assert mine[key] == theirs[key] and f"`{theirs[key]}`" in text, key
        assert mine["gains"]["k1"] == theirs["gains"]["k1"]
    # Published from a stage: none left, and the folder lists what it wrote.
    assert not list(out.glob(".stage-*"))
    assert "index.md" in (out / ".fvsafc-files").read_text().split()
    assert data["rank"]["of"] == 7 and 1 <= data["rank"]["fvsafc"] <= 7
    assert {c for c in data["ledger"]} >= {"remark2", "lemma1", "reaching.32"}
    for name in ("lemma1_bounds.png", "run_tracking.png"):
        assert (out / "figures" / name).read_bytes()[:4] == b"\x89PNG"
    for line in text.splitlines():          # every figure the page names exists
        if line.startswith("!["):
            assert (out / line.split("](")[1].rstrip(")")).exists(), line
    if path == PENDULUM:
        _check_in_a_browser(out / "index.html", tmp_path / "study.png")
    else:   # a rerun with the same numbers leaves every file but timings.json as it was
        again = tmp_path / "again"
        assert main(["report", path, "--quick", "--out", str(again)]) == 0
        for name in ("data.json", "ledger.json", "ledger.md"):
            assert (again / name).read_bytes() == (out / name).read_bytes(), name
        strip = lambda p: p.read_text().replace(str(again), str(out))  # noqa: E731
        for name in ("index.md", "index.html"):   # the command names its own folder
            assert strip(again / name) == (out / name).read_text(), name


def _check_in_a_browser(page, shot):
    """The plant's index.html in headless Chromium: images load, tables fill, no overflow."""
    from test_html_report import _browser

    browser = _browser()
    try:
        browser.get(page.as_uri())
        images = browser.execute_script(
            "return Array.from(document.images).map(i => [i.complete, i.naturalWidth]);")
        assert len(images) >= 6 and all(done and w > 0 for done, w in images), images
        rows = browser.execute_script(
            "return Array.from(document.querySelectorAll('table')).map("
            "t => t.tBodies.length ? t.tBodies[0].rows.length : 0);")
        assert len(rows) >= 5 and all(n > 0 for n in rows), rows
        width = browser.execute_script("return [document.documentElement.scrollWidth, "
                                       "document.documentElement.clientWidth];")
        assert width[0] <= width[1], width
        # No word is broken across lines in a narrow column ("lo / o / p", "2.731e / +04").
        lines = browser.execute_script(
            "return Array.from(document.querySelectorAll('th, td')).filter("
            "c => c.textContent.trim() && !/\\s/.test(c.textContent.trim())).map(c => {"
            "const r = document.createRange(); r.selectNodeContents(c);"
            "const em = parseFloat(getComputedStyle(c).fontSize);"
            "return [c.textContent.trim(), r.getBoundingClientRect().height / em]; });")
        # One line is about 1.45 em high (the page's line height), two are about 2.9 em.
        assert lines and all(h < 2.0 for _, h in lines), [x for x in lines if x[1] >= 2.0]
        text = browser.find_element("tag name", "body").text
        assert text.index("Bottom line") < text.index("Derivation and non-singularity")
        assert browser.save_screenshot(str(shot))
    finally:
        browser.quit()


@pytest.mark.parametrize("path", [PENDULUM, DELAY_FREE])
def test_sweep_of_a_user_plant_runs_its_cases(tmp_path, capsys, path):
    text = Path(path).read_text().replace("t_final = 5.0", "t_final = 0.5")
    text += ("\n[sweep]\nseeds = 4\n[sweep.grid]\n"
             "'controller.k1' = [100.0, 200.0, 300.0, 400.0, 500.0]\n")
    f = tmp_path / "sweep.toml"
    f.write_text(text)
    d = _json(capsys, ["sweep", str(f), "--limit", "20", "--store", str(tmp_path / "s.sqlite"),
                       "--json"])
    assert d["cases_done"] == 20 and d["cases_total"] == 20


@pytest.mark.parametrize("path", [PENDULUM, COUPLED, DELAY_FREE])
def test_simulate_bound_and_verify_on_each_user_plant(tmp_path, capsys, path):
    sim = _json(capsys, ["simulate", path, "--t-final", "0.5", "--json"])
    n = sim["cases_in_sweep"] and len(sim["loops"])
    assert sim["success"] and len(sim["rms"]) == n and all(r["gains"] for r in sim["loops"])
    assert len(sim["reaching"]) == n
    b = _json(capsys, ["bound", path, "--json"])
    assert len(b["loops"]) == n and all(r["exact"] > 0 for r in b["loops"])
    v = _json(capsys, ["verify", path, "--json", "-q", "--out", str(tmp_path),
                       "--only", "remark2,theorem1.bounded"])
    assert {c["id"]: c["verdict"] for c in v["claims"]} == {"remark2": "holds",
                                                            "theorem1.bounded": "holds"}


def test_a_study_says_what_it_takes_from_a_file_that_is_not_its_own_controller(tmp_path):
    # A file of another FVSAFC-family kind and with a sweep: the study's subject is FVSAFC (15)
    # with the file's gains of its first case; before, the report called that "the file's
    # gains" without a word about the kind (k = 40 appeared nowhere) or the case.
    text = Path(PENDULUM).read_text()
    assert "[sweep" not in text and text.count('kind = "fvsafc"\n') == 1
    text = text.replace('kind = "fvsafc"\n', 'kind = "fvsafc-linear-reach"\nk = 40\n')
    text += '\n[sweep]\nseeds = 3\n[sweep.grid]\n"controller.k2" = [150.0, 250.0]\n'
    path = tmp_path / "lr.toml"
    path.write_text(text)
    subject = study_subject(str(path))
    note = subject.subject_note
    assert "the file's controller kind is fvsafc-linear-reach (k = 40 in loop 1)" in note
    assert "compared as a baseline" in note
    assert "a sweep of 6 cases: the study takes its first case (case seed 0, " \
           "controller.k2 = 150)" in note
    assert study_subject(PENDULUM).subject_note == ""


def test_reaching_32_of_a_run_that_starts_inside_its_layer_is_vacuous(tmp_path, capsys):
    # x(0) on the reference: s(0) = 0 lies in every layer, theta(t_r)/T is 0/0 and the
    # evidence read "0/0 = nan"; the claim holds only vacuously and says so.
    path = tmp_path / "on_reference.toml"
    path.write_text(Path(PENDULUM).read_text().replace("x0 = [0.5, 0.0]", "x0 = [0.0, 0.25]")
                    .replace("t_final = 5.0", "t_final = 2.0"))
    d = _json(capsys, ["verify", str(path), "--json", "--only", "reaching.32"])
    (claim,) = d["claims"]
    assert claim["verdict"] == "holds under" and claim["condition"].startswith("vacuously")
    assert "already lies in its layer" in claim["evidence"] and "nan" not in claim["evidence"]
    assert "loop 1: not exercised" in claim["evidence"]
