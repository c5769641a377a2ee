"""Baselines and ablations of the comparison, their surface design and linear analysis.

Every controller of the comparison is selectable by name (:data:`CONTROLLERS`) and built for an
example, one :class:`~fvsafc.control.controller.LoopController` per loop, by :func:`controllers_for`:

==========================  ===================================================================
``fvsafc``                  the paper's controller (15) with the paper's gains
``fvsafc-tuned``            (15) with k1, k2, sigma1, sigma2 chosen by :mod:`fvsafc.studies.tuning`
``linear-smc``              ``s = e' + c e``, ``u = xd'' - c e' - K sat(s/Phi)``, no model
``linear-smc-sgn``          the same with ``K sgn(s)`` (the chattering reference)
``gd-fuzzy``                ref. [19] style: linear surface, fuzzy ``f_hat``, ``g_hat`` on the
                            example's basis, gradient law ``v' = gamma s Phi``, ``K sat(s/Phi)``
``fvsafc-gd``               ablation: (15) with the gradient law in place of (14)
``fvsafc-linear-reach``     ablation: (15) with the linear reaching law ``k s``
==========================  ===================================================================

Surface design (python-control)
-------------------------------
The slope ``c`` is designed on the error double integrator ``x = [e, e']``, ``x' = A x + B v``,
``A = [[0, 1], [0, 0]]``, ``B = [[0], [1]]`` (``v = e''``, what the controller commands once the
feed-forward ``xd''`` and the estimates are in). :func:`surface_design` computes a state-feedback
row ``k = [k1, k2]`` with :func:`control.place` or :func:`control.lqr`; the closed loop
``A - B k`` has the characteristic polynomial ``p^2 + k2 p + k1 = (p + c)(p + lam)`` and, for real
poles ``0 < c <= lam``, the row ``w = [c, 1]`` is the left eigenvector of the fast pole:
``w (A - B k) = -lam w``. So along the closed loop ``s = w x = e' + c e`` obeys ``s' = -lam s``
(the reaching motion, fast) and on ``s = 0`` the motion is ``e' = -c e`` (the sliding motion,
slow): ``c`` is the slow pole, ``c = (k2 - sqrt(k2^2 - 4 k1)) / 2 = k1 / lam``. Conversely the
linear SMC inside its layer, ``u = xd'' - c e' - (K/Phi) s``, is the state feedback
``k = [c K/Phi, c + K/Phi]``: the layer gain is the fast pole, ``K/Phi = lam``. Complex poles give
no real invariant line and are refused. Every real pole pair is LQR-optimal for the diagonal
weight ``Q = diag((c lam)^2, c^2 + lam^2)``, ``R = 1`` (:func:`lqr_weights_for`).

Linear checks (python-control)
------------------------------
:func:`linearise_closed_loop` linearises the delay-free linear-SMC loop (the plant with
``x(t - tau) := x(t)``) around the reference with :func:`control.linearize` of a
:func:`control.nlsys` at frozen times. :func:`delay_margin_check` gives gain and phase margins of
the boundary-layer loop with and without a Pade-approximated delay (see its docstring for what
loop is checked).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from fvsafc.examples.paper import EXAMPLE1_GAINS, EXAMPLE2_GAINS, example1, example1_references, example2
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.params import FVSAFCParams
from fvsafc.common.errors import ParameterError
from fvsafc.model.plant import Plant, t as t_sym

__all__ = ["ExampleSetup", "example_setup"]


# ----------------------------------------------------------------------------- examples
@dataclass(frozen=True)
class ExampleSetup:
    """What the controllers of an example share: references, fuzzy basis, the paper's gains."""

    name: str
    references: tuple[sp.Expr, ...]
    basis: FuzzyBasis
    paper_gains: tuple[FVSAFCParams, ...]

    @property
    def n_loops(self) -> int:
        return len(self.references)

    def plant(self, variant: str = "nominal", **kw) -> Plant:
        """The example's plant (``variant`` for example1, ``spring_k`` for example2)."""
        if self.name == "example1":
            return example1(variant)
        if variant != "nominal":
            raise ParameterError(f"example2 has no variants, got variant {variant!r}")
        return example2(**kw)


def example_setup(example: str) -> ExampleSetup:
    """References (41) / ``sin(t)/10``, basis (42) / (45) and gains of ``example1|example2``."""
    if example == "example1":
        return ExampleSetup("example1", tuple(example1_references()),
                            FuzzyBasis.uniform(4, centres=(-1.5, 0.0, 1.5), width=1.0),
                            EXAMPLE1_GAINS)
    if example == "example2":
        ref = sp.sin(t_sym) / 10
        return ExampleSetup("example2", (ref, ref),
                            FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0), width=1.0),
                            EXAMPLE2_GAINS)
    raise ParameterError(f"example must be 'example1' or 'example2', got {example!r}")
