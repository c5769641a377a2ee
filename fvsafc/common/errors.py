"""The one error type for inadmissible input.

Every check in the suite (gains outside the paper's admissible set, malformed experiment files,
run sizes over a ceiling) raises :class:`ParameterError` with a one-line message that names the
violated constraint and the offending value, e.g. ``mu2 must lie in (1, 2), got 2.3``.
"""

from __future__ import annotations

__all__ = ["ParameterError"]


class ParameterError(ValueError):
    """A parameter lies outside its admissible set; the message names constraint and value."""
