"""fvsafc: fast variable-structure adaptive fuzzy control for nonlinear state-delay systems.

Implements, proves, simulates and audits the controller of Montazeri et al., IETE J. Research
68(6) 2022, with the paper's equation numbers as the map: surface (2), fuzzy basis (5)-(7),
adaptive law (14), control law (15), closed loop (22), Lemma 1 (16)-(20), boundary layers
(33)-(37).

The names below are the public API; each is imported from its layer on first use, so
``import fvsafc`` stays fast (no sympy, numba or matplotlib until a name needs them).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Public name -> module that defines it.
_API: dict[str, str] = {
    "ParameterError": "fvsafc.common.errors",
    "SurfaceParams": "fvsafc.control.params",
    "ReachingLawParams": "fvsafc.control.params",
    "AdaptiveLawParams": "fvsafc.control.params",
    "FVSAFCParams": "fvsafc.control.params",
    "Plant": "fvsafc.model.plant",
    "state": "fvsafc.model.plant",
    "delayed": "fvsafc.model.plant",
    "t": "fvsafc.model.plant",
    "FuzzyBasis": "fvsafc.control.fuzzy_basis",
    "estimator_inputs": "fvsafc.control.estimator_inputs",
    "loop_basis": "fvsafc.control.estimator_inputs",
    "LoopController": "fvsafc.control.controller",
    "fvsafc_controller": "fvsafc.control.controller",
    "linear_smc": "fvsafc.control.controller",
    "gd_fuzzy": "fvsafc.control.controller",
    "derive_control_law": "fvsafc.derive.symbolic",
    "get_example": "fvsafc.examples.paper",
    "simulate": "fvsafc.simulation.simulator",
    "simulate_batch": "fvsafc.simulation.simulator",
    "SimResult": "fvsafc.simulation.simulator",
    "SimulationDiverged": "fvsafc.simulation.simulator",
    "settling_time": "fvsafc.theory.bounds",
    "reaching_time": "fvsafc.theory.bounds",
    "boundary_layer": "fvsafc.theory.bounds",
    "load_experiment": "fvsafc.experiments.experiment",
}

__all__ = sorted(_API) + ["__version__"]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first access (PEP 562)."""
    try:
        module = _API[name]
    except KeyError:
        raise AttributeError(f"module 'fvsafc' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
