"""Floating-point operations per control step of the compiled loop, counted from its sources.

The printed expressions (plant f and g, surface (2) with control law (15), rate of the adaptive
law (14)) are counted as numba receives them: after the shared powers and the
common-subexpression elimination of :func:`fvsafc.codegen.printer.function_source`, with
:func:`sympy.count_ops` (one flop per addition, multiplication, division, negation, ``abs``
and sign, one *libm call* per ``pow`` with a non-integer exponent and per
``sin``/``cos``/``exp``/``log``). The array kernels of the
loop, which have no sympy form, are counted from their loop bodies (see
:func:`flops_per_step`). The count is a model of the work, not a hardware counter: achieved
GFLOP/s = flops per step x steps / loop time, libm calls counted once each.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from fvsafc.codegen.printer import SHARED_POWER_FORMS, reduce_expressions

__all__ = ["expression_cost", "flops_per_step", "grid_products"]

_LIBM = ("sin", "cos", "exp", "log", "tan", "atan", "sinh", "cosh", "tanh")
# A power taken from a shared one costs its one or two operations (printer.SHARED_POWER_FORMS);
# count_ops names these functions FUNC_<NAME>.
_SHARED_FLOPS = {f"FUNC_{name.upper()}": 1 + (second is not None)
                 for name, (_, _, _, second) in SHARED_POWER_FORMS.items()}


def expression_cost(exprs: Sequence[sp.Expr]) -> tuple[int, int]:
    """(flops, libm calls) of expressions after the printer's reduction.

    The reduction is :func:`fvsafc.codegen.printer.reduce_expressions`: shared powers, then
    common subexpressions.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        Expressions evaluated together (one generated function).

    Returns
    -------
    tuple of int
        Arithmetic operations and calls of transcendental functions (non-integer powers
        included) of the reduced expressions and their subexpressions.
    """
    repl, reduced = reduce_expressions(list(exprs))
    flops = libm = 0
    for expr in [val for _, val in repl] + list(reduced):
        counts = sp.count_ops(expr, visual=True)
        if counts == 0:
            continue
        for sym, n in counts.as_coefficients_dict().items():
            # count_ops names the functions in capitals (SIN, EXP).
            name, n = str(sym), int(n)
            if name.lower() in _LIBM:
                libm += n
            elif name in _SHARED_FLOPS:
                flops += n * _SHARED_FLOPS[name]
            elif name == "POW":
                # Integer powers are printed as multiplications; others call pow().
                for p in expr.atoms(sp.Pow):
                    if not p.exp.is_Integer:
                        libm += 1
                    else:
                        flops += max(abs(int(p.exp)) - 1, 1)
            else:
                flops += n
    return flops, libm


def grid_products(n_in: int, m: int) -> int:
    """Multiplications of the full-grid product (6) as the kernel forms it.

    The successive outer products of lengths m^2, ..., m^n; for the paper's m = 3 the kernel
    keeps the last two inputs' 9 products in registers and expands the rest by 3 and then by
    9 (:func:`fvsafc.control.fuzzy_kernels._grid_product`): 9 + 3 + ... + 3^(n-2) + 3^n.

    Parameters
    ----------
    n_in, m : int
        Inputs and sets per input.

    Returns
    -------
    int
    """
    if m == 3 and n_in >= 2:
        return 9 + sum(3 ** j for j in range(1, n_in - 1)) + 3 ** n_in
    return sum(m ** j for j in range(2, n_in + 1))


def flops_per_step(plant, controllers) -> dict:
    """Flops and libm calls of one control step of :func:`fvsafc.simulation.simulator.simulate`.

    Per control step (one RK4 substep): ``f`` four times (stages 2-4 and the left derivative at
    the new node; the first stage reuses it), ``g`` twice (the half-step and end lookups), two
    Hermite lookups of ``n_x`` components per loop (7 flops each plus 12 for the weights), the
    RK4 combination (2 flops per state per stage update, 6 for the final sum), every distinct
    basis once (6 flops and one exp per input, the grid's products of :func:`grid_products`
    (102 for 4 inputs of 3 sets), 3m per input for normalising; a loop whose basis equals an
    earlier loop's reuses it), and per adaptive loop two estimates (2N) and two weight updates
    with the norm (4N);
    every loop's surface and law (15) and, with the adaptive law (14), its rate.

    Parameters
    ----------
    plant : Plant
        The plant.
    controllers : sequence of LoopController
        One per loop.

    Returns
    -------
    dict
        ``flops_per_step``, ``libm_per_step`` and the breakdown ``flops_by_part``.
    """
    from fvsafc.derive import symbolic

    n, n_x = plant.n_loops, plant.n_states
    parts: dict[str, tuple[int, int]] = {}
    f_ops = expression_cost([plant.lumped(i)[0] for i in range(n)])
    g_ops = expression_cost([plant.lumped(i)[1] for i in range(n)])
    parts["plant_f"] = (4 * f_ops[0] + 4 * n, 4 * f_ops[1])
    parts["plant_g"] = (2 * g_ops[0] + 2 * n, 2 * g_ops[1])
    parts["hermite"] = (2 * n * (7 * n_x + 12), 0)
    parts["rk4"] = (3 * 2 * n_x + 6 * n_x, 0)
    law = [0, 0]
    kernels = [0, 0]
    rate = expression_cost([symbolic.adaptive_law_rate()])
    from fvsafc.simulation.setup import loop_arrays

    src = loop_arrays(plant, controllers)
    for i, c in enumerate(controllers):
        deriv = symbolic.derive_control_law(c.surface, c.reaching)
        cost = expression_cost(deriv.step_outputs())
        law[0] += cost[0] + 2
        law[1] += cost[1]
        if c.uses_fuzzy:
            law[0] += rate[0]
            law[1] += rate[1]
            # A basis identical to an earlier loop's is evaluated once per step and reused.
            for basis, key in ((c.basis_f, "f_src"), (c.basis_g, "g_src")):
                if src[key][i] != i:
                    continue
                n_in, m = basis.n_inputs, basis.n_sets
                kernels[0] += 6 * n_in + 3 * m * n_in + grid_products(n_in, m)
                kernels[1] += n_in
            kernels[0] += 2 * 2 * c.basis_f.n_rules + 2 * 4 * c.basis_f.n_rules
    parts["law"] = (law[0], law[1])
    parts["fuzzy"] = (kernels[0], kernels[1])
    return {"flops_per_step": sum(p[0] for p in parts.values()),
            "libm_per_step": sum(p[1] for p in parts.values()),
            "flops_by_part": {k: v[0] for k, v in parts.items()}}
