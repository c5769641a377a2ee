"""The one table of the paper's examples: plant, references, fuzzy basis, gains, reported numbers.

Each built-in example is one :class:`Example` of :data:`EXAMPLES`, holding once what every
other module reads:

- ``example1``: plant (39)-(40) with the variants of Figs. 2-4 (:mod:`fvsafc.examples.plants`),
  references (41), three Gaussian sets at -1.5, 0, 1.5 of width 1 on every state (42), the
  gains :data:`EXAMPLE1_GAINS` and the RMS errors (38) of Figs. 2-4 (:data:`PAPER_RMS`);
- ``example2``: plant (43)-(44) with the spring constant as option ``spring_k``, the reference
  ``sin(t)/10`` for both carts, three sets at -1, 0, 1 of width 1 on every state (45), the gains
  :data:`EXAMPLE2_GAINS` and Table 1 (:data:`PAPER_TABLE1`, :data:`PAPER_TABLE1_REF19`).

An :class:`Example` is also the *setup* that :func:`fvsafc.control.registry.build_controllers`
builds controllers on (``references``, ``basis``, ``paper_gains``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import LoopController
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.params import FVSAFCParams
from fvsafc.control.registry import build_controllers
from fvsafc.examples.plants import DEFAULT_SPRING_K, VARIANTS, example1, example2
from fvsafc.model.plant import Plant, t

__all__ = ["Example", "EXAMPLES", "EXAMPLE_NAMES", "example_spec", "example1_references",
           "EXAMPLE2_REFERENCE", "EXAMPLE1_GAINS", "EXAMPLE2_GAINS", "EXAMPLE1_CENTRES",
           "EXAMPLE2_CENTRES", "BASIS_WIDTH", "DEFAULT_CENTRES", "DEFAULT_WIDTH", "PAPER_RMS",
           "PAPER_TABLE1", "PAPER_TABLE1_REF19", "RUN_OPTIONS"]

#: RMS tracking errors (rad) reported by the paper, (38): Figs. 2-4.
PAPER_RMS = {"nominal": (0.1152, 0.1591), "varying": (0.1168, 0.1621),
             "step": (0.1170, 0.1627)}
#: Table 1: time (s) to stay within |.| <= 5e-3, proposed method: e1, e1', e2, e2'.
PAPER_TABLE1 = {"e1": 0.23, "e1dot": 0.27, "e2": 0.30, "e2dot": 0.38}
#: Table 1, the variable-structure adaptive fuzzy controller of ref. [19].
PAPER_TABLE1_REF19 = {"e1": 0.30, "e1dot": 0.40, "e2": 0.70, "e2dot": 0.65}

#: Controller gains of Example 1 (lambda1 = lambda2 = lambda; alpha1/alpha2 = 3/5 is ours).
EXAMPLE1_GAINS = (
    FVSAFCParams.from_flat(mu1=1.2, mu2=1.1, k1=170, k2=60, sigma1=0.5, sigma2=0.01,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.3),
    FVSAFCParams.from_flat(mu1=1.2, mu2=1.1, k1=250, k2=40, sigma1=1.0, sigma2=0.15,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.4),
)
#: Controller gains of Example 2 (carts 1 and 2).
EXAMPLE2_GAINS = (
    FVSAFCParams.from_flat(mu1=1.4, mu2=1.3, k1=230, k2=185, sigma1=0.06, sigma2=0.01,
                           lambda1=0.01, lambda2=0.01, omega1=1.1, omega2=0.4),
    FVSAFCParams.from_flat(mu1=1.4, mu2=1.3, k1=25, k2=86.5, sigma1=0.09, sigma2=0.04,
                           lambda1=0.05, lambda2=0.05, omega1=1.1, omega2=0.63),
)

#: Centres of the three Gaussian sets per input of Example 1 (42) and Example 2 (45).
EXAMPLE1_CENTRES = (-1.5, 0.0, 1.5)
EXAMPLE2_CENTRES = (-1.0, 0.0, 1.0)
#: Width of every set in both examples.
BASIS_WIDTH = 1.0
#: Basis of a plant outside this table (an experiment file's own plant): the sets of (45).
DEFAULT_CENTRES = EXAMPLE2_CENTRES
DEFAULT_WIDTH = BASIS_WIDTH

#: Reference of both carts of Example 2.
EXAMPLE2_REFERENCE = sp.sin(t) / 10


def example1_references() -> tuple[sp.Expr, sp.Expr]:
    """Desired trajectories (41) of Example 1.

    Returns
    -------
    tuple of sympy.Expr
        ``(xd1, xd2)`` as functions of ``t``.
    """
    bump = sp.exp(-t ** 2 / 2)
    xd1 = (sp.Rational(3, 10) * sp.sin(5 * t) + sp.Rational(3, 5)) * (2 + bump / 2)
    xd2 = -(sp.Rational(2, 5) * sp.sin(3 * t) + sp.Rational(4, 5)) * (2 - bump / 2)
    return xd1, xd2


def _example1_plant(variant: str) -> Plant:
    return example1(variant)


def _example2_plant(variant: str, spring_k: float = DEFAULT_SPRING_K) -> Plant:
    return example2(spring_k)


#: Keys of :attr:`Example.run` that every run of a study passes to ``simulate``: a file's
#: control period, RK4 substeps, band and divergence bound (the horizon is the study's).
RUN_OPTIONS = ("dt", "substeps", "band", "divergence_bound")


@dataclass(frozen=True, eq=False)
class Example:
    """One built-in example of the paper.

    Attributes
    ----------
    name : str
        Key of :data:`EXAMPLES`.
    description : str
        One line, citing the paper's equations.
    factory : callable
        ``(variant, **options) -> Plant``.
    variants : tuple of str
        Scenarios of the plant, the first the nominal one.
    options : mapping of str to float
        Further plant options (``spring_k``) and their defaults.
    references : tuple of sympy.Expr
        ``xd(t)`` per loop.
    centres : tuple of float
        Centres of the Gaussian sets of the fuzzy basis, the same on every input.
    width : float
        Width of every set.
    paper_gains : tuple of FVSAFCParams
        The paper's gains of (2), (14), (15) per loop.
    paper_rms : mapping of str to tuple of float
        RMS errors (38) the paper reports per variant (empty if none).
    paper_table1, paper_table1_ref19 : mapping of str to float
        Table 1 times (empty if none): the proposed method and ref. [19].
    run : mapping of str to float
        Run options of the study's simulations (``t_final``, ``dt``, ``substeps``, ``band``,
        ``divergence_bound``); empty: the simulator's defaults (10 s at 1 ms, the built-in
        examples).
    source : str
        The experiment file a user plant was read from; empty for a built-in example.
    eps_source : str
        The source of eps (9) the study's fuzzy controllers use by default.
    filter_time : float
        Time constant (s) of the dirty derivative of ``eps_source = "measured"``: a file's
        ``controller.filter_time`` (every controller of its study takes it), 0.01 s for the
        built-in examples.
    inputs : tuple of tuple of int
        Per loop, the states its fuzzy estimators read
        (:func:`fvsafc.control.estimator_inputs.estimator_inputs`); empty: every state, the
        paper's choice (:attr:`basis` is the basis on every state either way).
    subject_note : str
        What a study of a user file takes from it where that is not the file as written (the
        first case of its sweep, the FVSAFC gains of another kind of the family); empty when
        the study runs the file's own controller. Reports print it beside the runs.
    seed, weights_seed : int
        Scenario seed (coefficient variation, noise) and initial-weights seed of the study's
        first run: a file's ``simulation.seed`` and ``simulation.weights_seed`` (its first
        case's), 0 for the built-in examples. Run k of a study takes both plus k
        (:meth:`study_seeds`), so its first run is the file's own.
    tuning_weights : tuple of float
        Weights ``w_i`` of the tuning objective ``J = sum_i w_i RMS_i``
        (:mod:`fvsafc.studies.objective`): a file's ``[tuning] weights``; empty: the default
        (1 on loops of one unit).
    """

    name: str
    description: str
    factory: Callable[..., Plant]
    variants: tuple[str, ...]
    options: Mapping[str, float]
    references: tuple[sp.Expr, ...]
    centres: tuple[float, ...]
    width: float
    paper_gains: tuple[FVSAFCParams, ...]
    paper_rms: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    paper_table1: Mapping[str, float] = field(default_factory=dict)
    paper_table1_ref19: Mapping[str, float] = field(default_factory=dict)
    run: Mapping[str, float] = field(default_factory=dict)
    source: str = ""
    eps_source: str = "oracle"
    filter_time: float = 0.01
    inputs: tuple[tuple[int, ...], ...] = ()
    subject_note: str = ""
    seed: int = 0
    weights_seed: int = 0
    tuning_weights: tuple[float, ...] = ()

    def study_seeds(self, n: int) -> tuple[tuple[int, int], ...]:
        """(scenario seed, weights seed) of the ``n`` runs of a study over seeds.

        Parameters
        ----------
        n : int
            Number of runs.

        Returns
        -------
        tuple of (int, int)
            Run k: ``(seed + k, weights_seed + k)``; for the built-in examples ``(k, k)``.

        Raises
        ------
        ParameterError
            If the last run's seed passes the seed range [0, 2^63).
        """
        last = max(self.seed, self.weights_seed) + n - 1
        if n > 0 and last >= 2 ** 63:
            raise ParameterError(
                f"{n} runs from simulation.seed {self.seed} and weights_seed "
                f"{self.weights_seed} (run k takes both plus k) reach seed {last}, beyond the "
                f"seed range [0, 2^63): fewer runs, or smaller seeds in the file")
        return tuple((self.seed + k, self.weights_seed + k) for k in range(n))

    def run_options(self) -> dict:
        """The options of :attr:`run` every run of a study takes (simulate's keywords).

        Returns
        -------
        dict
            Those of :data:`RUN_OPTIONS` the subject sets (a built-in example: none, the
            defaults).
        """
        return {k: self.run[k] for k in RUN_OPTIONS if k in self.run}

    @property
    def builtin(self) -> bool:
        """Whether this is one of the paper's examples (an entry of :data:`EXAMPLES`).

        Returns
        -------
        bool
            False for a user plant read from an experiment file.
        """
        return EXAMPLES.get(self.name) is self

    @property
    def n_loops(self) -> int:
        """Number of loops.

        Returns
        -------
        int
            One per reference.
        """
        return len(self.references)

    @property
    def n_states(self) -> int:
        """Number of plant states.

        Returns
        -------
        int
            Two per loop, ``q_i`` and ``q_i'``.
        """
        return 2 * self.n_loops

    @cached_property
    def basis(self) -> FuzzyBasis:
        """The fuzzy basis (5)-(7) of both estimators on every state.

        Returns
        -------
        FuzzyBasis
            :attr:`centres` and :attr:`width` on each of the :attr:`n_states` inputs.
        """
        return FuzzyBasis.uniform(self.n_states, centres=self.centres, width=self.width)

    def plant(self, variant: str = "nominal", **options) -> Plant:
        """The example's plant.

        Parameters
        ----------
        variant : str
            One of :attr:`variants`.
        **options
            Keys of :attr:`options` (``spring_k`` for Example 2).

        Returns
        -------
        Plant
            From :attr:`factory`, missing options at their defaults.
        """
        if variant not in self.variants:
            if len(self.variants) == 1:
                raise ParameterError(f"{self.name} has no variants, got variant {variant!r}")
            raise ParameterError(f"variant must be one of {self.variants}, got {variant!r}")
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            raise ParameterError(f"{self.name} takes no plant option(s) {unknown}; options: "
                                 f"{list(self.options)}")
        return self.factory(variant, **{**self.options, **options})

    def controllers(self, eps_source: str = "oracle") -> list[LoopController]:
        """The paper's FVSAFC loops, control law (15) with adaptive law (14).

        Parameters
        ----------
        eps_source : {"oracle", "measured"}
            Source of eps (9).

        Returns
        -------
        list of LoopController
            One per loop, the paper's gains on the example's basis and references.
        """
        return build_controllers(self, "fvsafc", {}, eps_source)


#: name -> example.
EXAMPLES: dict[str, Example] = {ex.name: ex for ex in (
    Example("example1", "Example 1 (39)-(42): two coupled loops, tau = 0.7 cos t + 2",
            _example1_plant, VARIANTS, {}, example1_references(), EXAMPLE1_CENTRES,
            BASIS_WIDTH, EXAMPLE1_GAINS, paper_rms=PAPER_RMS),
    Example("example2", "Example 2 (43)-(45): two pendulums on carts with a moving spring",
            _example2_plant, ("nominal",), {"spring_k": DEFAULT_SPRING_K},
            (EXAMPLE2_REFERENCE, EXAMPLE2_REFERENCE), EXAMPLE2_CENTRES, BASIS_WIDTH,
            EXAMPLE2_GAINS, paper_table1=PAPER_TABLE1, paper_table1_ref19=PAPER_TABLE1_REF19),
)}
#: Names of the built-in examples.
EXAMPLE_NAMES: tuple[str, ...] = tuple(EXAMPLES)


def example_spec(name: str) -> Example:
    """The registry entry ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`EXAMPLES`.

    Returns
    -------
    Example
        The entry.

    Raises
    ------
    ParameterError
        For an unknown name, listing the known ones.
    """
    if not isinstance(name, str):
        # A Plant or what get_example returns: studies take a name or an Example.
        raise ParameterError(f"example must be one of {list(EXAMPLE_NAMES)} or an Example "
                             f"(fvsafc.experiments.subject.study_subject makes one of a "
                             f"plant's file), got {type(name).__name__}")
    try:
        return EXAMPLES[name]
    except KeyError:
        raise ParameterError(f"example must be one of {list(EXAMPLE_NAMES)}, "
                             f"got {name!r}") from None
