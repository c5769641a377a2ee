"""The controllers of the comparison on a built-in example, with tuned gains by default."""

from __future__ import annotations

from fvsafc.control.controller import LoopController
from fvsafc.control.registry import build_controllers, controller_spec
from fvsafc.examples.setup import example_setup
from fvsafc.studies.tuning import tuned_gains

__all__ = ["controllers_for"]


def controllers_for(example: str, name: str, gains=None, eps_source: str = "oracle"
                    ) -> list[LoopController]:
    """The per-loop controllers ``name`` for ``example`` (one per loop).

    Parameters
    ----------
    example : {"example1", "example2"}
        The built-in example.
    name : str
        A key of :data:`fvsafc.control.registry.CONTROLLERS`.
    gains : mapping or sequence of mappings, optional
        As :func:`fvsafc.control.registry.build_controllers` takes them. Default: the paper's
        gains for a controller without a tuning grid (``fvsafc``), the tuned gains
        (:func:`fvsafc.studies.tuning.tuned_gains`, cached) otherwise.
    eps_source : {"oracle", "measured"}
        Source of eps (9) for the fuzzy controllers.

    Returns
    -------
    list of LoopController
        One per loop.
    """
    if gains is None:
        searched = bool(controller_spec(name).grid.axes)
        gains = tuned_gains(example, name, eps_source=eps_source) if searched else {}
    return build_controllers(example_setup(example), name, gains, eps_source)
