"""fvsafc: fast variable-structure adaptive fuzzy control for nonlinear state-delay systems.

Implements, proves, simulates and audits the controller of Montazeri et al., IETE J. Research
68(6) 2022, with the paper's equation numbers as the map: surface (2), fuzzy basis (5)-(7),
adaptive law (14), control law (15), closed loop (22), Lemma 1 (16)-(20), boundary layers
(33)-(37).
"""

from fvsafc.control.params import AdaptiveLawParams, FVSAFCParams, ReachingLawParams, SurfaceParams
from fvsafc.common.errors import ParameterError

__version__ = "0.1.0"

__all__ = ["AdaptiveLawParams", "FVSAFCParams", "ParameterError", "ReachingLawParams",
           "SurfaceParams", "__version__"]
