"""The one table of controllers: every controller of the suite by name, a :class:`ControllerSpec`.

==========================  ===================================================================
``fvsafc``                  the paper's controller (15) with the paper's gains
``fvsafc-tuned``            (15) with k1, k2, sigma1, sigma2 chosen by the tuning procedure
``linear-smc``              ``s = e' + c e``, ``u = xd'' - c e' - K sat(s/Phi)``, no model
``linear-smc-sgn``          the same with ``K sgn(s)`` (the chattering reference)
``gd-fuzzy``                ref. [19] style: linear surface, fuzzy ``f_hat``, ``g_hat`` on the
                            example's basis, gradient law ``v' = gamma s Phi``, ``K sat(s/Phi)``
``fvsafc-gd``               ablation: (15) with the gradient law in place of (14)
``fvsafc-linear-reach``     ablation: (15) with the linear reaching law ``k s``
==========================  ===================================================================

A spec carries everything the rest of the suite needs to know about a controller:

- its gains (:class:`GainSchema`): the required and optional names, which must be > 0, which
  are integers, and the defaults of the optional ones (for the fvsafc family, the example's
  paper gains of (2), (14), (15), so that a spec with no gains given is the paper's design);
- ``build_loop``: one :class:`~fvsafc.control.controller.LoopController` from a
  :class:`LoopContext` (reference, basis, eps source) and the checked gains of the loop;
- its tuning grid (:class:`TuningGrid`): the axes of a full-factorial grid and the function
  turning a grid point plus the loop's max |u| budget into gains, run by
  :mod:`fvsafc.studies.tuning`.

The command line (``--controller`` choices), experiment files (``controller.kind``, its gain keys
and checks), tuning (the grids) and the comparison (its table order, :data:`CONTROLLER_NAMES`)
all read :data:`CONTROLLERS`: a new baseline is one entry here.

:func:`build_controllers` builds every loop from a *setup*: any object with ``references`` (one
sympy expression of ``t`` per loop), ``basis`` (a :class:`~fvsafc.control.fuzzy_basis.FuzzyBasis`)
and ``paper_gains`` (one :class:`~fvsafc.control.params.FVSAFCParams` per loop), such as an entry
of :data:`fvsafc.examples.registry.EXAMPLES`; an optional ``inputs`` (per loop the states its
estimators read, :mod:`fvsafc.control.estimator_inputs`) restricts the basis.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import sympy as sp

from fvsafc.common.errors import ParameterError
from fvsafc.control.controller import (
    LoopController,
    check_admissible,
    fvsafc_controller,
    fvsafc_gradient,
    fvsafc_linear_reach,
    gd_fuzzy,
    linear_smc,
    sliding_controller,
)
from fvsafc.control.estimator_inputs import estimator_inputs, loop_basis
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.params import FLAT_GAINS, FVSAFCParams
from fvsafc.control.tuning_grid import (
    ABLATION_GAMMAS,
    GD_GAMMAS,
    K_FRACTIONS,
    K_SCALES,
    LAYER_POLE,
    LINEAR_REACH_GAINS,
    SGN_K_FRACTIONS,
    SIGMA1_SCALES,
    SIGMA2_SCALES,
    SLOW_POLES,
    TuningGrid,
    _fvsafc_point,
    _gamma_point,
    _gd_point,
    _k_point,
    _linear_point,
    _sgn_point,
)
from fvsafc.derive.symbolic import REACHING_LAWS, SURFACES

__all__ = ["GainSchema", "LoopContext", "ControllerSpec", "CONTROLLERS",
           "CONTROLLER_NAMES", "FVSAFC_GAINS", "ADAPTIVE_GAINS", "sliding_gain_names",
           "controller_spec",
           "loop_gains", "per_loop_gains", "build_controllers"]

#: The flat gains of (2), (14), (15), in the paper's order.
FVSAFC_GAINS: tuple[str, ...] = FLAT_GAINS
#: The odd integers alpha1 < alpha2 of adaptive law (14).
_FVSAFC_INTEGERS = frozenset({"alpha1", "alpha2"})


# ----------------------------------------------------------------------------- gains
def _no_defaults(paper: FVSAFCParams | None) -> dict:
    return {}


def _paper_defaults(paper: FVSAFCParams | None) -> dict:
    # Without the paper's gains (a user plant) only alpha1/alpha2 of (14) have defaults, the
    # 3/5 of FVSAFCParams.from_flat: the paper gives no value for them.
    return {"alpha1": 3, "alpha2": 5} if paper is None else paper.as_dict()


@dataclass(frozen=True)
class GainSchema:
    """The gains of one loop of a controller and their constraints.

    Attributes
    ----------
    required : tuple of str
        Gains that must be given.
    optional : tuple of str
        Gains that may be given; when absent they take the value of ``defaults``.
    positive : frozenset of str
        Gains that must be > 0 (the paper's admissible sets of (2), (14), (15) are checked by
        :class:`~fvsafc.control.params.FVSAFCParams` itself).
    integer : frozenset of str
        Gains that must be whole numbers (stored as ``int``); the others are ``float``.
    defaults : callable
        ``(paper gains of the loop or None) -> {name: value}``: the values of the optional
        gains not given (none for a plant without the paper's gains).
    partial : bool
        The optional gains without a default may be absent: the loop builder needs a subset
        that depends on more than the gains (the surface and reaching law of ``sliding``).
    """

    required: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    positive: frozenset[str] = frozenset()
    integer: frozenset[str] = frozenset()
    defaults: Callable[[FVSAFCParams | None], Mapping[str, float]] = _no_defaults
    partial: bool = False

    def __post_init__(self) -> None:
        names = set(self.names)
        if len(names) != len(self.names):
            raise ValueError(f"gain names must be distinct, got {self.names}")
        stray = (self.positive | self.integer) - names
        if stray:
            raise ValueError(f"constraints name unknown gain(s) {sorted(stray)}")

    @property
    def names(self) -> tuple[str, ...]:
        """Every gain, in the order files and tables list them.

        Returns
        -------
        tuple of str
            The optional gains (the family's paper gains) first, then the required ones.
        """
        return (*self.optional, *self.required)

    def with_defaults(self, gains: Mapping, paper: FVSAFCParams | None = None) -> dict:
        """``gains`` completed by the defaults of the optional gains that are missing.

        Parameters
        ----------
        gains : mapping
            Given gains of one loop.
        paper : FVSAFCParams, optional
            The loop's paper gains, the defaults of the fvsafc family.

        Returns
        -------
        dict
            The defaults of the optional gains, overridden by ``gains``.
        """
        base = {k: v for k, v in self.defaults(paper).items() if k in self.optional}
        return {**base, **gains}

    def check(self, gains: Mapping) -> dict:
        """Validate the complete gains of one loop.

        Parameters
        ----------
        gains : mapping
            Name -> value.

        Returns
        -------
        dict
            The gains in :attr:`names` order, ``int`` for :attr:`integer` gains and ``float``
            otherwise.

        Raises
        ------
        ParameterError
            On an unknown or missing gain (an optional gain without a default is missing
            too), a non-number, a non-integer value of an integer
            gain, or a gain of :attr:`positive` that is not > 0.
        """
        unknown = sorted(set(gains) - set(self.names))
        if unknown:
            raise ParameterError(f"unknown gain(s) {unknown}; takes {list(self.names)}")
        missing = [k for k in self.names if k not in gains]
        if missing and not self.partial:
            raise ParameterError(f"missing gain(s) {missing}")
        out = {}
        for name in (k for k in self.names if k in gains):
            value = gains[name]
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{name} must be a number, got {value!r}")
            number = float(value)
            if name in self.integer:
                if not number.is_integer():
                    raise ParameterError(f"{name} must be an integer, got {value!r}")
                number = int(number)
            if name in self.positive and not number > 0:
                raise ParameterError(f"{name} must be > 0, got {number:g}")
            out[name] = number
        return out


# ----------------------------------------------------------------------------- one loop
@dataclass(frozen=True)
class LoopContext:
    """What a loop's controller takes besides its gains.

    Attributes
    ----------
    reference : sympy.Expr
        ``xd(t)`` of the loop.
    basis : FuzzyBasis
        Basis (5)-(7) of the fuzzy estimators on every plant state (unused by the model-free
        baselines).
    n_states : int
        Plant states.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    filter_time : float
        Time constant (s) of the dirty derivative of ``measured``.
    surface, reaching : str
        The surface and reaching law of the ``sliding`` kind (keys of the symbolic core's
        :data:`~fvsafc.derive.symbolic.SURFACES` and
        :data:`~fvsafc.derive.symbolic.REACHING_LAWS`); the other kinds have their own.
    inputs : tuple of int, optional
        The states both estimators of the loop read
        (:func:`~fvsafc.control.estimator_inputs.estimator_inputs`); None: every state.
    """

    reference: sp.Expr
    basis: FuzzyBasis
    n_states: int
    eps_source: str = "oracle"
    filter_time: float = 0.01
    surface: str = "fast_terminal"
    reaching: str = "two_power"
    inputs: tuple[int, ...] | None = None

    def fuzzy_options(self) -> dict:
        """Keyword arguments of the fuzzy controllers' factories.

        Returns
        -------
        dict
            ``basis``, ``n_states``, ``eps_source``, ``filter_time``; with :attr:`inputs`
            also ``f_inputs``, ``g_inputs`` and the basis restricted to those states.
        """
        out = {"basis": self.basis, "n_states": self.n_states, "eps_source": self.eps_source,
               "filter_time": self.filter_time}
        if self.inputs is not None:
            out.update(basis=loop_basis(self.basis, self.inputs), f_inputs=self.inputs,
                       g_inputs=self.inputs)
        return out


def _fvsafc_params(gains: Mapping) -> FVSAFCParams:
    return FVSAFCParams.from_flat(**{k: gains[k] for k in FVSAFC_GAINS})


def _loop_fvsafc(name: str) -> Callable[[LoopContext, dict], LoopController]:
    def build(ctx: LoopContext, gains: dict) -> LoopController:
        return fvsafc_controller(_fvsafc_params(gains), ctx.reference, name=name,
                                 **ctx.fuzzy_options())
    return build


def _loop_fvsafc_gd(ctx: LoopContext, gains: dict) -> LoopController:
    return fvsafc_gradient(_fvsafc_params(gains), ctx.reference, gamma=gains["gamma"],
                           **ctx.fuzzy_options())


def _loop_fvsafc_linear_reach(ctx: LoopContext, gains: dict) -> LoopController:
    return fvsafc_linear_reach(_fvsafc_params(gains), ctx.reference, k=gains["k"],
                               **ctx.fuzzy_options())


def sliding_gain_names(surface: str, reaching: str) -> tuple[str, ...]:
    """The gains of a ``sliding`` loop: the surface's, the reaching law's and those of (14).

    Parameters
    ----------
    surface, reaching : str
        Keys of :data:`fvsafc.derive.symbolic.SURFACES` and
        :data:`~fvsafc.derive.symbolic.REACHING_LAWS`.

    Returns
    -------
    tuple of str
        Surface parameters, reaching-law parameters (in the symbolic core's order), then
        ``lambda1, lambda2, alpha1, alpha2``.

    Raises
    ------
    ParameterError
        For an unknown surface or reaching law, listing the known ones.
    """
    if surface not in SURFACES:
        raise ParameterError(f"surface must be one of {list(SURFACES)}, got {surface!r}")
    if reaching not in REACHING_LAWS:
        raise ParameterError(f"reaching must be one of {list(REACHING_LAWS)}, got {reaching!r}")
    return (*(p.name for p in SURFACES[surface][1]), *(p.name for p in REACHING_LAWS[reaching][1]),
            *ADAPTIVE_GAINS)


def _loop_sliding(ctx: LoopContext, gains: dict) -> LoopController:
    names = sliding_gain_names(ctx.surface, ctx.reaching)
    missing = [g for g in names if g not in gains]
    if missing:
        raise ParameterError(f"missing gain(s) {missing} of surface {ctx.surface!r} and "
                             f"reaching law {ctx.reaching!r}")
    n_s, n_r = len(SURFACES[ctx.surface][1]), len(REACHING_LAWS[ctx.reaching][1])
    values = [float(gains[g]) for g in names]
    ctrl = sliding_controller(ctx.surface, ctx.reaching, values[:n_s], values[n_s:n_s + n_r],
                              values[n_s + n_r:], ctx.reference, **ctx.fuzzy_options(),
                              info={g: gains[g] for g in names})
    # The admissible sets of the chosen laws (e.g. 0 < gamma < 1 for the terminal surface,
    # which is finite-time sliding only then), as python-control's run-time gains meet them.
    check_admissible(ctrl)
    return ctrl


def _loop_linear_smc(ctx: LoopContext, gains: dict) -> LoopController:
    return linear_smc(gains["c"], gains["K"], ctx.reference, Phi=gains["Phi"])


def _loop_linear_smc_sgn(ctx: LoopContext, gains: dict) -> LoopController:
    return linear_smc(gains["c"], gains["K"], ctx.reference, sign=True)


def _loop_gd_fuzzy(ctx: LoopContext, gains: dict) -> LoopController:
    return gd_fuzzy(gains["c"], gains["K"], gains["gamma"], ctx.reference, Phi=gains["Phi"],
                    **ctx.fuzzy_options())


# ----------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the suite.

    Attributes
    ----------
    name : str
        Key of :data:`CONTROLLERS`, the ``--controller`` choice, ``controller.kind`` of files.
    description : str
        One line for tables and help texts, citing the paper's equations.
    gains : GainSchema
        The gains of one loop and their constraints.
    build_loop : callable
        ``(LoopContext, checked gains) -> LoopController`` for one loop.
    grid : TuningGrid
        Its tuning grid (no axes: the paper's gains, not searched).
    compared : bool
        Whether the comparison runs it (:data:`CONTROLLER_NAMES`); ``sliding`` is a
        building block of experiment files, not a controller of the comparison.
    """

    name: str
    description: str
    gains: GainSchema
    build_loop: Callable[[LoopContext, dict], LoopController]
    grid: TuningGrid = field(default_factory=TuningGrid)
    compared: bool = True

    def loop_gains(self, gains: Mapping, paper: FVSAFCParams | None = None) -> dict:
        """The checked gains of one loop: ``gains`` completed by the defaults.

        Parameters
        ----------
        gains : mapping
            Given gains of the loop.
        paper : FVSAFCParams, optional
            The loop's paper gains (defaults of the fvsafc family).

        Returns
        -------
        dict
            As :meth:`GainSchema.check`.

        Raises
        ------
        ParameterError
            Naming the controller and the violated constraint.
        """
        try:
            checked = self.gains.check(self.gains.with_defaults(gains, paper))
            if set(FVSAFC_GAINS) <= set(checked):   # the admissible sets of (2), (14), (15)
                FVSAFCParams.from_flat(**{g: checked[g] for g in FVSAFC_GAINS})
            return checked
        except ParameterError as exc:
            raise ParameterError(f"controller {self.name!r}: {exc}") from None

    def build(self, ctx: LoopContext, gains: Mapping) -> LoopController:
        """One loop's controller from complete gains.

        Parameters
        ----------
        ctx : LoopContext
            Reference, basis and eps source of the loop.
        gains : mapping
            Every gain of :attr:`gains` (defaults already applied).

        Returns
        -------
        LoopController
            Named :attr:`name`.
        """
        return self.build_loop(ctx, self.gains.check(gains))


_FAMILY_GAINS = dict(optional=FVSAFC_GAINS, integer=_FVSAFC_INTEGERS, defaults=_paper_defaults)
#: The gains of (14), after the surface's and the reaching law's in a ``sliding`` loop.
ADAPTIVE_GAINS = ("lambda1", "lambda2", "alpha1", "alpha2")
#: Every gain a ``sliding`` loop may take (those of its pair are required, see
#: :func:`sliding_gain_names`).
_SLIDING_GAINS = tuple(dict.fromkeys(
    [p.name for _, ps in SURFACES.values() for p in ps]
    + [p.name for _, ps in REACHING_LAWS.values() for p in ps] + list(ADAPTIVE_GAINS)))


def _sliding_defaults(paper: FVSAFCParams | None) -> dict:
    # As the fvsafc family: the paper's gains of (2), (14), (15) on a built-in example (the
    # default pair is the paper's), alpha1/alpha2 = 3/5 of (14) on a user plant.
    return _paper_defaults(paper)
_LINEAR_AXES = {"slow_pole": SLOW_POLES, "K_fraction": K_FRACTIONS}

#: name -> spec, in table order (the comparison's rows).
CONTROLLERS: dict[str, ControllerSpec] = {spec.name: spec for spec in (
    ControllerSpec(
        "fvsafc", "FVSAFC (15), adaptive law (14), paper's gains",
        GainSchema(**_FAMILY_GAINS), _loop_fvsafc("fvsafc")),
    ControllerSpec(
        "fvsafc-tuned", "FVSAFC (15), (14); k1, k2, sigma1, sigma2 by the tuning procedure",
        GainSchema(**_FAMILY_GAINS), _loop_fvsafc("fvsafc-tuned"),
        TuningGrid({"k_scale": K_SCALES, "sigma1_scale": SIGMA1_SCALES,
                    "sigma2_scale": SIGMA2_SCALES}, _fvsafc_point)),
    ControllerSpec(
        "linear-smc", "linear SMC, K sat(s/Phi), no model",
        GainSchema(required=("c", "K", "Phi"), positive=frozenset({"c", "K", "Phi"})),
        _loop_linear_smc,
        TuningGrid(_LINEAR_AXES, _linear_point, {"layer_pole": (LAYER_POLE,)})),
    ControllerSpec(
        "linear-smc-sgn", "linear SMC, K sgn(s), no model",
        GainSchema(required=("c", "K"), positive=frozenset({"c", "K"})),
        _loop_linear_smc_sgn,
        TuningGrid({"slow_pole": SLOW_POLES, "K_fraction": SGN_K_FRACTIONS}, _sgn_point)),
    ControllerSpec(
        "gd-fuzzy", "ref. [19] style: linear surface, fuzzy f_hat, g_hat, v' = gamma s Phi",
        GainSchema(required=("c", "K", "Phi", "gamma"),
                   positive=frozenset({"c", "K", "Phi", "gamma"})),
        _loop_gd_fuzzy,
        TuningGrid({**_LINEAR_AXES, "gamma": GD_GAMMAS}, _gd_point,
                   {"layer_pole": (LAYER_POLE,)})),
    ControllerSpec(
        "fvsafc-gd", "ablation: (15) with v' = gamma s Phi for (14)",
        GainSchema(required=("gamma",), positive=frozenset({"gamma"}), **_FAMILY_GAINS),
        _loop_fvsafc_gd, TuningGrid({"gamma": ABLATION_GAMMAS}, _gamma_point)),
    ControllerSpec(
        "fvsafc-linear-reach", "ablation: (15) with reaching law k s for the two-power law",
        GainSchema(required=("k",), positive=frozenset({"k"}), **_FAMILY_GAINS),
        _loop_fvsafc_linear_reach, TuningGrid({"k": LINEAR_REACH_GAINS}, _k_point)),
    ControllerSpec(
        "sliding", "surface and reaching law by name (controller.surface, controller.reaching), "
        "fuzzy estimates (5)-(7) adapted by (14)",
        GainSchema(optional=_SLIDING_GAINS, positive=frozenset(_SLIDING_GAINS),
                   integer=_FVSAFC_INTEGERS, defaults=_sliding_defaults, partial=True),
        _loop_sliding, compared=False),
)}

#: Names of the controllers of the comparison, in table order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(n for n, spec in CONTROLLERS.items() if spec.compared)


def controller_spec(name: str) -> ControllerSpec:
    """The registry entry ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.

    Returns
    -------
    ControllerSpec
        The entry.

    Raises
    ------
    ParameterError
        For an unknown name, listing the known ones.
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ParameterError(f"controller must be one of {list(CONTROLLER_NAMES)}, "
                             f"got {name!r}") from None


def loop_gains(name: str, gains: Mapping, paper: FVSAFCParams | None = None) -> dict:
    """The checked gains of one loop of controller ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.
    gains : mapping
        Given gains of the loop.
    paper : FVSAFCParams, optional
        The loop's paper gains (defaults of the fvsafc family).

    Returns
    -------
    dict
        As :meth:`ControllerSpec.loop_gains`.
    """
    return controller_spec(name).loop_gains(gains, paper)


def per_loop_gains(gains, n_loops: int, name: str) -> list[dict]:
    """``gains`` as one dict per loop: a single mapping is shared by every loop.

    Parameters
    ----------
    gains : mapping or sequence of mappings
        Shared gains, or one mapping per loop.
    n_loops : int
        Number of loops.
    name : str
        Controller name, for messages.

    Returns
    -------
    list of dict
        ``n_loops`` independent copies.
    """
    if isinstance(gains, Mapping):
        return [dict(gains) for _ in range(n_loops)]
    gains = list(gains) if isinstance(gains, (list, tuple)) else [gains]
    if len(gains) != n_loops or not all(isinstance(g, Mapping) for g in gains):
        raise ParameterError(f"controller {name!r}: gains must be a mapping or one mapping per "
                             f"loop ({n_loops}), got {gains!r}")
    return [dict(g) for g in gains]


def build_controllers(setup, name: str, gains, eps_source: str = "oracle", *,
                      basis=None) -> list[LoopController]:
    """The per-loop controllers ``name`` on ``setup`` with explicit ``gains``.

    Parameters
    ----------
    setup : object
        References, basis and the paper's gains per loop (see the module notes).
    name : str
        A key of :data:`CONTROLLERS`.
    gains : mapping or sequence of mappings
        Gains for every loop (one mapping) or per loop, as the spec's :class:`GainSchema`
        names them; the fvsafc family's gains of (2), (14), (15) default to
        ``setup.paper_gains``.
    eps_source : {"oracle", "measured"}
        Source of eps (9) for the fuzzy controllers.
    basis : {"full", "loop"} or sequence of sequences of int, optional
        The states each loop's estimators read
        (:func:`~fvsafc.control.estimator_inputs.estimator_inputs`): ``"loop"`` gives
        ``m^2`` rules per estimator instead of ``m^(2n)``. Default: the setup's ``inputs``
        (every state when it has none).

    Returns
    -------
    list of LoopController
        One per loop.
    """
    spec = controller_spec(name)
    if not all(hasattr(setup, a) for a in ("references", "basis", "paper_gains")):
        # get_example's (plant, controllers) has none of them.
        raise ParameterError(f"setup must be an Example (fvsafc.examples.registry.EXAMPLES, "
                             f"or study_subject(FILE) for a plant's file), got "
                             f"{type(setup).__name__}")
    refs = setup.references
    per_loop = per_loop_gains(gains, len(refs), name)
    inputs = (estimator_inputs(basis, len(refs)) if basis is not None
              else tuple(getattr(setup, "inputs", ())))
    if inputs == estimator_inputs("full", len(refs)):
        inputs = ()    # every state: the full basis as before
    # The file's dirty-derivative time constant of measured eps: compare and report had built
    # every loop with the default and so differed from simulate FILE.
    filter_time = getattr(setup, "filter_time", LoopContext.filter_time)
    out = []
    for i, g in enumerate(per_loop):
        ctx = LoopContext(refs[i], setup.basis, 2 * len(refs), eps_source, filter_time,
                          inputs=inputs[i] if inputs else None)
        out.append(spec.build_loop(ctx, spec.loop_gains(g, setup.paper_gains[i])))
    return out
