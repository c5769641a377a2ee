"""Claims ledger: every claim of the paper with an executable verdict.

Each entry of :data:`CLAIMS` (:mod:`fvsafc.audit.claims`) names a claim of Montazeri et al.
(2022) in one line, where it stands in the paper, and a judge that runs the checks of
:mod:`fvsafc.audit` (and the proof scripts in ``proofs/``) and returns the verdict with its
evidence:

- ``proved`` -- symbolically (a proof certificate passed);
- ``holds`` -- on N cases (sampled properties, interval boxes, simulated runs);
- ``holds under`` -- only with an extra condition, named in ``condition``;
- ``refuted`` -- with the (shrunk) counterexample;
- ``not reproduced`` -- a simulation number of the paper, with ours beside it.

A judge that raises gives the verdict ``error``: a broken check, not a finding. The ledger
is written as JSON (machine-readable, :data:`SCHEMA`) and as a Markdown table
(:func:`ledger_markdown`); :func:`ledger_markdown_section` is the table as a section of the
study report.
"""

from __future__ import annotations

import json
import platform
import shlex
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from fvsafc.audit.claims import CLAIMS
from fvsafc.audit.evidence import ClaimContext, ClaimSpec, Outcome
from fvsafc.audit.strategies import RANGES, Profile, get_profile
from fvsafc.common.files import write_text_atomic
from fvsafc.common.jsonsafe import json_safe, without_keys
from fvsafc.simulation.result import SimulationFailed

__all__ = ["VERDICTS", "SCHEMA", "CLAIM_KEYS", "FILE_CLAIM_KEYS", "Claim", "ClaimSpec", "Outcome",
           "Ledger",
           "CLAIMS", "claim_ids", "build_ledger", "write_ledger", "ledger_markdown",
           "ledger_markdown_section"]

#: Verdicts a claim may receive; ``error`` marks a check that could not run.
VERDICTS = ("proved", "holds", "holds under", "refuted", "not reproduced")
#: Schema tag of the JSON ledger.
SCHEMA = "fvsafc-claims-ledger/2"
#: Keys of every claim in the JSON ledger.
CLAIM_KEYS = ("id", "reference", "claim", "verdict", "condition", "evidence", "command", "test",
              "n_cases", "paper", "ours", "counterexample", "certificates", "checks", "seconds",
              "error")
#: The keys of a claim in ``ledger.json`` and ``fvsafc verify --json``: those of
#: :data:`CLAIM_KEYS` but the wall time (the verify command prints it), so that a rerun with
#: the same verdicts writes the same file (schema 2).
FILE_CLAIM_KEYS = tuple(k for k in CLAIM_KEYS if k != "seconds")
#: Indentation of the JSON ledger (``fvsafc verify --json`` prints the same text).
_JSON_INDENT = 1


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
        """The entry in JSON types, keys in :data:`CLAIM_KEYS` order.

        Returns
        -------
        dict
        """
        return json_safe(asdict(self))


@dataclass
class Ledger:
    """The built ledger: claims in paper order, the profile and the environment.

    Attributes
    ----------
    profile : str
        Name of the evidence profile.
    claims : list of Claim
    seconds : float
        Wall time of the build.
    environment : dict
        Python and package versions, the profile and the sampled ranges.
    """

    profile: str
    claims: list[Claim]
    seconds: float = 0.0
    environment: dict = field(default_factory=dict)

    @property
    def errors(self) -> list[Claim]:
        """The claims whose judge raised (verdict ``error``)."""
        return [c for c in self.claims if c.verdict == "error"]

    def counts(self) -> dict[str, int]:
        """Claims per verdict.

        Returns
        -------
        dict
            ``{verdict: count}`` in order of first appearance.
        """
        out: dict[str, int] = {}
        for c in self.claims:
            out[c.verdict] = out.get(c.verdict, 0) + 1
        return out

    def as_dict(self) -> dict:
        """The ledger in JSON types (schema :data:`SCHEMA`).

        Returns
        -------
        dict
        """
        return {"schema": SCHEMA, "profile": self.profile,
                "generated_by": f"fvsafc verify --profile {self.profile}",
                "environment": self.environment, "seconds": self.seconds,
                "counts": self.counts(), "claims": [c.as_dict() for c in self.claims]}

    def to_json(self) -> str:
        """The JSON text of :meth:`as_dict`, as written to ``ledger.json``.

        Returns
        -------
        str
        """
        # Without the wall times: a rerun with the same verdicts writes the same text.
        record = without_keys(self.as_dict(), ("seconds",))
        return json.dumps(json_safe(record), indent=_JSON_INDENT, sort_keys=False)


def claim_ids() -> list[str]:
    """Identifiers of every claim, in paper order.

    Returns
    -------
    list of str
    """
    return [c.id for c in CLAIMS]


# ============================================================================= build, write
def _environment(profile: Profile) -> dict:
    import importlib.metadata as md

    versions = {}
    for pkg in ("numpy", "scipy", "sympy", "mpmath", "hypothesis", "numba"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = "not installed"
    return {"python": platform.python_version(), **versions,
            "profile": asdict(profile), "ranges": RANGES}


def build_ledger(profile: str | Profile = "ci", *, only: Iterable[str] | None = None,
                 progress: Callable[[str], None] | None = None, subject=None) -> Ledger:
    """Judge every claim (or those in ``only``) and return the :class:`Ledger`.

    A claim whose checks raise gets the verdict ``error`` with the traceback tail; the other
    claims still run.

    Parameters
    ----------
    profile : str or Profile
        ``"ci"``, ``"thorough"`` or a :class:`~fvsafc.audit.strategies.Profile`.
    only : iterable of str, optional
        Claim ids to judge (default: all, in paper order).
    progress : callable, optional
        Receives one line before and after each claim.
    subject : Example, optional
        A user plant (:func:`fvsafc.experiments.subject.study_subject`): the claims are
        judged on its gains and runs (:func:`fvsafc.audit.plant_claims.plant_claims`).
        Default: the paper's ledger on its two examples.

    Returns
    -------
    Ledger

    Raises
    ------
    ValueError
        For an unknown profile or claim id.
    """
    prof = get_profile(profile)
    table = CLAIMS
    if subject is not None and not subject.builtin:
        from fvsafc.audit.plant_claims import plant_claims

        table = plant_claims(subject)
    ids = [s.id for s in table]
    wanted = list(only) if only else ids
    unknown = sorted(set(wanted) - set(ids))
    if unknown:
        raise ValueError(f"unknown claim id(s) {unknown}; known here: {ids}")
    ctx = ClaimContext(prof)
    claims = []
    start = time.perf_counter()
    specs = [s for s in table if s.id in wanted]
    for k, spec in enumerate(specs, 1):
        if progress:
            progress(f"[{k}/{len(specs)}] {spec.id} ...")
        t0 = time.perf_counter()
        target = "" if subject is None or subject.builtin else f"{subject.source} "
        command = f"fvsafc verify {target}--profile {prof.name} --only {spec.id}"
        try:
            out = spec.build(ctx)
            if out.verdict not in VERDICTS:
                raise ValueError(f"builder of {spec.id} returned verdict {out.verdict!r}")
            claim = Claim(spec.id, spec.reference, spec.claim, out.verdict, out.condition,
                          out.evidence, command, spec.test, int(out.n_cases), out.paper,
                          out.ours, out.counterexample, out.certificates, out.checks)
        except Exception as exc:  # a check that errors is reported, not a finding
            # A run of the subject that diverges (its gains, not a bug) needs no traceback.
            tail = ("" if isinstance(exc, SimulationFailed)
                    else "".join(traceback.format_exception(exc)[-3:]))
            claim = Claim(spec.id, spec.reference, spec.claim, "error",
                          evidence=f"check raised {type(exc).__name__}: {exc}", command=command,
                          test=spec.test, error=tail)
        claim.seconds = time.perf_counter() - t0
        claims.append(claim)
        if progress:
            progress(f"[{k}/{len(specs)}] {spec.id}: {claim.verdict} ({claim.seconds:.1f} s)")
    env = _environment(prof)
    if subject is not None and not subject.builtin:
        env["subject"] = {"name": subject.name, "file": subject.source,
                          "description": subject.description}
    return Ledger(prof.name, claims, time.perf_counter() - start, env)


def write_ledger(ledger: Ledger, out: Path | str = "reports") -> tuple[Path, Path]:
    """Write ``ledger.json`` and ``ledger.md`` into ``out``, each atomically.

    Parameters
    ----------
    ledger : Ledger
    out : path-like
        Destination folder (created if missing).

    Returns
    -------
    json_path, markdown_path : Path
    """
    out = Path(out)
    jpath, mpath = out / "ledger.json", out / "ledger.md"
    # Without the wall times: a rerun with the same verdicts leaves the file as it was.
    write_text_atomic(jpath, ledger.to_json() + "\n")
    write_text_atomic(mpath, ledger_markdown(ledger))
    return jpath, mpath


# ============================================================================= Markdown
def _claims_of(ledger) -> tuple[str, list[dict]]:
    if isinstance(ledger, Ledger):
        return ledger.profile, [c.as_dict() for c in ledger.claims]
    return ledger.get("profile", "?"), list(ledger["claims"])


def _subject_file(ledger) -> str:
    """The experiment file of a user plant's ledger; empty for the paper's."""
    env = ledger.environment if isinstance(ledger, Ledger) else ledger.get("environment", {})
    return (env.get("subject") or {}).get("file", "")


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

    Parameters
    ----------
    ledger : Ledger or dict
        A built ledger or its JSON dict, so a report can embed a stored ledger.

    Returns
    -------
    str
    """
    profile, claims = _claims_of(ledger)
    file = _subject_file(ledger)
    counts: dict[str, int] = {}
    for c in claims:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    tally = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
    lines = ["## Claims ledger", "",
             f"Every claim of the paper with an executable verdict (profile `{profile}`: "
             f"{tally}). `proved`: symbolically; `holds`: on the N cases named; `holds under`: "
             "only with the condition named; `refuted`: with the (shrunk) counterexample; "
             "`not reproduced`: ours beside the paper's. Regenerate with "
             f"`fvsafc verify {shlex.quote(file) + ' ' if file else ''}--profile {profile}`.",
             "", *_table(claims)]
    ces = _counterexamples(claims)
    if ces:
        lines += ["", "Counterexamples:", "", *ces]
    return "\n".join(lines)


def ledger_markdown(ledger) -> str:
    """A stand-alone Markdown document of the ledger.

    Parameters
    ----------
    ledger : Ledger or dict
        A built ledger or its JSON dict.

    Returns
    -------
    str
    """
    profile, claims = _claims_of(ledger)
    head = ["# Claims ledger: Montazeri et al. (2022)", "",
            f"Built by `fvsafc verify --profile {profile}`; machine-readable twin: "
            "`ledger.json`.", ""]
    body = ledger_markdown_section(ledger).split("\n", 2)[2]  # drop the '## ' heading
    return "\n".join(head) + "\n" + body + "\n"
