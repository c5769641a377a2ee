"""Controllers for one loop: the FVSAFC of (15) and the baselines, as the simulator runs them.

A :class:`LoopController` names a surface and a reaching law (a pair compiled by
:mod:`fvsafc.control.laws` from the symbolic derivation), an adaptation (the terminal law (14),
the gradient law ``v' = gamma s Phi`` of the baselines, or none) with its fuzzy bases (5)-(7),
the source of the approximation error eps (9) and the reference ``xd(t)``. Factories build the
paper's controller and each baseline:

- :func:`fvsafc_controller` -- surface (2), two-power reaching law, adaptive law (14): control
  law (15);
- :func:`fvsafc_gradient` -- the same with the gradient law in place of (14) (ablation);
- :func:`fvsafc_linear_reach` -- the same with a linear reaching law ``k s`` (ablation);
- :func:`linear_smc` -- ``s = e' + c e``, ``u = xd'' - c e' - K sat(s/Phi)`` (or ``K sgn s``);
- :func:`gd_fuzzy` -- linear surface, fuzzy estimates, gradient law, ``K sat(s/Phi)`` (ref. [19]).

The controllers are selected by name through :mod:`fvsafc.control.registry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
import sympy as sp

from fvsafc.common.checks import real_number, sequence
from fvsafc.common.errors import ParameterError
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.control.laws import PAIRS
from fvsafc.control.params import (
    AdaptiveLawParams,
    FVSAFCParams,
    ReachingLawParams,
    SurfaceParams,
)
from fvsafc.derive.symbolic import REACHING_LAWS, SURFACES
from fvsafc.model.plant import t as t_sym

__all__ = ["LoopController", "ADAPTATIONS", "EPS_SOURCES", "OPEN_LOOP_PAIR", "fvsafc_controller",
           "sliding_controller", "fvsafc_gradient", "fvsafc_linear_reach", "linear_smc", "gd_fuzzy",
           "open_loop", "gain_names", "check_admissible", "check_filter_times"]

#: Adaptation kinds and their codes in the compiled loop.
ADAPTATIONS = {"none": 0, "terminal": 1, "gradient": 2}
#: (surface, reaching) of a loop left open: u = 0 (for delay-equation tests and plant studies).
OPEN_LOOP_PAIR = ("none", "none")
#: Sources of eps (9): the true f + g + d, or a filtered-derivative acceleration minus u.
EPS_SOURCES = {"oracle": 0, "measured": 1}


@dataclass(frozen=True)
class LoopController:
    """One loop's controller.

    Parameters
    ----------
    name : str
        Controller name (``fvsafc``, ``linear-smc``...).
    surface, reaching : str
        A pair of :data:`fvsafc.control.laws.PAIRS`.
    surface_params, reaching_params : tuple of float
        In the order of ``ControlLawDerivation.params``.
    reference : sympy.Expr
        ``xd(t)``; its derivatives are taken symbolically.
    adaptation : {"none", "terminal", "gradient"}
        Weight update: adaptive law (14), the gradient law ``v' = gamma s Phi`` or none.
    adaptation_params : tuple of float
        ``(lambda1, lambda2, alpha1, alpha2)`` for ``terminal``; ``(gamma,)`` for ``gradient``.
    basis_f, basis_g : FuzzyBasis, optional
        Bases (5)-(7) of the f- and g-estimators (both needed unless ``adaptation == "none"``).
    f_inputs, g_inputs : tuple of int
        Indices into the current (f) and delayed (g) state fed to the bases.
    eps_source : {"oracle", "measured"}
        Source of the approximation error eps (9).
    filter_time : float
        Time constant (s) of the dirty derivative used by ``measured``.
    info : dict
        Free-form notes (the flat gains...), not part of equality.
    """

    name: str
    surface: str
    reaching: str
    surface_params: tuple[float, ...]
    reaching_params: tuple[float, ...]
    reference: sp.Expr
    adaptation: str = "none"
    adaptation_params: tuple[float, ...] = ()
    basis_f: FuzzyBasis | None = None
    basis_g: FuzzyBasis | None = None
    f_inputs: tuple[int, ...] = ()
    g_inputs: tuple[int, ...] = ()
    eps_source: str = "oracle"
    filter_time: float = 0.01
    info: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if (self.surface, self.reaching) not in (*PAIRS, OPEN_LOOP_PAIR):
            raise ParameterError(f"(surface, reaching) must be one of {PAIRS}, "
                                 f"got {(self.surface, self.reaching)}")
        if self.adaptation not in ADAPTATIONS:
            raise ParameterError(f"adaptation must be one of {sorted(ADAPTATIONS)}, "
                                 f"got {self.adaptation!r}")
        if self.eps_source not in EPS_SOURCES:
            raise ParameterError(f"eps_source must be one of {sorted(EPS_SOURCES)}, "
                                 f"got {self.eps_source!r}")
        if not real_number("filter_time", self.filter_time) > 0:
            raise ParameterError(f"filter_time must be > 0, got {self.filter_time}")
        ref = sp.sympify(self.reference)
        if not isinstance(ref, sp.Expr):
            raise ParameterError(f"reference must be a sympy expression in t, got "
                                 f"{type(self.reference).__name__} {self.reference!r}")
        # A reference parsed elsewhere may carry its own Symbol("t") (other assumptions):
        # unify it with the plant's t so the derivatives and the compiled loop agree.
        ref = ref.xreplace({s: t_sym for s in ref.free_symbols if s.name == "t"})
        if ref.free_symbols - {t_sym}:
            raise ParameterError(f"reference must depend on t only, got {ref}")
        object.__setattr__(self, "reference", ref)
        for name in ("surface_params", "reaching_params", "adaptation_params"):
            items = sequence(name, getattr(self, name))
            values = tuple(real_number(f"{name}[{j}]", v) for j, v in enumerate(items))
            if not all(np.isfinite(values)):
                raise ParameterError(f"{name} must be finite, got {values}")
            object.__setattr__(self, name, values)
        for name, names in _law_gain_names(self.surface, self.reaching).items():
            if len(getattr(self, name)) != len(names):
                raise ParameterError(
                    f"{name} of ({self.surface}, {self.reaching}) must hold {len(names)} "
                    f"value(s) ({', '.join(names) or 'none'}), got {getattr(self, name)}")
        if self.adaptation != "none":
            if self.basis_f is None or self.basis_g is None:
                raise ParameterError(f"adaptation {self.adaptation!r} needs basis_f and basis_g")
            for name in ("basis_f", "basis_g"):
                if not isinstance(getattr(self, name), FuzzyBasis):
                    raise ParameterError(f"{name} must be a FuzzyBasis, got "
                                         f"{type(getattr(self, name)).__name__}")
            for name in ("f_inputs", "g_inputs"):
                idx = sequence(name, getattr(self, name))
                if not all(isinstance(i, (int, np.integer)) and not isinstance(i, bool)
                           and i >= 0 for i in idx):
                    raise ParameterError(f"{name} must hold state indices (integers >= 0), "
                                         f"got {getattr(self, name)!r}")
                object.__setattr__(self, name, tuple(int(i) for i in idx))
            if len(self.f_inputs) != self.basis_f.n_inputs:
                raise ParameterError(f"f_inputs must have {self.basis_f.n_inputs} indices, "
                                     f"got {self.f_inputs}")
            if len(self.g_inputs) != self.basis_g.n_inputs:
                raise ParameterError(f"g_inputs must have {self.basis_g.n_inputs} indices, "
                                     f"got {self.g_inputs}")
            need = {"terminal": 4, "gradient": 1}[self.adaptation]
            if len(self.adaptation_params) != need:
                raise ParameterError(f"adaptation {self.adaptation!r} takes {need} parameters, "
                                     f"got {self.adaptation_params}")
            if any(v <= 0 for v in self.adaptation_params):
                raise ParameterError(f"adaptation parameters must be > 0, got "
                                     f"{self.adaptation_params}")

    @property
    def uses_fuzzy(self) -> bool:
        """Whether the loop adapts fuzzy estimates (5)-(7) of f and g.

        Returns
        -------
        bool
            ``adaptation != "none"``.
        """
        return self.adaptation != "none"

    def reference_derivatives(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """The reference and its first two derivatives (Assumption 1).

        Returns
        -------
        tuple of sympy.Expr
            ``(xd, xd', xd'')`` by symbolic differentiation.
        """
        xd = self.reference
        return xd, sp.diff(xd, t_sym), sp.diff(xd, t_sym, 2)


#: Parameters of each weight update, in the order of ``LoopController.adaptation_params``.
_ADAPTATION_NAMES = {"none": (), "terminal": ("lambda1", "lambda2", "alpha1", "alpha2"),
                     "gradient": ("gamma",)}


def gain_names(controller: LoopController) -> dict[str, tuple[str, ...]]:
    """The names of a controller's gains, per parameter tuple.

    Parameters
    ----------
    controller : LoopController
        The loop's controller.

    Returns
    -------
    dict
        ``surface_params``, ``reaching_params`` (the symbols of the derivation, e.g. ``sigma1,
        sigma2, mu1, mu2`` and ``k1, k2, omega1, omega2`` for (15)) and ``adaptation_params``.
    """
    return {**_law_gain_names(controller.surface, controller.reaching),
            "adaptation_params": _ADAPTATION_NAMES[controller.adaptation]}


def _law_gain_names(surface: str, reaching: str) -> dict[str, tuple[str, ...]]:
    # The parameters of the derivation (ControlLawDerivation.params: the surface's, then the
    # reaching law's), read from its tables without deriving the law.
    if (surface, reaching) == OPEN_LOOP_PAIR:
        return {"surface_params": (), "reaching_params": ()}
    return {"surface_params": tuple(x.name for x in SURFACES[surface][1]),
            "reaching_params": tuple(x.name for x in REACHING_LAWS[reaching][1])}


def check_admissible(controller: LoopController) -> None:
    """Check a controller's gains against the admissible sets of its laws.

    The gains of every law here are positive; (2), (15) and (14) add their own sets
    (:class:`~fvsafc.control.params.SurfaceParams` and the others), and the terminal surface's
    exponent lies in (0, 1).

    Parameters
    ----------
    controller : LoopController
        The loop's controller.

    Raises
    ------
    ParameterError
        ``<constraint>, got <value>``, naming the gain.
    """
    values = (controller.surface, controller.reaching, controller.adaptation,
              controller.surface_params, controller.reaching_params, controller.adaptation_params)
    # The verdict depends on these values alone, which a LoopController holds as strings and
    # tuples of floats: a set that passed is remembered by value (every run checks its loops,
    # 0.04 ms a loop). Values of other types are checked every time; a refusal always is.
    if (all(type(v) is str for v in values[:3])
            and all(type(p) is tuple and all(type(v) is float for v in p) for p in values[3:])):
        _admissible_gains(*values)
    else:
        _check_gains(*values)


@lru_cache(maxsize=1024)
def _admissible_gains(*values) -> None:
    """:func:`_check_gains`, remembered for the values that pass (it raises for the others)."""
    _check_gains(*values)


def _check_gains(surface: str, reaching: str, adaptation: str, surface_params: tuple,
                 reaching_params: tuple, adaptation_params: tuple) -> None:
    """The checks of :func:`check_admissible` on a controller's laws and gains."""
    params = {"surface_params": surface_params, "reaching_params": reaching_params,
              "adaptation_params": adaptation_params}
    names_of = {**_law_gain_names(surface, reaching),
                "adaptation_params": _ADAPTATION_NAMES[adaptation]}
    for part, names in names_of.items():
        for name, value in zip(names, params[part]):
            if not value > 0:
                raise ParameterError(f"{name} must be > 0, got {value:g}")
    if surface == "fast_terminal":
        SurfaceParams(*surface_params)
    elif surface == "terminal" and not surface_params[1] < 1:
        raise ParameterError(f"gamma of the terminal surface must lie in (0, 1), got "
                             f"{surface_params[1]:g}")
    if reaching == "two_power":
        ReachingLawParams(*reaching_params)
    if adaptation == "terminal":
        AdaptiveLawParams(*adaptation_params)


def open_loop(reference: sp.Expr = sp.Integer(0), *, name: str = "open-loop") -> LoopController:
    """No control, ``u = 0``; the error is still measured against ``reference``.

    Parameters
    ----------
    reference : sympy.Expr
        ``xd(t)``.
    name : str
        Controller name.

    Returns
    -------
    LoopController
        The open pair :data:`OPEN_LOOP_PAIR` without adaptation.
    """
    return LoopController(name, *OPEN_LOOP_PAIR, (), (), reference)


def _bases(basis: FuzzyBasis | None, n_states: int, f_inputs, g_inputs):
    if isinstance(n_states, bool) or not isinstance(n_states, (int, np.integer)) \
            or n_states < 1:
        raise ParameterError(f"n_states must be a positive integer, got "
                             f"{type(n_states).__name__} {n_states!r}")
    if basis is not None and not isinstance(basis, FuzzyBasis):
        raise ParameterError(f"basis must be a FuzzyBasis (FuzzyBasis.uniform(n) is the "
                             f"paper's), got {type(basis).__name__} {basis!r}")
    basis = basis or FuzzyBasis.uniform(n_states)
    f_in = tuple(range(n_states)) if f_inputs is None else sequence("f_inputs", f_inputs)
    g_in = tuple(range(n_states)) if g_inputs is None else sequence("g_inputs", g_inputs)
    return basis, f_in, g_in


def fvsafc_controller(params: FVSAFCParams, reference: sp.Expr, *,
                      basis: FuzzyBasis | None = None, n_states: int = 4,
                      f_inputs: Sequence[int] | None = None,
                      g_inputs: Sequence[int] | None = None, eps_source: str = "oracle",
                      filter_time: float = 0.01, name: str = "fvsafc") -> LoopController:
    """The paper's controller: surface (2), adaptive law (14), control law (15).

    Parameters
    ----------
    params : FVSAFCParams
        Gains of (2), (14) and (15).
    reference : sympy.Expr
        ``xd(t)``.
    basis : FuzzyBasis, optional
        Basis (5)-(7) of both estimators. Default: three Gaussian sets centred at -1, 0, 1
        with width 1 on each of the ``n_states`` inputs, as in Example 2 (45).
    n_states : int
        Number of plant states the estimators read when ``basis``, ``f_inputs`` or
        ``g_inputs`` are not given.
    f_inputs, g_inputs : sequence of int, optional
        Indices of the current (f) and delayed (g) states fed to the bases; default all.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    filter_time : float
        Time constant (s) of the dirty derivative of ``measured``.
    name : str
        Controller name.

    Returns
    -------
    LoopController
        ``fast_terminal`` surface, ``two_power`` reaching law, ``terminal`` adaptation.
    """
    if not isinstance(params, FVSAFCParams):
        raise ParameterError("params must be FVSAFCParams (FVSAFCParams.from_flat(...) builds "
                             f"it from the gains), got {type(params).__name__} {params!r}")
    basis, f_in, g_in = _bases(basis, n_states, f_inputs, g_inputs)
    a = params.adaptive
    return LoopController(
        name, "fast_terminal", "two_power",
        tuple(params.surface.as_dict().values()), tuple(params.reaching.as_dict().values()),
        reference, "terminal", (a.lambda1, a.lambda2, a.alpha1, a.alpha2), basis, basis,
        f_in, g_in, eps_source, filter_time, info={"params": params.as_dict()})



def sliding_controller(surface: str, reaching: str, surface_params: Sequence[float],
                       reaching_params: Sequence[float], adaptive: Sequence[float],
                       reference: sp.Expr, *, basis: FuzzyBasis | None = None,
                       n_states: int = 4, f_inputs: Sequence[int] | None = None,
                       g_inputs: Sequence[int] | None = None, eps_source: str = "oracle",
                       filter_time: float = 0.01, name: str = "sliding",
                       info: dict | None = None) -> LoopController:
    """A surface and a reaching law chosen by name, with the fuzzy estimates and (14).

    The control law is the one the symbolic core derives for the pair (as (15) for the
    paper's ``fast_terminal`` + ``two_power``); the estimates fhat, ghat of (5)-(7) adapt by
    (14).

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}
        Key of :data:`fvsafc.derive.symbolic.SURFACES`.
    reaching : {"two_power", "linear", "saturation", "sign"}
        Key of :data:`fvsafc.derive.symbolic.REACHING_LAWS`.
    surface_params, reaching_params : sequence of float
        In the order of the symbolic core's parameters of the surface and the law.
    adaptive : sequence of float
        ``(lambda1, lambda2, alpha1, alpha2)`` of (14).
    reference : sympy.Expr
        ``xd(t)``.
    basis : FuzzyBasis, optional
        Basis (5)-(7) of both estimators (default as :func:`fvsafc_controller`).
    n_states : int
        Plant states the estimators read when ``basis``, ``f_inputs`` or ``g_inputs`` are not
        given.
    f_inputs, g_inputs : sequence of int, optional
        Indices of the current (f) and delayed (g) states fed to the bases; default all.
    eps_source : {"oracle", "measured"}
        Source of eps (9).
    filter_time : float
        Time constant (s) of the dirty derivative of ``measured``.
    name : str
        Controller name.
    info : dict, optional
        Recorded with the controller (the gains by name).

    Returns
    -------
    LoopController
        With ``terminal`` adaptation (14).
    """
    basis, f_in, g_in = _bases(basis, n_states, f_inputs, g_inputs)
    return LoopController(
        name, surface, reaching, tuple(sequence("surface_params", surface_params)),
        tuple(sequence("reaching_params", reaching_params)), reference, "terminal",
        tuple(sequence("adaptive", adaptive)), basis, basis, f_in, g_in, eps_source,
        filter_time, info=dict(info or {}))


def fvsafc_gradient(params: FVSAFCParams, reference: sp.Expr, *, gamma: float,
                    name: str = "fvsafc-gd", **kw) -> LoopController:
    """Ablation: control law (15) with the gradient law ``v' = gamma s Phi`` for (14).

    Parameters
    ----------
    params : FVSAFCParams
        Gains of (2) and (15); the adaptive gains of (14) are unused.
    reference : sympy.Expr
        ``xd(t)``.
    gamma : float
        Gradient-law gain, > 0.
    name : str
        Controller name.
    **kw
        Passed to :func:`fvsafc_controller` (basis, eps source ...).

    Returns
    -------
    LoopController
        As :func:`fvsafc_controller` with ``gradient`` adaptation.
    """
    base = fvsafc_controller(params, reference, name=name, **kw)
    return replace(base, adaptation="gradient", adaptation_params=(gamma,),
                   info={**base.info, "gamma": gamma})


def fvsafc_linear_reach(params: FVSAFCParams, reference: sp.Expr, *, k: float,
                        name: str = "fvsafc-linear-reach", **kw) -> LoopController:
    """Ablation: surface (2) and adaptive law (14) with the linear reaching law ``k s``.

    Parameters
    ----------
    params : FVSAFCParams
        Gains of (2) and (14); the two-power gains of (15) are unused.
    reference : sympy.Expr
        ``xd(t)``.
    k : float
        Linear reaching-law gain, > 0.
    name : str
        Controller name.
    **kw
        Passed to :func:`fvsafc_controller`.

    Returns
    -------
    LoopController
        As :func:`fvsafc_controller` with the ``linear`` reaching law.
    """
    base = fvsafc_controller(params, reference, name=name, **kw)
    return replace(base, reaching="linear", reaching_params=(k,), info={**base.info, "k": k})


def linear_smc(c: float, K: float, reference: sp.Expr, *, Phi: float = 0.05, sign: bool = False,
               name: str | None = None) -> LoopController:
    """Linear SMC: ``s = e' + c e``, ``u = xd'' - c e' - K sat(s/Phi)`` (``K sgn s`` if ``sign``).

    No model knowledge: ``fhat = ghat = 0``.

    Parameters
    ----------
    c : float
        Slope of the surface.
    K : float
        Robust gain.
    reference : sympy.Expr
        ``xd(t)``.
    Phi : float
        Boundary-layer width of the saturation (unused with ``sign``).
    sign : bool
        Use ``K sgn(s)`` (the chattering reference) instead of the saturation.
    name : str, optional
        Default ``linear-smc`` or ``linear-smc-sgn``.

    Returns
    -------
    LoopController
        The ``linear`` surface with the ``saturation`` or ``sign`` reaching law.
    """
    # The gains by the registry's names (c, K, Phi), as --json and saved runs report them.
    if sign:
        return LoopController(name or "linear-smc-sgn", "linear", "sign", (c,), (K,), reference,
                              info={"params": {"c": c, "K": K}})
    return LoopController(name or "linear-smc", "linear", "saturation", (c,), (K, Phi), reference,
                          info={"params": {"c": c, "K": K, "Phi": Phi}})


def gd_fuzzy(c: float, K: float, gamma: float, reference: sp.Expr, *, Phi: float = 0.05,
             basis: FuzzyBasis | None = None, n_states: int = 4,
             f_inputs: Sequence[int] | None = None, g_inputs: Sequence[int] | None = None,
             eps_source: str = "oracle", filter_time: float = 0.01,
             name: str = "gd-fuzzy") -> LoopController:
    """Gradient-adaptive variable-structure fuzzy SMC in the style of ref. [19].

    Linear surface ``s = e' + c e``, fuzzy estimates (5)-(7) adapted by ``v' = gamma s Phi``,
    robust term ``K sat(s/Phi)``.

    Parameters
    ----------
    c, K : float
        Slope and robust gain.
    gamma : float
        Gradient-law gain, > 0.
    reference : sympy.Expr
        ``xd(t)``.
    Phi : float
        Boundary-layer width.
    basis, n_states, f_inputs, g_inputs, eps_source, filter_time
        As in :func:`fvsafc_controller`.
    name : str
        Controller name.

    Returns
    -------
    LoopController
        The ``linear`` surface, ``saturation`` reaching law, ``gradient`` adaptation.
    """
    basis, f_in, g_in = _bases(basis, n_states, f_inputs, g_inputs)
    return LoopController(name, "linear", "saturation", (c,), (K, Phi), reference, "gradient",
                          (gamma,), basis, basis, f_in, g_in, eps_source, filter_time,
                          info={"params": {"c": c, "K": K, "gamma": gamma, "Phi": Phi}})


def check_filter_times(controllers: Sequence[LoopController], dt: float) -> None:
    """Refuse a measured-eps loop whose dirty derivative is unstable at the control period.

    The filter ``a = (q' - z)/Tf, z <- z + dt a`` is stepped once per period: its error
    shrinks by ``1 - dt/Tf`` per step, so ``Tf <= dt/2`` never settles (at ``dt/2``) or grows
    geometrically (below), and the run diverges through eps of (14).

    Parameters
    ----------
    controllers : sequence of LoopController
        One per loop; only loops with ``eps_source == "measured"`` are checked.
    dt : float
        Control period (s).

    Returns
    -------
    None

    Raises
    ------
    ParameterError
        Naming the loop, the bound ``dt/2`` and the value.
    """
    for i, c in enumerate(controllers):
        if c.eps_source == "measured" and not c.filter_time > 0.5 * dt:
            raise ParameterError(f"loop {i + 1}: filter_time of the measured eps must be > "
                                 f"dt/2 = {0.5 * dt:g} s (its forward-Euler dirty derivative "
                                 f"is unstable at or below it), got {c.filter_time:g}")
