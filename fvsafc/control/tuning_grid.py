"""Tuning grids of the controllers: the axes of a full-factorial grid and the gains of a point.

A :class:`TuningGrid` belongs to each :class:`~fvsafc.control.registry.ControllerSpec`; the
procedure that runs it (budget, per-loop choice, verification) is :mod:`fvsafc.studies.tuning`.
The boundary-layer designs take their slope c from a pole placement
(:func:`fvsafc.control.surface_design.surface_design`) on the loop's error dynamics: the double
integrator on the paper's grids, the plant's linearised loop ``(a, b)`` when the point is asked
with ``linearisation=(a, b)`` (the search procedure for any plant, :mod:`fvsafc.studies.tuning`);
gains that scale with the budget, such as K, use each loop's own max |u| budget B_i.

Grids
-----
The grids of the registry's controllers (:mod:`fvsafc.control.registry`), by these constants:

- Boundary-layer designs (``linear-smc``, ``gd-fuzzy``): slope ``c`` from
  :func:`fvsafc.control.surface_design.surface_design` (``place``, poles ``-c_p``,
  ``-LAYER_POLE``) over the slow poles :data:`SLOW_POLES`; robust gain ``K = f B_i`` for ``f``
  in :data:`K_FRACTIONS`; ``Phi = K / LAYER_POLE`` (the layer gain ``K/Phi`` is the fast pole
  of the design). ``gd-fuzzy`` adds ``gamma`` in :data:`GD_GAMMAS`.
- ``linear-smc-sgn``: the same slopes, ``K = f B_i`` for ``f`` in :data:`SGN_K_FRACTIONS`.
- ``fvsafc-tuned``: the paper's gains with ``k1, k2`` scaled by :data:`K_SCALES` and ``sigma1``,
  ``sigma2`` by :data:`SIGMA1_SCALES`, :data:`SIGMA2_SCALES` (the paper's point is in the grid).
- ``fvsafc-gd``: the paper's gains, ``gamma`` in :data:`ABLATION_GAMMAS`.
- ``fvsafc-linear-reach``: the paper's gains, ``k`` in :data:`LINEAR_REACH_GAINS`.
"""

from __future__ import annotations

import inspect
import itertools
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

from fvsafc.control.params import FVSAFCParams

__all__ = ["TuningGrid", "LAYER_POLE", "SLOW_POLES", "K_FRACTIONS", "SGN_K_FRACTIONS",
           "GD_GAMMAS", "K_SCALES", "SIGMA1_SCALES", "SIGMA2_SCALES", "ABLATION_GAMMAS",
           "LINEAR_REACH_GAINS"]

# ----------------------------------------------------------------------------- tuning grids
#: Fast pole (1/s) of every boundary-layer design, K/Phi. At the 1 ms sampling the
#: zero-order hold acts like a dt/2 delay, which costs w_gc dt / 2 ~ 0.25 rad of the ~89 deg
#: phase margin of the layer loop (delay margin ~3 ms, see delay_margin_check).
LAYER_POLE = 500.0
#: Slow poles c (1/s) of the linear surface: sliding time constants from 0.4 s down to 25 ms.
SLOW_POLES = (2.5, 5.0, 10.0, 20.0, 40.0)
#: Robust gain K as a fraction of the loop's budget B_i (u also carries -c e' and xd'').
K_FRACTIONS = (0.1, 0.3, 0.6, 0.9)
#: The sgn variant has no layer parameter, so its K grid is finer.
SGN_K_FRACTIONS = (0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9)
#: Gradient-law gains of gd-fuzzy (the weights need gamma >~ 100 to move within seconds).
GD_GAMMAS = (10.0, 300.0, 1e4)
#: Scales of the paper's (k1, k2) and of sigma1, sigma2 for fvsafc-tuned.
K_SCALES = (0.5, 1.0, 2.0)
SIGMA1_SCALES = (0.5, 1.0, 2.0, 4.0)
SIGMA2_SCALES = (0.25, 1.0, 4.0, 16.0)
#: Gradient-law gains of the fvsafc-gd ablation (log grid).
ABLATION_GAMMAS = tuple(10.0 ** p for p in range(-1, 7))
#: Linear reaching-law gains of the fvsafc-linear-reach ablation (log grid, 1-2-5).
LINEAR_REACH_GAINS = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0)


def _paper_point(coords, budget, paper) -> dict:
    """No gains: the paper's design itself (the one point of ``fvsafc``)."""
    return {}


@dataclass(frozen=True)
class TuningGrid:
    """A full-factorial grid of one controller's gains for :mod:`fvsafc.studies.tuning`.

    Attributes
    ----------
    axes : mapping of str to tuple of float
        Coordinates of the grid; the product is taken with the first axis outermost.
    point : callable
        ``(coordinates, budget, paper) -> gains`` of one loop: ``budget`` is the loop's
        max |u| budget, ``paper`` its paper gains (the start of the fvsafc family). A point that
        designs a linear surface also takes the keyword ``linearisation=(a, b)``, the loop's
        linearised error dynamics (:meth:`gains`).
    fixed : mapping of str to tuple of float
        Design constants shown with the grid but not searched (the layer pole).
    """

    axes: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    point: Callable[[Mapping[str, float], float, FVSAFCParams], dict] = _paper_point
    fixed: Mapping[str, tuple[float, ...]] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of grid points.

        Returns
        -------
        int
            The product of the axes' lengths (1 for a grid without axes).
        """
        n = 1
        for values in self.axes.values():
            n *= len(values)
        return n

    def description(self) -> dict[str, list[float]]:
        """The grid as recorded with a tuning result.

        Returns
        -------
        dict of str to list of float
            The axes, then the fixed constants.
        """
        return {k: list(v) for k, v in {**self.axes, **self.fixed}.items()}

    def points(self, paper_gains: Sequence[FVSAFCParams], budget: Sequence[float]
               ) -> Iterator[tuple[dict, list[dict]]]:
        """Every grid point, applied to every loop.

        Parameters
        ----------
        paper_gains : sequence of FVSAFCParams
            The paper gains of each loop.
        budget : sequence of float
            The max |u| budget of each loop.

        Yields
        ------
        coordinates : dict
            ``{axis: value}``.
        gains : list of dict
            One gain mapping per loop.
        """
        names = list(self.axes)
        for values in itertools.product(*(self.axes[k] for k in names)):
            coords = dict(zip(names, values))
            yield coords, [self.point(coords, b, p) for b, p in zip(budget, paper_gains)]

    @property
    def takes_linearisation(self) -> bool:
        """Whether :attr:`point` accepts the keyword ``linearisation``.

        Returns
        -------
        bool
            True for the points that design a linear surface (or take ``**design``).
        """
        try:
            params = inspect.signature(self.point).parameters.values()
        except (TypeError, ValueError):
            return False
        return any(p.name == "linearisation" or p.kind is p.VAR_KEYWORD for p in params)

    def gains(self, coords: Mapping[str, float], budget: float, paper: FVSAFCParams | None,
              linearisation: Sequence[float] | None = None) -> dict:
        """The gains of one loop at ``coords``.

        Parameters
        ----------
        coords : mapping
            ``{axis: value}``.
        budget : float
            The loop's max |u| budget.
        paper : FVSAFCParams
            The loop's paper gains.
        linearisation : (float, float), optional
            The loop's linearised error dynamics ``(a, b)``, passed to a point that takes it
            (:attr:`takes_linearisation`); None: the double integrator of the paper's grids.

        Returns
        -------
        dict
            The loop's gains.
        """
        if linearisation is not None and self.takes_linearisation:
            return self.point(coords, budget, paper,
                              linearisation=tuple(float(v) for v in linearisation))
        return self.point(coords, budget, paper)

    def at_edge(self, coords: Mapping[str, float]) -> list[str]:
        """The coordinates of a point on the smallest or largest value of their axis.

        Parameters
        ----------
        coords : mapping
            A grid point's coordinates.

        Returns
        -------
        list of str
            Axes (with more than one value) where the optimum may lie outside the grid.
        """
        axes = self.description()
        return [k for k, v in coords.items()
                if len(axes.get(k, ())) > 1 and v in (min(axes[k]), max(axes[k]))]


def _slope(slow_pole: float, linearisation: Sequence[float] | None = None):
    # python-control costs a second to import: only tuning, not every command line, pays it.
    from fvsafc.control.surface_design import surface_design

    return surface_design("place", poles=(-slow_pole, -LAYER_POLE),
                          error_dynamics=linearisation)


def _linear_point(coords, budget, paper, linearisation=None) -> dict:
    """Boundary-layer linear SMC: slope c by pole placement of (-slow_pole, -LAYER_POLE) on the
    loop's error dynamics, K = f B_i, Phi = K / lam (lam = LAYER_POLE on the double integrator)."""
    design = _slope(coords["slow_pole"], linearisation)
    K = coords["K_fraction"] * budget
    return {"c": design.c, "K": K, "Phi": design.boundary_layer(K)}


def _sgn_point(coords, budget, paper, linearisation=None) -> dict:
    """sgn linear SMC: slope c by pole placement and ``K = f B_i`` (no layer)."""
    c = _slope(coords["slow_pole"], linearisation).c
    return {"c": c, "K": coords["K_fraction"] * budget}


def _gd_point(coords, budget, paper, linearisation=None) -> dict:
    """gd-fuzzy: the boundary-layer point of :func:`_linear_point` plus the gradient gain gamma."""
    return {**_linear_point(coords, budget, paper, linearisation), "gamma": coords["gamma"]}


def _fvsafc_point(coords, budget, paper) -> dict:
    """fvsafc-tuned: the paper's k1, k2 scaled by ``k_scale``, sigma1, sigma2 by their scales."""
    flat = paper.as_dict()
    return {"k1": coords["k_scale"] * flat["k1"], "k2": coords["k_scale"] * flat["k2"],
            "sigma1": coords["sigma1_scale"] * flat["sigma1"],
            "sigma2": coords["sigma2_scale"] * flat["sigma2"]}


def _gamma_point(coords, budget, paper) -> dict:
    """fvsafc-gd: the gradient gain gamma that replaces adaptive law (14)."""
    return {"gamma": coords["gamma"]}


def _k_point(coords, budget, paper) -> dict:
    """fvsafc-linear-reach: the gain k of the linear reaching law ``k s``."""
    return {"k": coords["k"]}
