"""Symbolic proof scripts, one claim each (installed as ``fvsafc.proofs``).

Run one as ``python proofs/<name>.py`` or all with ``fvsafc prove``. Each module exposes
``prove() -> fvsafc.theory.certificate.Certificate``.
"""
