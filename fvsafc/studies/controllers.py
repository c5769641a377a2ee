"""The controllers of the comparison on an example, with tuned gains by default."""

from __future__ import annotations

import os

from fvsafc.control.controller import LoopController
from fvsafc.control.registry import build_controllers, controller_spec
from fvsafc.examples.registry import Example
from fvsafc.examples.setup import example_setup
from fvsafc.studies.tuning import SEARCH_SETTINGS, tuned_gains
from fvsafc.studies.tuning_search import SearchSettings

__all__ = ["controllers_for"]


def controllers_for(example: str | Example, name: str, gains=None, eps_source: str = "oracle",
                    *, tuning_t_final: float | None = None,
                    cache_dir: str | os.PathLike | None = None,
                    tuning_settings: SearchSettings = SEARCH_SETTINGS) -> list[LoopController]:
    """The per-loop controllers ``name`` for ``example`` (one per loop).

    Parameters
    ----------
    example : str or Example
        A key of :data:`fvsafc.examples.registry.EXAMPLES`, or a plant of one's own as an
        :class:`~fvsafc.examples.registry.Example` (references, basis, FVSAFC gains).
    name : str
        A key of :data:`fvsafc.control.registry.CONTROLLERS`.
    gains : mapping or sequence of mappings, optional
        As :func:`fvsafc.control.registry.build_controllers` takes them. Default: the paper's
        gains for a controller without a tuning grid (``fvsafc``), the tuned gains
        (:func:`fvsafc.studies.tuning.tuned_gains`, cached) otherwise.
    eps_source : {"oracle", "measured"}
        Source of eps (9) for the fuzzy controllers.
    tuning_t_final : float, optional
        Horizon (s) of the tuning runs when the gains are tuned
        (default :func:`fvsafc.studies.tuning.tuning_horizon`).
    cache_dir : path, optional
        Directory of the cached tuning results.
    tuning_settings : SearchSettings
        Search settings when a plant of one's own is tuned
        (:data:`fvsafc.studies.tuning.SEARCH_SETTINGS` by default).

    Returns
    -------
    list of LoopController
        One per loop.
    """
    if gains is None:
        searched = bool(controller_spec(name).grid.axes)
        gains = (tuned_gains(example, name, eps_source=eps_source, t_final=tuning_t_final,
                             cache_dir=cache_dir, settings=tuning_settings)
                 if searched else {})
    return build_controllers(example_setup(example), name, gains, eps_source)
