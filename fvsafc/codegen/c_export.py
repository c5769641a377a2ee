"""The embedded controller as a self-contained C99 library, generated from the derivation.

:func:`c_library` returns the text of two files for the loops of one experiment:

- ``fvsafc_controller.h`` -- the documented interface: sizes, the caller-owned state struct,
  ``fvsafc_init`` and ``fvsafc_step`` (no allocation, no global state, no I/O);
- ``fvsafc_controller.c`` -- per loop the surface (2) and the control law (15) (or the loop's
  surface and reaching law) in one function that shares their powers, as the simulator's
  step does, and the rate of the adaptive law (14), all printed from
  :mod:`fvsafc.derive.symbolic` by :mod:`fvsafc.codegen.c_printer`; the fuzzy basis (5)-(7),
  the estimates and the Euler step of (14) (:mod:`fvsafc.codegen.c_runtime`); the loop's
  constants as exact hexadecimal literals; and one step, written out loop by loop in the order
  of the simulator's compiled loop (:mod:`fvsafc.simulation.loop_template`).

Double precision by default; ``-DFVSAFC_FLOAT`` builds the same code in single precision.
This module only prints: the caller (:mod:`fvsafc.deploy`) supplies the loops' data as
:class:`LoopTables`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvsafc.codegen.c_printer import C_HELPERS, c_comment, c_function_source
from fvsafc.codegen.c_runtime import RUNTIME_C
from fvsafc.derive import symbolic

__all__ = ["LoopTables", "c_library", "state_fields", "HEADER", "SOURCE"]

#: File names of the library.
HEADER = "fvsafc_controller.h"
SOURCE = "fvsafc_controller.c"

#: Outputs of the last step kept in the state, per loop, in struct order.
_OUTPUTS = ("u", "s", "e", "edot", "fhat", "ghat", "eps", "v_norm")


@dataclass(frozen=True)
class LoopTables:
    """One loop's controller, as the C library needs it.

    Attributes
    ----------
    name : str
        Controller name (for comments).
    surface, reaching : str
        Keys of :data:`fvsafc.derive.symbolic.SURFACES` and ``REACHING_LAWS``; ``"none"`` for
        both leaves the loop open (u = 0, s = 0).
    surface_params, reaching_params : tuple of float
        In the order of ``ControlLawDerivation.params``.
    adaptation : {"none", "terminal", "gradient"}
        Adaptive law (14), the gradient law ``v' = gamma s Phi``, or none (no fuzzy part).
    adaptation_params : tuple of float
        ``(lambda1, lambda2, alpha1, alpha2)`` of (14), ``(gamma,)`` of the gradient law.
    eps_source : {"oracle", "measured"}
        eps (9) from the lumped ``f + g + d`` handed to the step, or from the filtered
        derivative of the measured velocity minus the previous u.
    filter_time : float
        Time constant of the measured-eps filter (s).
    f_inputs, g_inputs : tuple of int
        State indices of the inputs of ``phi(x)`` and ``phi(x_tau)``.
    f_src, g_src : int
        Loop whose basis this loop reuses (itself if none), as the simulator's loop arrays.
    centres_f, widths_f, layout_f, centres_g, widths_g, layout_g : ndarray or None
        The bases' sets ``(n_inputs, n_sets)`` and routes ``(n_inputs, 2)``
        (:func:`fvsafc.control.fuzzy_kernels.basis_layout`).
    """

    name: str
    surface: str
    reaching: str
    surface_params: tuple[float, ...]
    reaching_params: tuple[float, ...]
    adaptation: str = "none"
    adaptation_params: tuple[float, ...] = ()
    eps_source: str = "oracle"
    filter_time: float = 0.01
    f_inputs: tuple[int, ...] = ()
    g_inputs: tuple[int, ...] = ()
    f_src: int = 0
    g_src: int = 0
    centres_f: np.ndarray | None = None
    widths_f: np.ndarray | None = None
    layout_f: np.ndarray | None = None
    centres_g: np.ndarray | None = None
    widths_g: np.ndarray | None = None
    layout_g: np.ndarray | None = None

    @property
    def fuzzy(self) -> bool:
        """Whether the loop adapts fuzzy estimates (5)-(7).

        Returns
        -------
        bool
            ``adaptation != "none"``.
        """
        return self.adaptation != "none"


def _hex(x: float) -> str:
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"a constant of the C library must be finite, got {x}")
    return "0x0p+0" if x == 0.0 else float.hex(x)


def _array(name: str, values) -> str:
    flat = np.asarray(values, dtype=float).ravel()
    body = ", ".join(_hex(v) for v in flat)
    return f"static const fvsafc_real {name}[{flat.size}] = {{{body}}};"


def state_fields(n_loops: int, n_rules: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """Fields of ``fvsafc_state`` in struct order, every one an array of ``fvsafc_real``.

    Parameters
    ----------
    n_loops, n_rules : int
        Loops and rules per basis.

    Returns
    -------
    tuple of (str, tuple of int)
        Field name and shape; the struct has no other members, hence no padding.
    """
    return (("v", (n_loops, 2, n_rules)), ("phi_f", (n_loops, n_rules)),
            ("phi_g", (n_loops, n_rules)), ("z", (n_loops,)), ("u_prev", (n_loops,)),
            *((name, (n_loops,)) for name in _OUTPUTS))


def _shape(loops: Sequence[LoopTables]) -> tuple[int, int]:
    fuzzy = [lp for lp in loops if lp.fuzzy]
    if not fuzzy:
        return 1, 1
    shape = np.shape(fuzzy[0].centres_f)
    for lp in fuzzy:
        for c in (lp.centres_f, lp.centres_g):
            if np.shape(c) != shape:
                raise ValueError(f"every fuzzy basis must have the shape {shape} (inputs, "
                                 f"sets); loop {lp.name!r} has {np.shape(c)}")
    return int(shape[0]), int(shape[1])


def _laws_source(loops: Sequence[LoopTables]) -> str:
    parts = []
    for pair in dict.fromkeys((lp.surface, lp.reaching) for lp in loops
                              if lp.surface != "none"):
        deriv = symbolic.derive_control_law(*pair)
        s_expr, u_expr = deriv.step_outputs()
        parts.append(c_function_source(
            f"fvsafc_step_{pair[0]}_{pair[1]}", deriv.step_inputs, [s_expr, u_expr],
            out_names=("s", "u"),
            doc=f"Surface {pair[0]} and control law ({pair[0]}, {pair[1]}), solved from "
                f"s' = -N R(s), in one pass with their powers shared (as the simulator's "
                f"step_{pair[0]}_{pair[1]}): s = {s_expr}, u = {deriv.u}"))
    if any(lp.adaptation == "terminal" for lp in loops):
        rate = symbolic.adaptive_law_rate()
        parts.append(c_function_source(
            "fvsafc_adaptive_rate", (symbolic.eps, symbolic.lambda1, symbolic.lambda2,
                                     symbolic.alpha1, symbolic.alpha2), [rate],
            doc=f"Adaptive law (14): v' = -r(eps) Phi with r = {rate}"))
    return "\n".join(parts)


def _gains_comment(lp: LoopTables) -> list[str]:
    """The loop's gains by name, in decimal (the code carries them as exact hex literals)."""
    groups = []
    if lp.surface != "none":
        groups += [(symbolic.SURFACES[lp.surface][1], lp.surface_params),
                   (symbolic.REACHING_LAWS[lp.reaching][1], lp.reaching_params)]
    names = {"terminal": ("lambda1", "lambda2", "alpha1", "alpha2"), "gradient": ("gamma",)}
    groups.append((names.get(lp.adaptation, ()), lp.adaptation_params))
    text = ", ".join(f"{getattr(n, 'name', n)} = {float(v)!r}" for syms, vals in groups
                     for n, v in zip(syms, vals))
    return [f"    /* gains: {text} */"] if text else []


def _reads_eps(lp: LoopTables) -> bool:
    """Whether the loop's weights move by eps: the adaptive law (14); the gradient law moves
    them by s, and the linear SMC has none."""
    return lp.adaptation == "terminal"


def _loop_step(i: int, lp: LoopTables, n_x: int) -> list[str]:
    """The statements of loop ``i`` in the step, in the order of the simulator's loop."""
    ind = "        "
    fs, gs = lp.f_src, lp.g_src
    out = [f"    /* loop {i + 1}: {c_comment(lp.name)}, surface {lp.surface}, reaching "
           f"{lp.reaching}, adaptation {lp.adaptation}, eps {lp.eps_source} */",
           *_gains_comment(lp), "    {",
           f"{ind}const fvsafc_real e = x[{2 * i}] - ref[{3 * i}];",
           f"{ind}const fvsafc_real edot = x[{2 * i + 1}] - ref[{3 * i + 1}];",
           f"{ind}fvsafc_real fhat = 0;", f"{ind}fvsafc_real ghat = 0;",
           f"{ind}fvsafc_real s = 0;", f"{ind}fvsafc_real u_i = 0;",
           f"{ind}fvsafc_real lumped_i;", f"{ind}fvsafc_real eps;",
           f"{ind}fvsafc_real nv = 0;"]
    if lp.fuzzy:
        if fs == i:
            out += [f"{ind}z[{j}] = x[{k}];" for j, k in enumerate(lp.f_inputs)]
            out.append(f"{ind}fvsafc_basis(z, CF_{i}, WF_{i}, LF_{i}, st->phi_f[{i}]);")
        if gs == i:
            out += [f"{ind}z[{j}] = x_tau[{i * n_x + k}];" for j, k in enumerate(lp.g_inputs)]
            out.append(f"{ind}fvsafc_basis(z, CG_{i}, WG_{i}, LG_{i}, st->phi_g[{i}]);")
        out += [f"{ind}fhat = fvsafc_estimate(st->v[{i}][0], st->phi_f[{fs}]);",
                f"{ind}ghat = fvsafc_estimate(st->v[{i}][1], st->phi_g[{gs}]);"]
    if lp.surface != "none":
        sp_ = ", ".join(_hex(v) for v in lp.surface_params)
        rp_ = ", ".join(_hex(v) for v in lp.reaching_params)
        params = ", ".join(x for x in (sp_, rp_) if x)
        out.append(f"{ind}fvsafc_step_{lp.surface}_{lp.reaching}(e, edot, fhat, ghat, "
                   f"ref[{3 * i + 2}], {params}, &s, &u_i);")
    if lp.eps_source == "oracle" and not _reads_eps(lp):
        # eps is only reported (u and the weights do not read it): from lumped if given.
        out.append(f"{ind}lumped_i = lumped ? lumped[{i}] : (fvsafc_real)NAN;")
    elif lp.eps_source == "oracle":
        out.append(f"{ind}lumped_i = lumped[{i}];")
    else:
        # Dirty derivative of the measured velocity: a = (q' - z)/Tf, z' = a.
        out += [f"{ind}{{", f"{ind}    const fvsafc_real a = (x[{2 * i + 1}] - st->z[{i}]) / "
                f"(fvsafc_real){_hex(lp.filter_time)};",
                f"{ind}    lumped_i = a - st->u_prev[{i}];",
                f"{ind}    st->z[{i}] += FVSAFC_DT * a;", f"{ind}}}"]
    out.append(f"{ind}eps = fhat + ghat - lumped_i;")
    out += [f"{ind}u[{i}] = u_i;"]
    out += [f"{ind}st->{name}[{i}] = {'u_i' if name == 'u' else name};" for name in _OUTPUTS
            if name != "v_norm"]
    # A control that is not finite ends the step before the weights move: the simulator's
    # run stops there too, and a deployed loop keeps weights it can go on with.
    finite = "isfinite(u_i)" + (" && isfinite(eps)" if _reads_eps(lp) else "")
    out += [f"{ind}if (!({finite})) {{", f"{ind}    return 1;", f"{ind}}}"]
    if lp.adaptation != "none":
        if lp.adaptation == "terminal":
            args = ", ".join(_hex(v) for v in lp.adaptation_params[:4])
            step = f"-FVSAFC_DT * fvsafc_adaptive_rate(eps, {args})"
        else:
            step = f"FVSAFC_DT * (fvsafc_real){_hex(lp.adaptation_params[0])} * s"
        out += [f"{ind}{{", f"{ind}    const fvsafc_real step = {step};",
                f"{ind}    nv = fvsafc_update_weights(st->v[{i}][0], st->phi_f[{fs}], step)",
                f"{ind}         + fvsafc_update_weights(st->v[{i}][1], st->phi_g[{gs}], step);",
                f"{ind}}}"]
    out += [f"{ind}st->v_norm[{i}] = fvsafc_sqrt(nv);", "    }"]
    return out


_HEADER_TEXT = """\
/* fvsafc embedded controller: {title}
 *
 * Written by `fvsafc export c` from the symbolic derivation (fvsafc.derive.symbolic); do not
 * edit, regenerate. One translation unit, fvsafc_controller.c, C99, <math.h> and <float.h>
 * only; callable from C++ as well.
 *
 * Per loop i (plant (1): q_i'' = f_i(x) + g_i(x(t - tau_i)) + d_i + u_i, x = (q_1, q_1', ...)):
 * surface (2), control law (15) solved from s' = -N R(s), fuzzy basis (5)-(7), estimates
 * fhat = v1^T phi(x), ghat = v2^T phi(x_tau), approximation error eps (9) and the adaptive
 * law (14) integrated by explicit Euler at the control period FVSAFC_DT:
 *     v <- v - FVSAFC_DT r(eps) Phi.
 *
 * Contract
 *  - The caller owns one fvsafc_state (no allocation, no global state, no I/O; reentrant:
 *    one state per controller instance).
 *  - fvsafc_init once, with the initial weights [v1; v2] of every loop and the state at t = 0.
 *  - fvsafc_step once per control period FVSAFC_DT, at t_k = k FVSAFC_DT, with the measured
 *    state, the delayed states, the references and (oracle eps only) the lumped f + g + d.
 *    It writes u of every loop (apply it with zero-order hold until the next step) and keeps
 *    s, e, e', fhat, ghat, eps and ||v|| of the step in the state.
 *  - Precision: double; build with -DFVSAFC_FLOAT for float.
 *
 * Loops: {loops}
 */
#ifndef FVSAFC_CONTROLLER_H
#define FVSAFC_CONTROLLER_H

#include <float.h>
#include <math.h>

#ifdef __cplusplus
extern "C" {{
#endif

#ifdef FVSAFC_FLOAT
typedef float fvsafc_real;
#define FVSAFC_REAL_MIN FLT_MIN
#define fvsafc_pow powf
#define fvsafc_fabs fabsf
#define fvsafc_exp expf
#define fvsafc_sqrt sqrtf
#else
typedef double fvsafc_real;
#define FVSAFC_REAL_MIN DBL_MIN
#define fvsafc_pow pow
#define fvsafc_fabs fabs
#define fvsafc_exp exp
#define fvsafc_sqrt sqrt
#endif

/* Loops (one per degree of freedom) and states x = (q_1, q_1', ..., q_n, q_n'). */
#define FVSAFC_N_LOOPS {n_loops}
#define FVSAFC_N_STATES {n_x}
/* Fuzzy basis: inputs and Gaussian sets per input; rules N = sets^inputs per estimator. */
#define FVSAFC_N_INPUTS {n_in}
#define FVSAFC_N_SETS {n_sets}
#define FVSAFC_N_RULES {n_rules}
/* Control period (s), in decimal (the shortest digits that round to it): a hexadecimal
   literal is not C++ before C++17. */
#define FVSAFC_DT ((fvsafc_real){dt!r})
/* 1 if fvsafc_step reads x_tau (some loop estimates g from the delayed state), 0 if NULL
   may be passed; likewise for the lumped f + g + d, which the adaptive law (14) of an
   oracle-eps loop reads (other loops only report their eps from it, NaN without it). */
#define FVSAFC_NEEDS_X_TAU {needs_tau}
#define FVSAFC_NEEDS_LUMPED {needs_lumped}

/* State of the controller, owned by the caller. Every member is an array of fvsafc_real. */
typedef struct fvsafc_state {{
{fields}
}} fvsafc_state;

/* Initialise: weights from v0 (FVSAFC_N_LOOPS x 2 x FVSAFC_N_RULES, row-major: loop,
   estimator [v1 of fhat, v2 of ghat], rule; NULL gives zeros), the measured-eps filter from
   the velocities of x0 (FVSAFC_N_STATES; NULL starts it at 0), every output 0. */
void fvsafc_init(fvsafc_state *st, const fvsafc_real *v0, const fvsafc_real *x0);

/* One control period at t_k.
     x       measured state at t_k, FVSAFC_N_STATES values;
     x_tau   delayed states, FVSAFC_N_LOOPS x FVSAFC_N_STATES row-major: row i is
             x(t_k - tau_i(t_k)) as loop i's g-estimator sees it, x(t_k) itself for a loop
             with tau_i = 0 (NULL if FVSAFC_NEEDS_X_TAU is 0);
     ref     FVSAFC_N_LOOPS x 3 row-major: reference q_di and its first two derivatives;
     lumped  per loop f_i + g_i + d_i at t_k for the oracle eps source (NULL if
             FVSAFC_NEEDS_LUMPED is 0);
     u       receives the control of every loop.
   Returns 0; 2 if an input is not finite (nothing is changed: hold a safe input, and the
   next step with finite inputs goes on as if this one had not been called); 1 if a control
   or eps is not finite (that loop's weights are not updated, st holds its step's values but
   ||v||, which stays the last update's; the loops before it have stepped, the loops after it
   have not: their u is not written and every loop's previous control stays the last
   step's). */
int fvsafc_step(fvsafc_state *st, const fvsafc_real *x, const fvsafc_real *x_tau,
                const fvsafc_real *ref, const fvsafc_real *lumped, fvsafc_real *u);

#ifdef __cplusplus
}}
#endif

#endif
"""


def _header(loops: Sequence[LoopTables], *, n_x: int, dt: float, title: str) -> str:
    n_in, m = _shape(loops)
    n_rules = m ** n_in
    comments = {"v": "weights [v1; v2] of (10), per loop",
                "phi_f": "phi(x) of (6) of the last step", "phi_g": "phi(x_tau) of the last step",
                "z": "measured-eps filter state (velocity estimate)",
                "u_prev": "u of the previous step (measured eps)", "u": "u of the last step",
                "s": "surface (2)", "e": "tracking error", "edot": "its rate",
                "fhat": "estimate of f", "ghat": "estimate of g", "eps": "eps (9)",
                "v_norm": "||v|| after the update"}
    # C extents by field: the axes of state_fields, named.
    extents = {"v": "[FVSAFC_N_LOOPS][2][FVSAFC_N_RULES]",
               "phi_f": "[FVSAFC_N_LOOPS][FVSAFC_N_RULES]",
               "phi_g": "[FVSAFC_N_LOOPS][FVSAFC_N_RULES]"}
    fields = [f"    fvsafc_real {name}{extents.get(name, '[FVSAFC_N_LOOPS]')};  "
              f"/* {comments[name]} */" for name, _ in state_fields(len(loops), n_rules)]
    desc = "; ".join(f"{i + 1} {lp.name} ({lp.surface}, {lp.reaching}, {lp.adaptation}, eps "
                     f"{lp.eps_source})" for i, lp in enumerate(loops))
    return _HEADER_TEXT.format(
        title=c_comment(title), loops=c_comment(desc), n_loops=len(loops), n_x=n_x, n_in=n_in,
        n_sets=m,
        n_rules=n_rules, dt=float(dt),
        needs_tau=int(any(lp.fuzzy and lp.g_src == i for i, lp in enumerate(loops))),
        needs_lumped=int(any(lp.eps_source == "oracle" and _reads_eps(lp) for lp in loops)),
        fields="\n".join(fields))


def _tables(loops: Sequence[LoopTables]) -> str:
    lines = []
    for i, lp in enumerate(loops):
        if not lp.fuzzy:
            continue
        if lp.f_src == i:
            lines += [_array(f"CF_{i}", lp.centres_f), _array(f"WF_{i}", lp.widths_f),
                      _array(f"LF_{i}", lp.layout_f)]
        if lp.g_src == i:
            lines += [_array(f"CG_{i}", lp.centres_g), _array(f"WG_{i}", lp.widths_g),
                      _array(f"LG_{i}", lp.layout_g)]
    return "\n".join(lines)


def _source(loops: Sequence[LoopTables], *, n_x: int) -> str:
    uses_tau = any(lp.fuzzy and lp.g_src == i for i, lp in enumerate(loops))
    uses_lumped = any(lp.eps_source == "oracle" and _reads_eps(lp) for lp in loops)
    step = []
    if not uses_tau:
        step.append("    (void)x_tau;")
    if not uses_lumped:
        step.append("    (void)lumped;")
    # Inputs first: a NaN or inf would reach the filter and the weights, for good.
    checks = [("x", "FVSAFC_N_STATES"), ("ref", "3 * FVSAFC_N_LOOPS")]
    if uses_tau:
        checks.append(("x_tau", "FVSAFC_N_LOOPS * FVSAFC_N_STATES"))
    if uses_lumped:
        checks.append(("lumped", "FVSAFC_N_LOOPS"))
    for name, size in checks:
        step += [f"    for (i = 0; i < {size}; ++i) {{",
                 f"        if (!isfinite({name}[i])) {{", "            return 2;", "        }",
                 "    }"]
    for i, lp in enumerate(loops):
        step += _loop_step(i, lp, n_x)
    fuzzy = any(lp.fuzzy for lp in loops)
    laws = _laws_source(loops)
    return "\n".join([
        "/* fvsafc embedded controller; see fvsafc_controller.h. Generated, do not edit. */",
        f'#include "{HEADER}"', "",
        "/* No fused multiply-add: the simulator's compiled laws round a*b + c twice. GCC",
        "   contracts outside ISO C mode (gnu17, with -mfma or on aarch64), clang by default. */",
        "#ifdef __clang__", "#pragma STDC FP_CONTRACT OFF",
        "#elif defined(__GNUC__)", '#pragma GCC optimize ("fp-contract=off")', "#endif",
        "/* -ffast-math assumes no NaN or inf: the return codes' finiteness tests would be",
        "   folded away and one NaN input would reach every weight. */",
        "#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)",
        '#error "fvsafc_controller.c must not be built with -ffast-math or -ffinite-math-only"',
        "#endif", "",
        "/* ---------------------------------------------- printed from fvsafc.derive.symbolic */",
        *(text for name, text in C_HELPERS.items() if f"{name}(" in laws),
        laws,
        RUNTIME_C if fuzzy else "",
        "/* ------------------------------------------------- the loops' fuzzy sets (exact) */",
        _tables(loops), "",
        "/* ------------------------------------------------------------------ interface */",
        "void fvsafc_init(fvsafc_state *st, const fvsafc_real *v0, const fvsafc_real *x0)",
        "{",
        "    int i;",
        "    int r;",
        "    for (i = 0; i < FVSAFC_N_LOOPS; ++i) {",
        "        for (r = 0; r < FVSAFC_N_RULES; ++r) {",
        "            st->v[i][0][r] = v0 ? v0[(2 * i) * FVSAFC_N_RULES + r] : 0;",
        "            st->v[i][1][r] = v0 ? v0[(2 * i + 1) * FVSAFC_N_RULES + r] : 0;",
        "            st->phi_f[i][r] = 0;",
        "            st->phi_g[i][r] = 0;",
        "        }",
        "        st->z[i] = x0 ? x0[2 * i + 1] : 0;",
        "        st->u_prev[i] = 0;",
        *[f"        st->{name}[i] = 0;" for name in _OUTPUTS],
        "    }",
        "}", "",
        "int fvsafc_step(fvsafc_state *st, const fvsafc_real *x, const fvsafc_real *x_tau,",
        "                const fvsafc_real *ref, const fvsafc_real *lumped, fvsafc_real *u)",
        "{",
        "    int i;",
        *(["    fvsafc_real z[FVSAFC_N_INPUTS];"] if fuzzy else []),
        *step,
        "    for (i = 0; i < FVSAFC_N_LOOPS; ++i) {",
        "        st->u_prev[i] = u[i];",
        "    }",
        "    return 0;",
        "}", ""])


def c_library(loops: Sequence[LoopTables], *, n_states: int, dt: float,
              title: str = "") -> dict[str, str]:
    """The C99 library of one experiment's controllers: file name -> text.

    Parameters
    ----------
    loops : sequence of LoopTables
        One per loop, in loop order.
    n_states : int
        Plant state size (twice the loops).
    dt : float
        Control period (s) of the Euler step of (14) and of the measured-eps filter.
    title : str
        One line naming the experiment (header comment).

    Returns
    -------
    dict of str to str
        ``{HEADER: ..., SOURCE: ...}``.

    Raises
    ------
    ValueError
        For bases of different shapes, a non-finite constant or a loop count that does not
        match ``n_states``.
    NotImplementedError
        For a law whose expression has no C99 counterpart.
    """
    loops = list(loops)
    if n_states != 2 * len(loops):
        raise ValueError(f"n_states must be twice the loops ({2 * len(loops)}), got {n_states}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number, got {dt}")
    return {HEADER: _header(loops, n_x=n_states, dt=dt, title=title),
            SOURCE: _source(loops, n_x=n_states)}
