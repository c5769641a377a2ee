"""What a claim's judge works with and hands back: the :class:`ClaimSpec` that names a claim of
the paper, the :class:`ClaimContext` shared by one ledger build (the evidence profile, the proof
certificates), the :class:`Outcome` a judge returns, and the records of certificates in it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from hypothesis import strategies as st

from fvsafc.audit.interval import IntervalCertificate
from fvsafc.audit.proof_runner import proof_names, run_proofs
from fvsafc.audit.strategies import CheckResult, Profile, run_property
from fvsafc.common.jsonsafe import json_safe

__all__ = ["Outcome", "ClaimSpec", "ClaimContext", "proof_record", "interval_record"]


@dataclass
class Outcome:
    """The verdict on one claim and its evidence, as a judge of :mod:`fvsafc.audit.claims`
    returns it (the ledger adds the claim's name, command and timing).

    Attributes
    ----------
    verdict : str
        ``proved``, ``holds``, ``holds under``, ``refuted`` or ``not reproduced``.
    evidence : str
        The evidence in one line, with numbers.
    n_cases : int
        Examples, boxes or runs behind the verdict.
    condition : str
        The extra condition of a ``holds under`` verdict.
    paper, ours : dict or None
        The paper's numbers and ours (simulation claims).
    counterexample : dict or None
    certificates : list of dict
        :func:`proof_record` and :func:`interval_record` entries.
    checks : list of dict
        :meth:`CheckResult.as_dict` records.
    """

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
    """A claim of the paper and the function that judges it.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``lemma1``.
    reference : str
        Where the claim stands in the paper.
    claim : str
        The claim in one line.
    build : callable
        ``build(context: ClaimContext) -> Outcome``.
    test : str
        The tests that assert it.
    """

    id: str
    reference: str
    claim: str
    build: Callable
    test: str = ""


class ClaimContext:
    """Shared state of one ledger build: the evidence profile and the proof certificates.

    Parameters
    ----------
    profile : Profile
        How much evidence to gather.
    """

    def __init__(self, profile: Profile):
        self.profile = profile
        self._proofs: dict | None = None

    def proof(self, name: str):
        """The certificate of ``proofs/<name>.py``; all proofs run once, on the first call.

        Parameters
        ----------
        name : str
            Module name in ``proofs/``, e.g. ``"lemma1"``.

        Returns
        -------
        Certificate or None
            None if there is no such proof.
        """
        if self._proofs is None:
            self._proofs = dict(run_proofs(proof_names()))
        return self._proofs.get(name)

    def prop(self, name: str, strategy: st.SearchStrategy, check: Callable,
             **kw) -> CheckResult:
        """:func:`~fvsafc.audit.strategies.run_property` with the profile's example budget.

        Parameters
        ----------
        name : str
            The checked statement.
        strategy : hypothesis strategy
        check : callable
            Raises :class:`~fvsafc.audit.strategies.Violation` on a failing example.
        **kw
            Passed to ``run_property`` (``describe``).

        Returns
        -------
        CheckResult
        """
        return run_property(name, strategy, check, n=self.profile.max_examples, **kw)

    def proof_note(self, name: str, certificates: list) -> str:
        """Record the certificate of ``proofs/<name>.py`` and say how it went.

        Parameters
        ----------
        name : str
            Module name in ``proofs/``.
        certificates : list
            Receives the :func:`proof_record`.

        Returns
        -------
        str
            ``"; proofs/<name>.py passed (<verdict>)"`` (or ``FAILED``); empty without a proof.
        """
        cert = self.proof(name)
        if cert is None:
            return ""
        certificates.append(proof_record(cert))
        status = "passed" if cert.passed else "FAILED"
        return f"; proofs/{name}.py {status} ({cert.verdict})"


def proof_record(cert) -> dict:
    """A proof certificate as a ledger record.

    Parameters
    ----------
    cert : fvsafc.theory.certificate.Certificate

    Returns
    -------
    dict
        Kind, claim, verdict, pass flag, summary and ``"passed/total"`` steps.
    """
    return {"kind": "proof", "claim": cert.claim, "verdict": cert.verdict,
            "passed": cert.passed, "summary": cert.summary,
            "steps": f"{sum(s.ok for s in cert.steps)}/{len(cert.steps)}"}


def interval_record(ic: IntervalCertificate) -> dict:
    """An interval certificate as a ledger record.

    Parameters
    ----------
    ic : IntervalCertificate

    Returns
    -------
    dict
        Kind, statement, certified flag, summary and the certificate's fields.
    """
    return {"kind": "interval", "statement": ic.statement, "certified": ic.certified,
            "summary": ic.summary(), **json_safe(
                {k: v for k, v in ic.as_dict().items() if k != "statement"})}
