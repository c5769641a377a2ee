"""Compiled surfaces and control laws, generated from :mod:`fvsafc.derive.symbolic`.

For every (surface, reaching law) pair this module prints two numba functions from the
derivation, never from a retyped formula:

- ``surface_<surface>(e, edot, *surface_params)`` -- the surface, e.g. (2);
- ``u_<surface>_<reaching>(e, edot, s, fhat, ghat, xdd, *surface_params, *reaching_params)``
  -- the control law, e.g. (15) for ``fast_terminal`` + ``two_power``.

The simulator's step calls a third, ``step_<surface>_<reaching>(e, edot, fhat, ghat, xdd,
*params) -> (s, u)``, printed from both expressions at once
(:meth:`fvsafc.derive.symbolic.ControlLawDerivation.step_outputs`) so that they share their
powers: for (2) with (15), four pow calls instead of six
(:func:`fvsafc.codegen.printer.share_powers`). The C export prints the same function.

The same expressions are available as casadi functions (:func:`casadi_law`) for
optimisation-based analysis. Argument order is the order of ``ControlLawDerivation.params``.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType

import sympy as sp

from fvsafc.codegen import casadi_export, loader, printer
from fvsafc.derive import symbolic
from fvsafc.derive.symbolic import e, edot, fhat, ghat, s, xdd

__all__ = ["PAIRS", "LAW_IDS", "OPEN_LOOP", "law_module", "law_source", "law_functions_source",
           "law_function", "surface_function", "casadi_law", "law_arguments"]

#: The (surface, reaching law) pairs compiled into the simulator.
PAIRS: tuple[tuple[str, str], ...] = (
    ("fast_terminal", "two_power"),   # the paper's FVSAFC, (2) + (15)
    ("fast_terminal", "linear"),      # ablation: linear reaching law
    ("fast_terminal", "saturation"),
    ("linear", "saturation"),         # linear SMC and GD-fuzzy baselines
    ("linear", "sign"),               # linear SMC with sgn (chattering reference)
    ("linear", "two_power"),
    ("linear", "linear"),
    # Every other pair, for surfaces and reaching laws chosen by name (controller kind
    # ``sliding``); appended so that the codes above keep their values.
    ("fast_terminal", "sign"),
    ("terminal", "two_power"),
    ("terminal", "linear"),
    ("terminal", "saturation"),
    ("terminal", "sign"),
)

#: Code of each pair in the compiled loop's dispatch; ``OPEN_LOOP`` means u = 0, s = 0.
LAW_IDS: dict[tuple[str, str], int] = {pair: i for i, pair in enumerate(PAIRS)}
OPEN_LOOP = -1


def law_arguments(surface: str, reaching: str) -> tuple[sp.Symbol, ...]:
    """Argument symbols of ``u_<surface>_<reaching>`` in order.

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}
        Key of :data:`fvsafc.derive.symbolic.SURFACES`.
    reaching : {"two_power", "linear", "saturation", "sign"}
        Key of :data:`fvsafc.derive.symbolic.REACHING_LAWS`.

    Returns
    -------
    tuple of sympy.Symbol
        ``(e, edot, s, fhat, ghat, xdd)`` followed by the surface parameters and then the
        reaching-law parameters (``ControlLawDerivation.params``), e.g. ``sigma1, sigma2, mu1,
        mu2, k1, k2, omega1, omega2`` for control law (15).
    """
    deriv = symbolic.derive_control_law(surface, reaching)
    return (e, edot, s, fhat, ghat, xdd) + deriv.params


@cache
def law_functions_source() -> str:
    """Source of every compiled surface, law, the dispatch and the adaptive rate (no header).

    ``law_dispatch(law_id, e, edot, fhat, ghat, xdd, sp, rp) -> (s, u)`` selects a pair by its
    code in :data:`LAW_IDS`, with the surface and reaching parameters in arrays ``sp``, ``rp``.
    ``adaptive_rate(epsilon, lambda1, lambda2, alpha1, alpha2)`` is r(eps) of (14),
    ``v' = -r(eps) Phi``.

    Returns
    -------
    str
        Python source of the ``@njit`` functions ``surface_<surface>`` of every surface in
        :data:`PAIRS`, ``u_<surface>_<reaching>`` and ``step_<surface>_<reaching>`` of every
        pair, ``law_dispatch`` and ``adaptive_rate``, without
        :data:`fvsafc.codegen.printer.MODULE_HEADER`. Cached.
    """
    parts = []
    for surface in dict.fromkeys(sf for sf, _ in PAIRS):
        s_expr, s_params = symbolic.SURFACES[surface]
        parts.append(printer.function_source(
            f"surface_{surface}", [(x.name, x) for x in (e, edot) + s_params], s_expr,
            doc=f"Surface {surface}: s = {s_expr}"))
    for surface, reaching in PAIRS:
        deriv = symbolic.derive_control_law(surface, reaching)
        parts.append(printer.function_source(
            f"u_{surface}_{reaching}",
            [(x.name, x) for x in law_arguments(surface, reaching)], deriv.u,
            doc=f"Control law ({surface}, {reaching}): u = {deriv.u}"))
        parts.append(printer.function_source(
            f"step_{surface}_{reaching}", [(x.name, x) for x in deriv.step_inputs],
            deriv.step_outputs(),
            doc=f"Surface {surface} and control law ({surface}, {reaching}) in one pass, "
                f"powers shared: s = {deriv.s}; u = {deriv.u}"))
    lines = ["@njit(cache=True)",
             "def law_dispatch(law_id, e, edot, fhat, ghat, xdd, sp, rp):",
             '    """(s, u) of the pair with code law_id (see fvsafc.control.laws.LAW_IDS)."""']
    for (surface, reaching), code in LAW_IDS.items():
        n_s = len(symbolic.SURFACES[surface][1])
        n_r = len(symbolic.REACHING_LAWS[reaching][1])
        sargs = ", ".join(f"sp[{i}]" for i in range(n_s))
        rargs = ", ".join(f"rp[{i}]" for i in range(n_r))
        lines += [f"    if law_id == {code}:",
                  f"        return step_{surface}_{reaching}(e, edot, fhat, ghat, xdd, "
                  f"{', '.join(x for x in (sargs, rargs) if x)})"]
    lines.append("    return 0.0, 0.0")
    parts.append("\n".join(lines) + "\n")
    rate = symbolic.adaptive_law_rate()
    parts.append(printer.function_source(
        "adaptive_rate", [(x.name, x) for x in (symbolic.eps, symbolic.lambda1, symbolic.lambda2,
                                                  symbolic.alpha1, symbolic.alpha2)], rate,
        doc=f"Adaptive law (14): v' = -r(eps) Phi with r = {rate}"))
    return "\n\n".join(parts)


@cache
def law_source() -> str:
    """Source of the stand-alone generated module of every compiled surface and law.

    Returns
    -------
    str
        :data:`fvsafc.codegen.printer.MODULE_HEADER` followed by
        :func:`law_functions_source`. Cached.
    """
    return printer.MODULE_HEADER + "\n\n" + law_functions_source()


def law_module() -> ModuleType:
    """The compiled module (written to the cache directory and imported once).

    Filed in the cache under the digest of this module's sources and the sympy version, so a
    fresh process (a sweep, a cluster worker) loads it without deriving the laws again.

    Returns
    -------
    module
        The module of :func:`law_source`, loaded by
        :func:`fvsafc.codegen.loader.load_indexed`; its functions compile on first call.
    """
    # Per cache directory: a plant module finds the law module beside it.
    return _law_module(str(loader.cache_dir()))


@cache
def _law_module(cache_dir: str) -> ModuleType:
    import numba

    key = loader.source_digest(__name__, extra=f"sympy {sp.__version__} numba {numba.__version__}")
    return loader.load_indexed("control_law", key[:20], law_source)


def law_function(surface: str = "fast_terminal", reaching: str = "two_power"):
    """The compiled control law of a pair, e.g. (15) by default.

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}, optional
        Key of :data:`fvsafc.derive.symbolic.SURFACES`; by default the paper's surface (2).
    reaching : {"two_power", "linear", "saturation", "sign"}, optional
        Key of :data:`fvsafc.derive.symbolic.REACHING_LAWS`; by default the two-power
        reaching law of (15).

    Returns
    -------
    numba.core.registry.CPUDispatcher
        ``u_<surface>_<reaching>(e, edot, s, fhat, ghat, xdd, *params)``, the control input
        ``u``, with the arguments of :func:`law_arguments`.

    Raises
    ------
    ValueError
        If the pair is not one of :data:`PAIRS`.
    """
    if (surface, reaching) not in PAIRS:
        raise ValueError(f"(surface, reaching) must be one of {PAIRS}, got {(surface, reaching)}")
    return getattr(law_module(), f"u_{surface}_{reaching}")


def surface_function(surface: str = "fast_terminal"):
    """The compiled surface, e.g. (2) by default.

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}, optional
        Key of :data:`fvsafc.derive.symbolic.SURFACES`; by default the paper's surface (2).

    Returns
    -------
    numba.core.registry.CPUDispatcher
        ``surface_<surface>(e, edot, *surface_params)``, the value of ``s``; for (2) the
        parameters are ``sigma1, sigma2, mu1, mu2``.
    """
    return getattr(law_module(), f"surface_{surface}")


def casadi_law(surface: str = "fast_terminal", reaching: str = "two_power"):
    """casadi Function ``(e, edot, s, fhat, ghat, xdd, *params) -> (surface, u, sdot)``.

    ``surface`` is the surface evaluated at (e, edot); ``sdot`` the closed loop with
    ``Delta = f + g + d - fhat - ghat`` appended as the last input.

    Parameters
    ----------
    surface : {"fast_terminal", "linear", "terminal"}, optional
        Key of :data:`fvsafc.derive.symbolic.SURFACES`; by default the paper's surface (2).
    reaching : {"two_power", "linear", "saturation", "sign"}, optional
        Key of :data:`fvsafc.derive.symbolic.REACHING_LAWS`; by default the two-power
        reaching law of (15).

    Returns
    -------
    casadi.Function
        Named ``law_<surface>_<reaching>``, with the scalar inputs of :func:`law_arguments`
        then ``Delta``, and the outputs ``surface`` (e.g. (2)), ``u`` (e.g. (15)) and ``sdot``
        (e.g. the closed loop (22)).
    """
    deriv = symbolic.derive_control_law(surface, reaching)
    inputs = law_arguments(surface, reaching)
    delta = sp.Symbol("Delta", real=True)
    closed = deriv.closed_loop.subs(symbolic.f, delta + fhat + ghat).subs(
        {symbolic.g: 0, symbolic.d: 0})
    return casadi_export.casadi_function(
        f"law_{surface}_{reaching}", inputs + (delta,),
        {"surface": deriv.s, "u": deriv.u, "sdot": sp.expand(closed)})
