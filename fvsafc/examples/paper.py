"""The paper's simulation examples (Section 3) as plant plus controllers, and their numbers.

Thin functions over :mod:`fvsafc.examples.registry`, which holds each example's plant,
references, fuzzy basis, gains and the numbers the paper reports; the plants themselves,
(39)-(40) and (43)-(44), are in :mod:`fvsafc.examples.plants`. :func:`get_example` gives the
plant and the paper's FVSAFC loops (15) of ``example1`` or ``example2``.
"""

from __future__ import annotations

from fvsafc.common.checks import real_number
from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.examples.plants import DEFAULT_SPRING_K, STEP_DISTURBANCE, VARIANTS, example1, example2
from fvsafc.examples.registry import (
    EXAMPLE1_GAINS,
    EXAMPLE2_GAINS,
    EXAMPLES,
    PAPER_RMS,
    PAPER_TABLE1,
    PAPER_TABLE1_REF19,
    example1_references,
    example_spec,
)
from fvsafc.model.plant import Plant

__all__ = ["example1", "example1_controllers", "example1_references", "example2",
           "example2_controllers", "EXAMPLE1_GAINS", "EXAMPLE2_GAINS", "PAPER_RMS",
           "PAPER_TABLE1", "PAPER_TABLE1_REF19", "STEP_DISTURBANCE", "DEFAULT_SPRING_K",
           "VARIANTS", "get_example"]


def example1_controllers(eps_source: str = "oracle") -> list[LoopController]:
    """The paper's two FVSAFC loops (15) for Example 1: sets at -1.5, 0, 1.5, width 1 (42).

    Parameters
    ----------
    eps_source : {"oracle", "measured"}
        Source of eps (9).

    Returns
    -------
    list of LoopController
        One per loop, the references (41) and :data:`EXAMPLE1_GAINS`.
    """
    return EXAMPLES["example1"].controllers(eps_source)


def example2_controllers(eps_source: str = "oracle") -> list[LoopController]:
    """The paper's two FVSAFC loops (15) for Example 2: sets at -1, 0, 1, width 1 (45).

    Parameters
    ----------
    eps_source : {"oracle", "measured"}
        Source of eps (9).

    Returns
    -------
    list of LoopController
        One per cart, the reference ``sin(t)/10`` and :data:`EXAMPLE2_GAINS`.
    """
    return EXAMPLES["example2"].controllers(eps_source)


def get_example(name: str, *, variant: str = "nominal", eps_source: str = "oracle",
                spring_k: float = DEFAULT_SPRING_K) -> tuple[Plant, list[LoopController]]:
    """Plant and the paper's controllers of a built-in example.

    Parameters
    ----------
    name : {"example1", "example2"}
        A key of :data:`fvsafc.examples.registry.EXAMPLES`.
    variant : str
        One of the example's variants (Example 1: ``nominal``, ``varying``, ``step``).
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    spring_k : float
        Example 2's spring constant (N/m); examples without that option ignore it.

    Returns
    -------
    plant : Plant
        The example's plant.
    controllers : list of LoopController
        The paper's FVSAFC loops (15).
    """
    spec = example_spec(name)
    spring_k = real_number("spring_k", spring_k)
    if "spring_k" not in spec.options and spring_k != DEFAULT_SPRING_K:
        # As the CLI's --spring-k and the file key plant.spring_k: a value no plant uses.
        raise ParameterError(f"spring_k is an option of "
                             f"{[n for n, e in EXAMPLES.items() if 'spring_k' in e.options]} "
                             f"only, not of {name}")
    options = {"spring_k": spring_k} if "spring_k" in spec.options else {}
    return spec.plant(variant, **options), spec.controllers(eps_source)
