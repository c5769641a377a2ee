"""Proof certificates: the readable record a proof script prints, and its verdict.

A proof script in ``proofs/`` builds a :class:`Certificate`, records each identity or
inequality it checks with :meth:`Certificate.check`, states the finding about the paper's claim
(``proved``, ``refuted``, ``corrected``...) with :meth:`Certificate.conclude`, and exits through
:func:`main`, which prints the certificate and returns non-zero if any step failed. A refuted
paper claim is a *finding*, not a failure: the script fails only when a step it asserts does not
hold.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["Step", "Certificate", "main", "VERDICTS"]

#: Findings a certificate may state about the paper's claim.
VERDICTS = ("proved", "refuted", "corrected", "holds under")


@dataclass
class Step:
    """One checked step of a proof.

    Attributes
    ----------
    description : str
        What was checked, with the paper's equation numbers.
    ok : bool
        Whether it held.
    detail : str
        The evidence (expressions, numbers).
    """

    description: str
    ok: bool
    detail: str = ""


@dataclass
class Certificate:
    """Record of one claim's proof.

    Parameters
    ----------
    claim : str
        The paper's claim in one line.
    reference : str
        Where it stands in the paper, e.g. ``"Lemma 1, (16)-(20)"``.

    Attributes
    ----------
    steps : list of Step
        The checked steps, in order.
    verdict : str
        The finding about the paper's claim, one of :data:`VERDICTS` (empty until concluded).
    summary : str
        The finding in one line.
    seconds : float
        Wall time of the proof (set by the runner).
    """

    claim: str
    reference: str
    steps: list[Step] = field(default_factory=list)
    verdict: str = ""
    summary: str = ""
    seconds: float = 0.0

    def check(self, description: str, ok: bool, detail: str = "") -> bool:
        """Record a step.

        Parameters
        ----------
        description : str
            What is checked.
        ok : bool
            Whether it held; a plain bool (a sympy relation is rejected, so an undecided
            comparison cannot pass as true).
        detail : str
            The evidence.

        Returns
        -------
        bool
            ``ok``, so a later step can depend on it.

        Raises
        ------
        TypeError
            If ``ok`` is not a bool.
        """
        if not isinstance(ok, bool):
            raise TypeError(f"check({description!r}) needs a bool, got {type(ok).__name__}")
        self.steps.append(Step(description, ok, detail))
        return ok

    def conclude(self, verdict: str, summary: str) -> None:
        """State the finding about the paper's claim.

        Parameters
        ----------
        verdict : str
            One of :data:`VERDICTS`.
        summary : str
            The finding in one line, with the corrected statement where there is one.

        Raises
        ------
        ValueError
            For a verdict outside :data:`VERDICTS`.
        """
        if verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {verdict!r}")
        self.verdict, self.summary = verdict, summary

    @property
    def passed(self) -> bool:
        """Whether every step held and a verdict was stated (a refuted claim can pass)."""
        return bool(self.steps) and all(st.ok for st in self.steps) and bool(self.verdict)

    def render(self) -> str:
        """The certificate as readable text: claim, numbered steps with evidence, verdict.

        Returns
        -------
        str
        """
        lines = [f"CLAIM  {self.claim}", f"WHERE  {self.reference}", ""]
        for i, st in enumerate(self.steps, 1):
            mark = "ok  " if st.ok else "FAIL"
            lines.append(f"  [{mark}] {i:2d}. {st.description}")
            for dl in st.detail.splitlines():
                lines.append(f"              {dl}")
        lines.append("")
        status = "CERTIFIED" if self.passed else "FAILED"
        lines.append(f"{status}: verdict on the paper's claim: {self.verdict or '(none)'}"
                     + (f" -- {self.summary}" if self.summary else ""))
        return "\n".join(lines)

    def as_dict(self) -> dict:
        """The certificate as a JSON-ready dict (the report's ``data.json`` holds it).

        Returns
        -------
        dict
        """
        return {"claim": self.claim, "reference": self.reference, "verdict": self.verdict,
                "summary": self.summary, "passed": self.passed, "seconds": self.seconds,
                "steps": [st.__dict__ for st in self.steps]}


def main(prove: Callable[[], Certificate], argv: list[str] | None = None) -> int:
    """Run a proof, print its certificate and return the exit code.

    Parameters
    ----------
    prove : callable
        ``prove() -> Certificate``.
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``); ``--json`` prints JSON.

    Returns
    -------
    int
        0 if the certificate passed, 1 otherwise (a crashing proof raises).
    """
    argv = sys.argv[1:] if argv is None else argv
    start = time.perf_counter()
    try:
        cert = prove()
    except Exception as exc:  # a crashing proof is a failed proof, loudly
        print(f"FAILED: proof raised {type(exc).__name__}: {exc}", file=sys.stderr)
        raise
    cert.seconds = time.perf_counter() - start
    print(json.dumps(cert.as_dict(), indent=2) if "--json" in argv else cert.render())
    return 0 if cert.passed else 1
