"""Claims ledger: every claim of the paper with an executable verdict.

Each entry of :data:`CLAIMS` names a claim of Montazeri et al. (2022) in one line, where it
stands in the paper, and a builder that runs the checks of :mod:`fvsafc.audit` (and the
proof scripts in ``proofs/``) and returns the verdict with its evidence:

- ``proved`` -- symbolically (a proof certificate passed);
- ``holds`` -- on N cases (sampled properties, interval boxes, simulated runs);
- ``holds under`` -- only with an extra condition, named in ``condition``;
- ``refuted`` -- with the (shrunk) counterexample;
- ``not reproduced`` -- a simulation number of the paper, with ours beside it.

A builder that raises gives the verdict ``error``: a broken check, not a finding. The ledger
is written as JSON (machine-readable, :data:`SCHEMA`) and as a Markdown table
(:func:`ledger_markdown`); :func:`ledger_markdown_section` is the table as a section of the
study report.
"""

from __future__ import annotations

import functools
import json
import platform
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fvsafc.audit import boundary_layers, interval, properties, settling_time, strategies, traces
from fvsafc.common.files import write_text_atomic
from fvsafc.common.formatting import fmt
from fvsafc.common.jsonsafe import json_safe

__all__ = ["VERDICTS", "SCHEMA", "Claim", "ClaimSpec", "Ledger", "CLAIMS", "claim_ids", "build_ledger", "write_ledger", "ledger_markdown", "ledger_markdown_section"]

#: Evidence numbers: a missing value reads n/a.
_fmt = functools.partial(fmt, none="n/a")

#: Verdicts a claim may receive; ``error`` marks a check that could not run.
VERDICTS = ("proved", "holds", "holds under", "refuted", "not reproduced")
#: Schema tag of the JSON ledger.
SCHEMA = "fvsafc-claims-ledger/1"
#: Keys of every claim in the JSON ledger.
CLAIM_KEYS = ("id", "reference", "claim", "verdict", "condition", "evidence", "command", "test",
              "n_cases", "paper", "ours", "counterexample", "certificates", "checks", "seconds",
              "error")


@dataclass
class Claim:
    """One ledger entry.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``lemma1``.
    reference : str
        Where the claim stands in the paper.
    claim : str
        The claim in one line.
    verdict : str
        One of :data:`VERDICTS`, or ``error``.
    condition : str
        The extra condition of a ``holds under`` verdict.
    evidence : str
        The evidence in one line, with numbers.
    command : str
        Shell command that reproduces the verdict.
    test : str
        The property tests that assert it.
    n_cases : int
        Examples, boxes or runs behind the verdict.
    paper, ours : dict or None
        The paper's numbers and ours (simulation claims).
    counterexample : dict or None
    certificates : list of dict
        Interval certificates and proof certificates (summaries).
    checks : list of dict
        :class:`fvsafc.audit.strategies.CheckResult` records.
    seconds : float
    error : str
        Traceback tail when the verdict is ``error``.
    """

    id: str
    reference: str
    claim: str
    verdict: str
    condition: str = ""
    evidence: str = ""
    command: str = ""
    test: str = ""
    n_cases: int = 0
    paper: dict | None = None
    ours: dict | None = None
    counterexample: dict | None = None
    certificates: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    seconds: float = 0.0
    error: str = ""

    def as_dict(self) -> dict:
        return json_safe(asdict(self))


@dataclass
class _Outcome:
    verdict: str
    evidence: str
    n_cases: int = 0
    condition: str = ""
    paper: dict | None = None
    ours: dict | None = None
    counterexample: dict | None = None
    certificates: list = field(default_factory=list)
    checks: list = field(default_factory=list)


@dataclass(frozen=True)
class ClaimSpec:
    """A claim and the function that judges it: ``build(context) -> _Outcome``."""

    id: str
    reference: str
    claim: str
    build: Callable
    test: str = ""


@dataclass
class Ledger:
    """The built ledger: claims in paper order, the profile and the environment."""

    profile: str
    claims: list[Claim]
    seconds: float = 0.0
    environment: dict = field(default_factory=dict)

    @property
    def errors(self) -> list[Claim]:
        return [c for c in self.claims if c.verdict == "error"]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self.claims:
            out[c.verdict] = out.get(c.verdict, 0) + 1
        return out

    def as_dict(self) -> dict:
        return {"schema": SCHEMA, "profile": self.profile,
                "generated_by": f"fvsafc verify --profile {self.profile}",
                "environment": self.environment, "seconds": self.seconds,
                "counts": self.counts(), "claims": [c.as_dict() for c in self.claims]}

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), indent=1, sort_keys=False)


# ============================================================================= context
class _Context:
    """Shared state of one ledger build: the profile and cached proofs."""

    def __init__(self, profile: strategies.Profile):
        self.profile = profile
        self._proofs: dict | None = None

    def proof(self, name: str):
        """The certificate of ``proofs/<name>.py`` (None if there is no such proof)."""
        if self._proofs is None:
            from fvsafc.audit.proof_runner import proof_names, run_proofs

            self._proofs = dict(run_proofs(proof_names()))
        return self._proofs.get(name)

    def prop(self, name, strategy, check, **kw) -> strategies.CheckResult:
        return strategies.run_property(name, strategy, check, n=self.profile.max_examples, **kw)


def _cert_record(cert) -> dict:
    return {"kind": "proof", "claim": cert.claim, "verdict": cert.verdict,
            "passed": cert.passed, "summary": cert.summary,
            "steps": f"{sum(s.ok for s in cert.steps)}/{len(cert.steps)}"}


def _ivc_record(ic: interval.IntervalCertificate) -> dict:
    return {"kind": "interval", "statement": ic.statement, "certified": ic.certified,
            "summary": ic.summary(), **json_safe(
                {k: v for k, v in ic.as_dict().items() if k != "statement"})}



def _proof_note(ctx: _Context, name: str, certs: list) -> str:
    cert = ctx.proof(name)
    if cert is None:
        return ""
    certs.append(_cert_record(cert))
    status = "passed" if cert.passed else "FAILED"
    return f"; proofs/{name}.py {status} ({cert.verdict})"


# ============================================================================= builders
def _runs(ctx: _Context):
    """The closed-loop runs of the boundedness claim: (label, run, controllers)."""
    out = []
    for seed in ctx.profile.seeds:
        for variant in ("nominal", "varying", "step"):
            run, ctrls = traces.example_run("example1", variant, seed)
            out.append((f"example1-{variant} seed {seed}", run, ctrls))
        run, ctrls = traces.example_run("example2", "nominal", seed)
        out.append((f"example2 seed {seed}", run, ctrls))
    return out


def _theorem1_bounded(ctx: _Context) -> _Outcome:
    import numpy as np

    rows = []
    for label, run, _ in _runs(ctx):
        rows.append({"run": label, "max_abs_x": float(np.abs(run.x).max()),
                     "max_abs_u": float(np.abs(run.u).max()),
                     "max_v_norm": float(run.v_norm.max()),
                     "finite": bool(np.isfinite(run.x).all() and np.isfinite(run.u).all())})
    n = len(rows)
    batch_note = ""
    if ctx.profile.batch:
        from fvsafc.examples.paper import get_example
        from fvsafc.simulation.simulator import simulate_batch

        rng = np.random.default_rng(0)
        diverged = total = 0
        for name in ("example1", "example2"):
            plant, ctrls = get_example(name)
            B = ctx.profile.batch
            x0 = np.array(plant.x0) + rng.uniform(-0.2, 0.2, (B, plant.n_states))
            w = rng.uniform(0, 1, (B, plant.n_loops, 2, ctrls[0].basis_f.n_rules))
            res = simulate_batch(plant, ctrls, x0, w, 10.0)
            diverged += int(res.diverged.sum())
            total += B
        n += total
        batch_note = f"; perturbed x0 (+-0.2) and weights: {total - diverged}/{total} bounded"
        rows.append({"batch": total, "diverged": diverged})
    ok = all(r.get("finite", True) for r in rows) and all(r.get("diverged", 0) == 0 for r in rows)
    worst_x = max(r["max_abs_x"] for r in rows if "max_abs_x" in r)
    worst_u = max(r["max_abs_u"] for r in rows if "max_abs_u" in r)
    worst_v = max(r["max_v_norm"] for r in rows if "max_v_norm" in r)
    evidence = (f"{n} runs of 10 s (Examples 1 nominal/varying/step, 2; seeds "
                f"{list(ctx.profile.seeds)}) stay bounded: max |x| = {worst_x:.3g}, "
                f"max |u| = {worst_u:.3g}, max |v| = {worst_v:.3g}{batch_note}. Simulation "
                "evidence only: the proof's V1' < 0 holds only while |eps| > |eps*|")
    return _Outcome("holds" if ok else "refuted", evidence, n, ours={"runs": rows})


def _theorem1_reaching(ctx: _Context) -> _Outcome:
    rows = []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", ctx.profile.seeds[0])
        for i in range(len(ctrls)):
            ra = traces.reaching_analysis(run, ctrls, i)
            rows.append({"example": name, **ra})
    reached = all(r["reached"] for r in rows)
    times = ", ".join(f"{r['example'][-1]}.{r['loop']}: {_fmt(r['t_reach'])} s "
                      f"(delta {_fmt(r['delta'], 3)})" for r in rows)
    evidence = (f"|s| <= delta of (33)-(34) (D = sup |Delta| over t >= 5 s) is reached on "
                f"{sum(r['reached'] for r in rows)}/{len(rows)} loops (example.loop: {times}); "
                "the time bound (32) itself: see claim reaching.32")
    return _Outcome("holds" if reached else "refuted", evidence, len(rows), ours={"loops": rows})


def _reaching_bound32(ctx: _Context) -> _Outcome:
    from fvsafc.theory import bounds

    rows, pure = [], []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", ctx.profile.seeds[0])
        for i, c in enumerate(ctrls):
            ra = traces.reaching_analysis(run, ctrls, i)
            rows.append({"example": name, **ra})
            # The pure reaching law from the same s0 (k1bar = k1, k2bar = k2: N = 1, Delta = 0).
            k1, k2, w1, w2 = c.reaching_params
            s0 = ra["s0"]
            b = bounds.reaching_betas(k1, k2, w1, w2)
            V0 = 0.5 * s0 ** 2
            t_sim = settling_time.simulate_reaching(s0, k1, k2, w1, w2)
            P = float(bounds.settling_time_paper(V0, *b))
            pure.append({"example": name, "loop": i + 1, "s0": s0, "V0": V0, "simulated": t_sim,
                         "paper_32": P, "crossover_V0": float(bounds.crossover_V0(*b)),
                         "bound_holds": bool(t_sim <= P)})
    vacuous = [r for r in rows if r["vacuous"]]
    crossing = [r for r in rows if r["edot_sign_changes"]]
    negative = [r for r in rows if not r["edot_sign_changes"] and r["k1bar_min"] <= 0]
    broken = [p for p in pure if not p["bound_holds"]]
    parts = [f"closed loop: (32) is infinite on {len(vacuous)}/{len(rows)} loops -- e' changes "
             f"sign before reaching on {len(crossing)} (so k1bar_min = k2bar_min = 0 there)"]
    if negative:
        parts.append(f"k1bar < 0 on {len(negative)} (min "
                     f"{min(r['k1bar_min'] for r in negative):.3g}: the condition of (30) fails)")
    parts.append("with the sampled minima instead, (32) as printed gives "
                 + ", ".join(f"{_fmt(r['bound32_paper_sampled'], inf='inf')} s vs t_r "
                             f"{_fmt(r['t_reach'])} s"
                             for r in rows))
    if broken:
        p = broken[0]
        ce = {**p, "note": "pure reaching law s' = -k1 sig(s)^w1 - k2 sig(s)^w2 of the loop"}
        parts.append(f"pure law from the loops' s0: (32) < simulated reaching time on "
                     f"{len(broken)}/{len(pure)} loops")
        return _Outcome("refuted", "; ".join(parts), len(rows) + len(pure), counterexample=ce,
                        ours={"closed_loop": rows, "pure_law": pure})
    parts.append(f"pure law from the loops' s0: (32) >= simulated time on all {len(pure)} "
                 f"(V0 below V0*); it fails above V0* (claim lemma1)")
    if vacuous:
        return _Outcome("holds under", "; ".join(parts), len(rows) + len(pure),
                        condition="k1bar_min > 0 and k2bar_min > 0 (e' keeps its sign and "
                                  "k1 > |Delta|/|s|^w1 while reaching) and V0 <= V0*; as stated "
                                  "(32) is vacuous on the paper's examples",
                        ours={"closed_loop": rows, "pure_law": pure})
    return _Outcome("holds", "; ".join(parts), len(rows) + len(pure),
                    ours={"closed_loop": rows, "pure_law": pure})


def _theorem1_weights(ctx: _Context) -> _Outcome:
    import numpy as np

    seed = ctx.profile.seeds[0]
    run_a, _ = traces.example_run("example1", "nominal", seed)
    run_b, _ = traces.example_run("example1", "nominal", seed + 1)
    rows = []
    for i in range(2):
        sp_ = traces.estimate_spread(run_a, run_b, i)
        eps = np.abs(run_a.eps[:, i])
        sp_["mean_abs_eps_first_s"] = float(eps[run_a.t < 1.0].mean())
        sp_["mean_abs_eps_last_s"] = float(eps[run_a.t >= run_a.t[-1] - 1.0].mean())
        rows.append(sp_)
    converged = all(r["gap_end"] < 0.1 * r["gap_start"] for r in rows)
    evidence = ("Example 1, seeds %d and %d (different initial weights): the gap between their "
                "estimates fhat + ghat goes from %s; |v| changes by %s over 10 s; mean |eps| "
                "first/last second: %s" % (
                    seed, seed + 1,
                    ", ".join(f"{r['gap_start']:.3g} to {r['gap_end']:.3g}" for r in rows),
                    ", ".join(f"{100 * r['v_norm_rel_change']:.2g} %" for r in rows),
                    ", ".join(f"{r['mean_abs_eps_first_s']:.3g}/{r['mean_abs_eps_last_s']:.3g}"
                              for r in rows)))
    if converged:
        return _Outcome("holds", evidence, 2, ours={"loops": rows})
    return _Outcome("not reproduced", evidence + ". The proof needs v* constant and only "
                    "bounds |eps| by |eps*|; no convergence of v to a common v* is seen", 2,
                    paper={"claim": "v1 -> v1*, v2 -> v2* with a fast convergence rate"},
                    ours={"loops": rows})


def _lemma1(ctx: _Context) -> _Outcome:
    checks = [ctx.prop("simulated settling time of V' = -b1 V^a - b2 V^b equals T(V0) to 1e-6",
                       strategies.lemma1_cases(), settling_time.check_lemma1_exact),
              ctx.prop("V' <= -b1 V^a - b2 V^b (extra -gamma V) settles no later than T(V0)",
                       strategies.dominated_cases(), settling_time.check_lemma1_dominated)]
    ref = settling_time.refute_lemma1_paper(ctx.profile.search_examples)
    checks.append(ref)
    certs: list = []
    note = _proof_note(ctx, "lemma1", certs)
    n = sum(c.n_cases for c in checks)
    corrected = all(c.holds for c in checks[:2])
    base = (f"corrected T(V0) = int_0^V0 dV/(b1 V^a + b2 V^b): {checks[0].summary}; "
            f"dominated systems: {checks[1].summary}{note}")
    if not ref.holds:
        return _Outcome("refuted", f"{ref.summary}; {base}", n,
                        counterexample=ref.counterexample, certificates=certs,
                        checks=[c.as_dict() for c in checks])
    verdict = "holds" if corrected else "refuted"
    return _Outcome(verdict, f"no counterexample to (20) found; {base}", n, certificates=certs,
                    checks=[c.as_dict() for c in checks])


def _lemma2(ctx: _Context) -> _Outcome:
    check = ctx.prop("(sum a^2)^p <= (sum a^p)^2, equality iff <= 1 nonzero a_i or p = 2",
                     strategies.lemma2_cases(), properties.check_lemma2)
    mb = ctx.profile.max_boxes
    ics = [interval.certify_lemma2(n, max_boxes=mb) for n in ctx.profile.lemma2_sizes]
    strict_sizes = (2,) if ctx.profile.name == "ci" else (2, 3)
    ics += [interval.certify_lemma2(n, x_range=(0.05, 1.0), p_range=(0.05, 1.95), strict=True,
                              max_boxes=max(mb, 30000)) for n in strict_sizes]
    contrast = interval.certify_lemma2(2, p_range=(2.0, 2.5), max_boxes=mb)
    identities = interval.lemma2_reduction_holds(3)
    certs = [_ivc_record(ic) for ic in ics + [contrast]]
    note = _proof_note(ctx, "lemma2", certs)
    ok = check.holds and all(ic.certified for ic in ics) and identities
    n_boxes = sum(ic.boxes for ic in ics)
    n_plain = len(ctx.profile.lemma2_sizes)
    cert_txt = "; ".join(f"n = {len(ic.variables)}: {ic.summary()}" for ic in ics[:n_plain])
    cert_txt += "; strict '>' away from the equality set (x in [0.05, 1], p in [0.05, 1.95]) " \
        + "; ".join(f"n = {len(ic.variables)}: {ic.summary()}" for ic in ics[n_plain:])
    evidence = (f"non-strict form: interval branch and bound on a = (1, x_2..x_n), x in [0,1], "
                f"p in [0,2] (reduction F(t a) = t^(2p) F(a), F(p=2) = 0 checked by sympy: "
                f"{identities}) -- {cert_txt}; p in [2, 2.5] gives a {contrast.summary()}; "
                f"sampled: {check.summary}{note}")
    if not ok:
        return _Outcome("refuted", evidence, check.n_cases + n_boxes,
                        counterexample=check.counterexample, certificates=certs,
                        checks=[check.as_dict()])
    return _Outcome("holds under", evidence, check.n_cases + n_boxes,
                    condition="at least two nonzero a_i and p < 2 for the strict '<' "
                              "(with one nonzero a_i, e.g. n = 1, or p = 2 both sides are equal); "
                              "'<=' holds for all a_i >= 0, 0 < p <= 2",
                    counterexample={"a": [1.0], "p": 1.0, "lhs": 1.0, "rhs": 1.0,
                                    "note": "equality, so the strict form fails"},
                    certificates=certs, checks=[check.as_dict()])


def _remark1(ctx: _Context) -> _Outcome:
    check = ctx.prop("(27) equals d v_i'/d v_i of (14) by finite differences; |J| grows as "
                     "|eps| halves", strategies.adaptive_cases(), properties.check_jacobian)
    certs: list = []
    note = _proof_note(ctx, "remark1_jacobian", certs)
    cert = ctx.proof("remark1_jacobian")
    evidence = (f"derived Jacobian of (14) equals (27) and d|J|/d|eps| < 0, so |J| -> oo as "
                f"eps -> 0 ((14) is not Lipschitz at eps = 0: no Jacobian there){note}; "
                f"sampled: {check.summary}")
    if not check.holds:
        return _Outcome("refuted", evidence, check.n_cases, counterexample=check.counterexample,
                        certificates=certs, checks=[check.as_dict()])
    verdict = "proved" if cert is not None and cert.passed else "holds"
    return _Outcome(verdict, evidence, check.n_cases, condition="eps != 0",
                    certificates=certs, checks=[check.as_dict()])


def _remark2(ctx: _Context) -> _Outcome:
    nons = ctx.prop("u of (15) finite on finite states (zeros included)", strategies.law_cases(),
                    properties.check_nonsingular)
    hold = ctx.prop("|u(z+h) - u(z)| <= C |h|^r, r = min(1, mu1-1, 2-mu2, omega2)",
                    strategies.holder_cases(), properties.check_holder)
    tsm = properties.find_terminal_singularity(ctx.profile.search_examples)
    mu2 = properties.find_mu2_singularity(ctx.profile.search_examples)
    certs: list = []
    note = _proof_note(ctx, "nonsingularity", certs)
    cert = ctx.proof("nonsingularity")
    symbolic_ok = cert is not None and cert.passed
    ok = nons.holds and hold.holds
    evidence = (f"non-singular: {nons.summary}; Hoelder: {hold.summary}{note}; contrasts "
                f"(found and shrunk): classic terminal law {tsm.summary}; {mu2.summary}")
    checks = [c.as_dict() for c in (nons, hold, tsm, mu2)]
    verdict = ("proved" if symbolic_ok else "holds") if ok else "refuted"
    return _Outcome(verdict, evidence, nons.n_cases + hold.n_cases,
                    counterexample=None if ok else (nons.counterexample or hold.counterexample),
                    certificates=certs, checks=checks)


def _remark3(ctx: _Context) -> _Outcome:
    check = ctx.prop("delta of (33)-(34) does not grow with k1 or k2, falls when both grow; "
                     "delta_sharp <= delta", strategies.layer_cases(), boundary_layers.check_layer_monotone)
    rows = []
    for scale in (0.5, 1.0, 2.0):
        run, ctrls = traces.example_run("example2", "nominal", ctx.profile.seeds[0], scale)
        deltas = [traces.reaching_analysis(run, ctrls, i)["delta"] for i in range(2)]
        rows.append({"gain_scale": scale, "max_abs_u": list(run.metrics.max_abs_u),
                     "delta": deltas})
    mono_u = all(rows[j]["max_abs_u"][i] < rows[j + 1]["max_abs_u"][i]
                 for j in range(len(rows) - 1) for i in range(2))
    mono_d = all(rows[j]["delta"][i] > rows[j + 1]["delta"][i]
                 for j in range(len(rows) - 1) for i in range(2))
    evidence = (f"{check.summary}; Example 2 with k1, k2 scaled by 0.5/1/2: max |u| = "
                + "; ".join(f"{', '.join(f'{u:.4g}' for u in r['max_abs_u'])}" for r in rows)
                + " and delta (observed D) = "
                + "; ".join(f"{', '.join(f'{d:.3g}' for d in r['delta'])}" for r in rows))
    ok = check.holds and mono_u and mono_d
    return _Outcome("holds" if ok else "refuted", evidence, check.n_cases + len(rows),
                    ours={"gain_scan": rows}, counterexample=check.counterexample,
                    checks=[check.as_dict()])


def _layers_outside(ctx: _Context) -> _Outcome:
    check = ctx.prop("s s' < 0 by (22) for |s| > delta_sharp, every |Delta| <= D, e' != 0",
                     strategies.layer_cases(), boundary_layers.check_layer_outside)
    reduction = interval.boundary_layer_reduction_holds()
    ic = interval.certify_boundary_layer(max_boxes=ctx.profile.max_boxes)
    certs = [_ivc_record(ic)]
    faces = []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", ctx.profile.seeds[0])
        for i, c in enumerate(ctrls):
            D = traces.reaching_analysis(run, ctrls, i)["D"]
            res = interval.certify_layer_state_space(traces.loop_gains(c), D, max_boxes=ctx.profile.max_boxes)
            for q in res["quadrants"]:
                certs.append(_ivc_record(q))
            certs.append(_ivc_record(res["edot_zero"]))
            faces.append({"example": name, "loop": i + 1, "D": D, "delta": res["delta"],
                          "quadrants_certified": all(q.certified for q in res["quadrants"]),
                          "quadrant_boxes": sum(q.boxes for q in res["quadrants"]),
                          "edot_zero_counterexample": res["edot_zero"].counterexample})
    note = _proof_note(ctx, "boundary_layers", certs)
    n_boxes = ic.boxes + sum(f["quadrant_boxes"] for f in faces)
    ok = check.holds and reduction and ic.certified and all(f["quadrants_certified"]
                                                            for f in faces)
    face = faces[0]["edot_zero_counterexample"]
    evidence = (f"normalised margin g = k1 r^w1/D + k2 r^w2/D - 1 > 0 for r >= delta "
                f"(reduction checked by sympy: {reduction}): {ic.summary()} over omega1 in "
                f"[1,3], omega2 in [0,1], |ln(delta2/delta1)| <= 50; the paper's 4 loops "
                f"(D observed): s s' < 0 certified for 1e-3 <= |e'| <= 10, delta (1 + 1e-3) <= "
                f"|s| <= 10 in {sum(f['quadrant_boxes'] for f in faces)} boxes; on e' = 0 the "
                f"enclosure of s s' is [0, 0] (counterexample box); sampled: {check.summary}{note}")
    if not ok:
        return _Outcome("refuted", evidence, check.n_cases + n_boxes,
                        counterexample=check.counterexample, certificates=certs,
                        checks=[check.as_dict()], ours={"loops": faces})
    return _Outcome("holds under", evidence, check.n_cases + n_boxes,
                    condition="e' != 0: by (22) s' = 0 wherever e' = 0, whatever s, so s s' < 0 "
                              "fails there (the reaching argument has no decrease on e' = 0)",
                    counterexample={"edot": 0.0, "box": face, "s_sdot": 0.0},
                    certificates=certs, checks=[check.as_dict()], ours={"loops": faces})


def _layers_inside(ctx: _Context) -> _Outcome:
    check = ctx.prop("inside |s| <= delta: e e' < 0 beyond e_sharp, |e| reaches e_sharp <= (36) "
                     "by T_b, |e| <= (36) gives |e'| <= (37)", strategies.reduced_cases(),
                     boundary_layers.check_reduced_dynamics)
    return _Outcome("holds" if check.holds else "refuted",
                    f"reduced dynamics e' from (2) with s(t) = theta delta cos(nu t + phase), "
                    f"|theta| <= 1, simulated: {check.summary}", check.n_cases,
                    counterexample=check.counterexample, checks=[check.as_dict()])


def _surface_attractor(ctx: _Context) -> _Outcome:
    check = ctx.prop("on s = 0, e reaches 0 in finite time, by the bound T_b",
                     strategies.reduced_cases().map(lambda c: (c[0], 0.0, 0.0, 0.0, 0.0, c[5])),
                     boundary_layers.check_surface_attractor)
    worst = check.numbers.get("worst", {}).get("T_b", float("nan"))
    return _Outcome("holds" if check.holds else "refuted",
                    f"on s = 0, e' = -sig((e + sigma1 sig(e)^mu1)/sigma2)^(1/mu2), 1/mu2 < 1: "
                    f"simulated arrival no later than the finite bound T_b on "
                    f"{check.n_cases} examples (largest T_b {worst:.3g} s: as mu2 -> 1 the "
                    f"attractor is only just finite-time)", check.n_cases,
                    counterexample=check.counterexample, checks=[check.as_dict()])


def _layers_closed_loop(ctx: _Context) -> _Outcome:
    rows = []
    seed = ctx.profile.seeds[0]
    for name, variant in (("example1", "nominal"), ("example1", "varying"),
                          ("example1", "step"), ("example2", "nominal")):
        run, ctrls = traces.example_run(name, variant, seed)
        for i in range(2):
            rows.append({"run": f"{name}-{variant}", **traces.layer_invariance(run, ctrls, i)})
    const_ok = all(r["holds_constant_D"] for r in rows)
    w_ratio = max(r.get("window_s_ratio", 0.0) for r in rows)
    w_e = max(max(r.get("window_e_ratio", 0.0), r.get("window_edot_ratio", 0.0)) for r in rows)
    w_frac = min(r.get("window_s_fraction", 1.0) for r in rows)
    evidence = (f"{len(rows)} loop runs; with D = sup |Delta| over t >= 5 s, from entry on: max "
                f"|s|/delta = {max(r['s_ratio'] for r in rows):.3g}, max |e|/(36) = "
                f"{max(r['e_ratio'] for r in rows):.3g}, max |e'|/(37) = "
                f"{max(r['edot_ratio'] for r in rows):.3g}; with a 1 s trailing window from "
                f"t_r + 1 s: max |s|/delta(t) = {w_ratio:.4g} (inside on >= {100 * w_frac:.2f} % "
                f"of samples), max |e|/(36), |e'|/(37) = {w_e:.3g}")
    if not const_ok:
        bad = next(r for r in rows if not r["holds_constant_D"])
        return _Outcome("refuted", evidence, len(rows), counterexample=bad, ours={"loops": rows})
    if w_ratio <= 1.0 and w_e <= 1.0:
        return _Outcome("holds", evidence, len(rows), ours={"loops": rows})
    return _Outcome("holds under", evidence, len(rows), ours={"loops": rows},
                    condition=f"delta from sup |Delta| over the whole time after entry; from "
                              f"a 1 s trailing window |s| leaves delta(t) by up to a factor "
                              f"{w_ratio:.4g}")


def _law22(ctx: _Context) -> _Outcome:
    certs: list = []
    note = _proof_note(ctx, "control_law", certs)
    cert = ctx.proof("control_law")
    if cert is None:
        raise RuntimeError("proofs/control_law.py not found")
    return _Outcome("proved" if cert.passed else "refuted",
                    f"{cert.summary}{note}", len(cert.steps), certificates=certs)


def _sim_chattering(ctx: _Context) -> _Outcome:
    seed = ctx.profile.seeds[0]
    rows = []
    for name in ("example1", "example2"):
        run, ctrls = traces.example_run(name, "nominal", seed)
        base, _ = traces.example_run(name, "nominal", seed, 1.0, "sgn")
        for i in range(2):
            ours = traces.chattering(run.u[:, i], run.t)
            ref = traces.chattering(base.u[:, i], base.t)
            ueq = traces.chattering(traces.equivalent_control(run, ctrls, i), run.t)
            rows.append({"example": name, "loop": i + 1, "fvsafc": ours, "sgn_smc": ref,
                         "equivalent_control": ueq,
                         "hf_ratio_to_sgn": ours["hf_rms"] / ref["hf_rms"]})
    ex1 = [r for r in rows if r["example"] == "example1"]
    ok = all(r["hf_ratio_to_sgn"] <= 0.05 for r in ex1)
    evidence = ("t >= 5 s, high-frequency RMS of u (u minus its 20 ms moving average), FVSAFC "
                "vs linear SMC with sgn (c = 10, K = 20) on the same plant: " + "; ".join(
                    f"{r['example'][-1]}.{r['loop']}: {r['fvsafc']['hf_rms']:.3g} vs "
                    f"{r['sgn_smc']['hf_rms']:.3g} ({r['fvsafc']['reversals_per_s']:.0f} vs "
                    f"{r['sgn_smc']['reversals_per_s']:.0f} reversals of du per s; u_eq "
                    f"{r['equivalent_control']['hf_rms']:.3g})" for r in rows)
                + "; criterion: below 5 % of the sgn law's on Example 1 (Fig. 2)")
    return _Outcome("holds" if ok else "refuted", evidence, len(rows), ours={"loops": rows},
                    paper={"claim": "control signals are chattering-free (Fig. 2)"})


def _sim_overlap(ctx: _Context) -> _Outcome:
    run, _ = traces.example_run("example1", "nominal", ctx.profile.seeds[0])
    ours = [traces.overlap_time(run, i) for i in range(2)]
    ok = all(t <= 0.6 for t, _ in ours)
    evidence = ("time after which |e| stays within 2 % of the reference's range (loop 1, 2): "
                + ", ".join(f"{_fmt(t)} s (tol {tol:.3g} rad)" for t, tol in ours)
                + " vs the paper's 'about 0.4 s'; reproduced if <= 0.6 s on both loops")
    return _Outcome("holds" if ok else "not reproduced", evidence, 2,
                    paper={"overlap_s": 0.4}, ours={"overlap_s": [t for t, _ in ours],
                                                   "tolerance_rad": [tol for _, tol in ours]})


def _sim_rms(variant: str):
    def build(ctx: _Context) -> _Outcome:
        import numpy as np

        from fvsafc.examples.paper import PAPER_RMS

        paper = PAPER_RMS[variant]
        rms = np.array([traces.example_run("example1", variant, seed)[0].metrics.rms
                        for seed in ctx.profile.seeds])
        mean = rms.mean(axis=0)
        close = bool(np.all(np.abs(mean - np.array(paper)) <= 0.05 * np.array(paper)))
        evidence = (f"RMS e1, e2 = {mean[0]:.4f}, {mean[1]:.4f} rad (seeds "
                    f"{list(ctx.profile.seeds)}, eps oracle) vs the paper's {paper[0]:.4f}, "
                    f"{paper[1]:.4f}; reproduced if within 5 %")
        if variant == "step":
            from fvsafc.examples.paper import STEP_DISTURBANCE

            evidence += (f"; step +{STEP_DISTURBANCE[1][0]:g} at t = {STEP_DISTURBANCE[0]:g} s "
                         "(size and time not given in the paper)")
        return _Outcome("holds" if close else "not reproduced", evidence, len(ctx.profile.seeds),
                        paper={"rms": list(paper)}, ours={"rms": mean.tolist(),
                                                          "per_seed": rms.tolist()})
    return build


def _sim_table1(ctx: _Context) -> _Outcome:
    from fvsafc.examples.paper import DEFAULT_SPRING_K, PAPER_TABLE1

    run, _ = traces.example_run("example2", "nominal", ctx.profile.seeds[0])
    st = run.metrics.settle_time
    ours = {"e1": st["e"][0], "e1dot": st["edot"][0], "e2": st["e"][1], "e2dot": st["edot"][1]}
    ok = all(abs(ours[k] - PAPER_TABLE1[k]) <= max(0.05, 0.2 * PAPER_TABLE1[k])
             for k in PAPER_TABLE1)
    evidence = ("time to stay within 5e-3 (e1, e1', e2, e2'): ours "
                + " / ".join(_fmt(ours[k]) for k in PAPER_TABLE1) + " s vs the paper's "
                + " / ".join(f"{PAPER_TABLE1[k]:g}" for k in PAPER_TABLE1)
                + f" s (spring k = {DEFAULT_SPRING_K:g} N/m, not given in the paper; "
                  "reproduced if each within max(0.05 s, 20 %))")
    return _Outcome("holds" if ok else "not reproduced", evidence, 4, paper=dict(PAPER_TABLE1),
                    ours=ours)


def _sim_ex2_surface(ctx: _Context) -> _Outcome:
    run, _ = traces.example_run("example2", "nominal", ctx.profile.seeds[0])
    ours = list(run.metrics.settle_time["s"])
    ok = all(t <= 0.36 for t in ours)
    evidence = (f"|s| stays within 5e-3 after {', '.join(_fmt(t) for t in ours)} s (carts 1, 2) "
                "vs the paper's 0.30 s; reproduced if <= 0.36 s on both")
    return _Outcome("holds" if ok else "not reproduced", evidence, 2, paper={"s_settle_s": 0.30},
                    ours={"s_settle_s": ours})


_T = "pytest tests/test_properties.py -k "
#: Every claim of the paper, in paper order.
CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec("surface.2", "Section 2, below (4)",
              "Surface (2) has a globally finite-time stable attractor at e = 0",
              _surface_attractor, _T + "surface"),
    ClaimSpec("law.15-22", "(15), (22)",
              "Control law (15) gives the closed loop (22) of the surface (2)", _law22,
              "python proofs/control_law.py"),
    ClaimSpec("theorem1.bounded", "Theorem 1",
              "All closed-loop signals stay bounded", _theorem1_bounded, _T + "bounded"),
    ClaimSpec("theorem1.reaching", "Theorem 1; (30)-(34)",
              "|s| <= delta is reached in finite time", _theorem1_reaching,
              _T + "closed_loop_reaching"),
    ClaimSpec("theorem1.weights", "Theorem 1; (25)",
              "The weights v1, v2 converge to v1*, v2* with a fast rate", _theorem1_weights,
              "pytest tests/test_ledger.py"),
    ClaimSpec("lemma1", "Lemma 1, (16)-(20)",
              "V' <= -b1 V^w1 - b2 V^w2 settles within the bound (17)/(20)", _lemma1,
              _T + "lemma1"),
    ClaimSpec("lemma2", "Lemma 2, (21)",
              "(a1^2 + ... + an^2)^p < (a1^p + ... + an^p)^2 for positive a_i, 0 < p < 2",
              _lemma2, _T + "lemma2"),
    ClaimSpec("remark1", "Remark 1, (26)-(27)",
              "The Jacobian of (14) is (27), and it grows as eps -> 0 (faster near the minimum)",
              _remark1, _T + "jacobian"),
    ClaimSpec("reaching.32", "(31)-(32)",
              "The reaching time is bounded by (32) with k1bar_min, k2bar_min",
              _reaching_bound32, _T + "reaching"),
    ClaimSpec("layers.33-35", "(33)-(35)",
              "s s' < 0 outside |s| <= delta = min(delta1, delta2) for |Delta| <= D",
              _layers_outside, _T + "layer"),
    ClaimSpec("layers.36-37", "(35)-(37)",
              "Inside |s| <= delta, |e| and |e'| converge into (36) and (37) in finite time",
              _layers_inside, _T + "reduced"),
    ClaimSpec("layers.closed-loop", "Theorem 1; (33)-(37)",
              "After reaching, the closed loop stays in |s| <= delta and (36)-(37)",
              _layers_closed_loop, _T + "after_reaching"),
    ClaimSpec("remark2", "Remark 2",
              "u of (15) is continuous (no chattering) and has no singularity", _remark2,
              _T + "'singular or holder'"),
    ClaimSpec("remark3", "Remark 3",
              "Larger k1, k2 give a smaller layer delta and a larger control input", _remark3,
              _T + "remark3"),
    ClaimSpec("sim.chattering", "Section 3, Example 1 (Fig. 2)",
              "The control signals are chattering-free", _sim_chattering,
              "pytest tests/test_ledger.py"),
    ClaimSpec("sim.overlap", "Section 3, Example 1 (Fig. 2)",
              "Desired and actual trajectories almost overlap after about 0.4 s", _sim_overlap,
              "pytest tests/test_ledger.py"),
    ClaimSpec("sim.rms.nominal", "Section 3, Example 1 (Fig. 2), (38)",
              "RMS tracking errors 0.1152 and 0.1591 rad", _sim_rms("nominal"),
              "pytest tests/test_ledger.py"),
    ClaimSpec("sim.rms.varying", "Section 3, Example 1 (Fig. 3)",
              "RMS 0.1168 and 0.1621 rad with +-50 % time-varying coefficients",
              _sim_rms("varying"), "pytest tests/test_ledger.py"),
    ClaimSpec("sim.rms.step", "Section 3, Example 1 (Fig. 4)",
              "RMS 0.1170 and 0.1627 rad with an added step disturbance", _sim_rms("step"),
              "pytest tests/test_ledger.py"),
    ClaimSpec("sim.table1", "Section 3, Example 2, Table 1",
              "e1, e1', e2, e2' stay within 5e-3 after 0.23, 0.27, 0.30, 0.38 s", _sim_table1,
              "pytest tests/test_ledger.py"),
    ClaimSpec("sim.example2-surface", "Section 3, Example 2 (Fig. 5c)",
              "|s| <= 5e-3 is reached by t = 0.30 s", _sim_ex2_surface,
              "pytest tests/test_ledger.py"),
)


def claim_ids() -> list[str]:
    """Identifiers of every claim, in paper order."""
    return [c.id for c in CLAIMS]


# ============================================================================= build, write
def _environment(profile: strategies.Profile) -> dict:
    import importlib.metadata as md

    versions = {}
    for pkg in ("numpy", "scipy", "sympy", "mpmath", "hypothesis", "numba"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    return {"python": platform.python_version(), **versions,
            "profile": asdict(profile), "ranges": strategies.RANGES}


def build_ledger(profile: str | strategies.Profile = "ci", *, only: Iterable[str] | None = None,
                 progress: Callable[[str], None] | None = None) -> Ledger:
    """Judge every claim (or those in ``only``) and return the :class:`Ledger`.

    A claim whose checks raise gets the verdict ``error`` with the traceback tail; the other
    claims still run.
    """
    prof = strategies.get_profile(profile)
    wanted = list(only) if only else claim_ids()
    unknown = sorted(set(wanted) - set(claim_ids()))
    if unknown:
        raise ValueError(f"unknown claim id(s) {unknown}; known: {claim_ids()}")
    ctx = _Context(prof)
    claims = []
    start = time.perf_counter()
    specs = [s for s in CLAIMS if s.id in wanted]
    for k, spec in enumerate(specs, 1):
        if progress:
            progress(f"[{k}/{len(specs)}] {spec.id} ...")
        t0 = time.perf_counter()
        command = f"fvsafc verify --profile {prof.name} --only {spec.id}"
        try:
            out = spec.build(ctx)
            if out.verdict not in VERDICTS:
                raise ValueError(f"builder of {spec.id} returned verdict {out.verdict!r}")
            claim = Claim(spec.id, spec.reference, spec.claim, out.verdict, out.condition,
                          out.evidence, command, spec.test, int(out.n_cases), out.paper,
                          out.ours, out.counterexample, out.certificates, out.checks)
        except Exception as exc:  # a check that errors is reported, not a finding
            tail = "".join(traceback.format_exception(exc)[-3:])
            claim = Claim(spec.id, spec.reference, spec.claim, "error",
                          evidence=f"check raised {type(exc).__name__}: {exc}", command=command,
                          test=spec.test, error=tail)
        claim.seconds = time.perf_counter() - t0
        claims.append(claim)
        if progress:
            progress(f"[{k}/{len(specs)}] {spec.id}: {claim.verdict} ({claim.seconds:.1f} s)")
    return Ledger(prof.name, claims, time.perf_counter() - start, _environment(prof))



def write_ledger(ledger: Ledger, out: Path | str = "reports") -> tuple[Path, Path]:
    """Write ``ledger.json`` and ``ledger.md`` into ``out`` (atomically); return both paths."""
    out = Path(out)
    jpath, mpath = out / "ledger.json", out / "ledger.md"
    write_text_atomic(jpath, ledger.to_json() + "\n")
    write_text_atomic(mpath, ledger_markdown(ledger))
    return jpath, mpath


# ============================================================================= Markdown
def _claims_of(ledger) -> tuple[str, list[dict]]:
    if isinstance(ledger, Ledger):
        return ledger.profile, [c.as_dict() for c in ledger.claims]
    return ledger.get("profile", "?"), list(ledger["claims"])


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(claims: list[dict]) -> list[str]:
    lines = ["| # | claim | where | verdict | evidence | reproduce |",
             "| --- | --- | --- | --- | --- | --- |"]
    for k, c in enumerate(claims, 1):
        verdict = f"**{c['verdict']}**"
        if c.get("condition"):
            verdict += f": {c['condition']}"
        if c["verdict"] == "error":
            verdict = "**error**"
        lines.append(f"| {k} | {_cell(c['claim'])} (`{c['id']}`) | {_cell(c['reference'])} | "
                     f"{_cell(verdict)} | {_cell(c['evidence'])} | `{c['command']}` |")
    return lines


def _counterexamples(claims: list[dict]) -> list[str]:
    lines = []
    for c in claims:
        ce = c.get("counterexample")
        if ce:
            body = ", ".join(f"{k} = {v}" for k, v in ce.items() if not isinstance(v, (dict, list))
                             or k in ("box", "example", "a"))
            lines.append(f"- `{c['id']}` ({c['verdict']}): {_cell(body)}")
    return lines


def ledger_markdown_section(ledger) -> str:
    """The ledger as a Markdown section (a ``##`` heading, the table, the counterexamples).

    Accepts a :class:`Ledger` or its JSON dict, so a report can embed a stored ledger.
    """
    profile, claims = _claims_of(ledger)
    counts: dict[str, int] = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    tally = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
    lines = ["## Claims ledger", "",
             f"Every claim of the paper with an executable verdict (profile `{profile}`: "
             f"{tally}). `proved`: symbolically; `holds`: on the N cases named; `holds under`: "
             "only with the condition named; `refuted`: with the (shrunk) counterexample; "
             "`not reproduced`: ours beside the paper's. Regenerate with "
             f"`fvsafc verify --profile {profile}`.", "", *_table(claims)]
    ces = _counterexamples(claims)
    if ces:
        lines += ["", "Counterexamples:", "", *ces]
    return "\n".join(lines)


def ledger_markdown(ledger) -> str:
    """A stand-alone Markdown document of the ledger."""
    profile, claims = _claims_of(ledger)
    head = ["# Claims ledger: Montazeri et al. (2022)", "",
            f"Built by `fvsafc verify --profile {profile}`; machine-readable twin: "
            "`ledger.json`.", ""]
    body = ledger_markdown_section(ledger).split("\n", 2)[2]  # drop the '## ' heading
    return "\n".join(head) + "\n" + body + "\n"
