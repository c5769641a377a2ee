"""The controllers of the comparison by name: one :class:`ControllerSpec` per controller.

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

A spec builds one :class:`~fvsafc.control.controller.LoopController` per loop from a *setup*:
any object with ``references`` (one sympy expression of ``t`` per loop), ``basis`` (a
:class:`~fvsafc.control.fuzzy_basis.FuzzyBasis`) and ``paper_gains`` (one
:class:`~fvsafc.control.params.FVSAFCParams` per loop, the point the fvsafc family's overrides
start from), such as :class:`fvsafc.examples.setup.ExampleSetup`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import (LoopController, fvsafc, fvsafc_gradient,
                                       fvsafc_linear_reach, gd_fuzzy, linear_smc)
from fvsafc.control.params import FVSAFCParams

__all__ = ["ControllerSpec", "CONTROLLERS", "CONTROLLER_NAMES", "BASELINES", "FVSAFC_GAINS",
           "per_loop_gains", "build_controllers"]

#: The flat gains of (2), (14), (15), in the paper's order.
FVSAFC_GAINS: tuple[str, ...] = ("sigma1", "sigma2", "mu1", "mu2", "k1", "k2", "omega1", "omega2",
                                 "lambda1", "lambda2", "alpha1", "alpha2")
_FVSAFC_KEYS = FVSAFC_GAINS


def _take(gains: Mapping, required: Sequence[str], optional: Sequence[str], name: str) -> dict:
    unknown = set(gains) - set(required) - set(optional)
    if unknown:
        raise ParameterError(f"controller {name!r}: unknown gain(s) {sorted(unknown)}; "
                             f"takes {list(required) + list(optional)}")
    missing = [k for k in required if k not in gains]
    if missing:
        raise ParameterError(f"controller {name!r}: missing gain(s) {missing}")
    return {k: float(v) for k, v in gains.items()}


def _fvsafc_params(paper: FVSAFCParams, overrides: Mapping) -> FVSAFCParams:
    flat = paper.as_dict()
    flat.update({k: overrides[k] for k in _FVSAFC_KEYS if k in overrides})
    return FVSAFCParams.from_flat(**flat)


def _loop_fvsafc(name):
    def build(setup, i, gains, eps_source):
        g = _take(gains, (), _FVSAFC_KEYS, name)
        return fvsafc(_fvsafc_params(setup.paper_gains[i], g), setup.references[i],
                      basis=setup.basis, eps_source=eps_source, name=name)
    return build


def _loop_fvsafc_gd(setup, i, gains, eps_source):
    g = _take(gains, ("gamma",), _FVSAFC_KEYS, "fvsafc-gd")
    return fvsafc_gradient(_fvsafc_params(setup.paper_gains[i], g), setup.references[i],
                           gamma=g["gamma"], basis=setup.basis, eps_source=eps_source)


def _loop_fvsafc_linear_reach(setup, i, gains, eps_source):
    g = _take(gains, ("k",), _FVSAFC_KEYS, "fvsafc-linear-reach")
    return fvsafc_linear_reach(_fvsafc_params(setup.paper_gains[i], g), setup.references[i],
                               k=g["k"], basis=setup.basis, eps_source=eps_source)


def _loop_linear_smc(setup, i, gains, eps_source):
    g = _take(gains, ("c", "K", "Phi"), (), "linear-smc")
    return linear_smc(g["c"], g["K"], setup.references[i], Phi=g["Phi"])


def _loop_linear_smc_sgn(setup, i, gains, eps_source):
    g = _take(gains, ("c", "K"), (), "linear-smc-sgn")
    return linear_smc(g["c"], g["K"], setup.references[i], sign=True)


def _loop_gd_fuzzy(setup, i, gains, eps_source):
    g = _take(gains, ("c", "K", "Phi", "gamma"), (), "gd-fuzzy")
    return gd_fuzzy(g["c"], g["K"], g["gamma"], setup.references[i], Phi=g["Phi"],
                    basis=setup.basis, eps_source=eps_source)


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the comparison.

    Attributes
    ----------
    build_loop : callable
        ``(setup, loop, gains, eps_source) -> LoopController`` for one loop.
    description : str
        One line for tables and help texts.
    """

    build_loop: Callable[..., LoopController]
    description: str


CONTROLLERS: dict[str, ControllerSpec] = {
    "fvsafc": ControllerSpec(_loop_fvsafc("fvsafc"), "FVSAFC (15), adaptive law (14), paper's gains"),
    "fvsafc-tuned": ControllerSpec(_loop_fvsafc("fvsafc-tuned"),
                           "FVSAFC (15), (14); k1, k2, sigma1, sigma2 by the tuning procedure"),
    "linear-smc": ControllerSpec(_loop_linear_smc, "linear SMC, K sat(s/Phi), no model"),
    "linear-smc-sgn": ControllerSpec(_loop_linear_smc_sgn, "linear SMC, K sgn(s), no model"),
    "gd-fuzzy": ControllerSpec(_loop_gd_fuzzy,
                       "ref. [19] style: linear surface, fuzzy f_hat, g_hat, v' = gamma s Phi"),
    "fvsafc-gd": ControllerSpec(_loop_fvsafc_gd, "ablation: (15) with v' = gamma s Phi for (14)"),
    "fvsafc-linear-reach": ControllerSpec(_loop_fvsafc_linear_reach,
                                  "ablation: (15) with reaching law k s for the two-power law"),
}

#: name -> spec, in table order.
#: Names of every controller of the comparison, in table order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)
#: The non-paper controllers (baselines and ablations), whose gains come from tuning.
BASELINES: tuple[str, ...] = tuple(n for n in CONTROLLER_NAMES if n != "fvsafc")


def per_loop_gains(gains, n_loops: int, name: str) -> list[dict]:
    """``gains`` as one dict per loop: a single mapping is shared by every loop."""
    if isinstance(gains, Mapping):
        return [dict(gains) for _ in range(n_loops)]
    gains = list(gains)
    if len(gains) != n_loops or not all(isinstance(g, Mapping) for g in gains):
        raise ParameterError(f"controller {name!r}: gains must be a mapping or one mapping per "
                             f"loop ({n_loops}), got {gains!r}")
    return [dict(g) for g in gains]


def build_controllers(setup, name: str, gains, eps_source: str = "oracle"
                      ) -> list[LoopController]:
    """The per-loop controllers ``name`` on ``setup`` with explicit ``gains``.

    Parameters
    ----------
    setup : object
        References, basis and the paper's gains per loop (see the module notes).
    name : str
        A key of :data:`CONTROLLERS`.
    gains : mapping or sequence of mappings
        Gains for every loop (one mapping) or per loop. Keys: ``c, K, Phi`` (linear-smc),
        ``c, K`` (linear-smc-sgn), ``c, K, Phi, gamma`` (gd-fuzzy), ``gamma`` (fvsafc-gd),
        ``k`` (fvsafc-linear-reach), plus any FVSAFC parameter (``k1``, ``sigma2`` ...) as an
        override of ``setup.paper_gains`` for the fvsafc family.
    eps_source : {"oracle", "measured"}
        Source of eps (9) for the fuzzy controllers.

    Returns
    -------
    list of LoopController
        One per loop.
    """
    if name not in CONTROLLERS:
        raise ParameterError(f"controller must be one of {list(CONTROLLER_NAMES)}, got {name!r}")
    per_loop = per_loop_gains(gains, len(setup.references), name)
    spec = CONTROLLERS[name]
    return [spec.build_loop(setup, i, g, eps_source) for i, g in enumerate(per_loop)]
