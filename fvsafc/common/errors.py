"""Validated parameter objects for the surface, the reaching law and the adaptive law.

Each object checks the paper's admissible set on construction and raises
:class:`ParameterError` naming the violated constraint and the offending value, e.g.
``mu2 must lie in (1, 2), got 2.3``. The constraints are those of surface (2)-(4),
control law (15) and adaptive law (14); see SPEC.md sections 2, 4 and 5.
"""

from __future__ import annotations


__all__ = ["ParameterError"]


class ParameterError(ValueError):
    """A parameter lies outside the admissible set of the paper."""
