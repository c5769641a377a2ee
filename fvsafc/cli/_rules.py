"""The rule count of a run's fuzzy estimators and its cost, as the commands print them.

The full-grid basis (6) of an estimator has ``m^k`` rules for ``m`` sets on each of its ``k``
inputs: with every state as input (``controller.basis = "full"``, the default) ``k = 2n`` for
``n`` loops, so the rules grow ``m^2``-fold with each loop (3 sets: 81 rules for 2 loops,
6,561 for 4), and with them the cost of every control step; ``controller.basis = "loop"``
keeps ``k = 2`` (9 rules) whatever ``n``. :func:`rule_cost` gives the figures
(``fvsafc validate`` and ``fvsafc simulate`` print them) and :func:`rule_warning` the one-line
warning printed once when a file is loaded (:func:`fvsafc.cli._args.experiment_file`).
"""

from __future__ import annotations

import math

__all__ = ["RULE_WARNING", "rule_cost", "rule_warning", "cost_line", "describe_inputs"]

#: Rules per estimator above which loading a file warns. The rest of a loop's control step
#: costs ~0.6 us and each rule ~1 ns (fvsafc.simulation.budget), so beyond ~2,000 rules the
#: fuzzy estimators take over three quarters of the run; the paper's bases have 81 rules,
#: and 3 sets on 4 loops (6,561) is the first full-state plant past it.
RULE_WARNING = 2_000


def describe_inputs(controllers, declared=None) -> str | list:
    """Which states the fuzzy estimators read: ``"full"``, ``"loop"`` or the lists.

    Parameters
    ----------
    controllers : sequence of LoopController
        One per loop.
    declared : str or sequence, optional
        The file's ``controller.basis``: the name printed when the inputs match it (with one
        loop, ``"full"`` and ``"loop"`` are the same two states, and the file's word is kept).

    Returns
    -------
    str or list of list of int
        The name of :data:`fvsafc.control.estimator_inputs.BASIS_CHOICES` the inputs match,
        else each fuzzy loop's state indices; ``"none"`` without fuzzy loops.
    """
    from fvsafc.control.estimator_inputs import estimator_inputs

    fuzzy = [c for c in controllers if c.uses_fuzzy]
    if not fuzzy:
        return "none"
    n = len(controllers)
    inputs = tuple(tuple(c.f_inputs) for c in controllers if c.uses_fuzzy)
    names = ("full", "loop")
    if isinstance(declared, str) and declared in names:
        names = (declared, *(x for x in names if x != declared))
    for name in names:
        expected = estimator_inputs(name, n)
        if inputs == tuple(expected[i] for i, c in enumerate(controllers) if c.uses_fuzzy):
            return name
    return [list(x) for x in inputs]


def rule_cost(plant, controllers, *, n_steps: int, substeps: int, flops: bool = True,
              basis=None) -> dict:
    """Rules, weights, flops per step and expected time of one run.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        One per loop.
    n_steps, substeps : int
        Control periods of the run and RK4 steps per period.
    flops : bool
        Also count the flops of a control step
        (:func:`fvsafc.benchmarks.flops.flops_per_step`; a sympy pass over the plant and
        laws, about a second for 4 loops).
    basis : str or sequence, optional
        The file's ``controller.basis`` (:func:`describe_inputs`).

    Returns
    -------
    dict
        ``basis`` (:func:`describe_inputs`), ``rules_per_estimator`` (0 without fuzzy loops),
        ``sets_per_input``, ``states_per_estimator``, ``weights`` (every estimator's, in all),
        ``expected_seconds`` (:func:`fvsafc.simulation.budget.typical_run_seconds`),
        ``upper_seconds``
        (:func:`~fvsafc.simulation.budget.run_seconds`, the upper-side estimate) and with
        ``flops`` ``flops_per_step`` and ``libm_per_step``.
    """
    from fvsafc.simulation.budget import run_seconds, typical_run_seconds

    fuzzy = [c for c in controllers if c.uses_fuzzy]
    rules = max((c.basis_f.n_rules for c in fuzzy), default=0)
    size = {"n_loops": plant.n_loops, "n_steps": int(n_steps), "substeps": int(substeps),
            "n_rules": rules}
    out = {"basis": describe_inputs(controllers, basis), "rules_per_estimator": rules,
           "sets_per_input": fuzzy[0].basis_f.n_sets if fuzzy else 0,
           "states_per_estimator": fuzzy[0].basis_f.n_inputs if fuzzy else 0,
           "weights": sum(c.basis_f.n_rules + c.basis_g.n_rules for c in fuzzy),
           "expected_seconds": typical_run_seconds(**size),
           "upper_seconds": run_seconds(**size)}
    if flops:
        from fvsafc.benchmarks.flops import flops_per_step

        counted = flops_per_step(plant, controllers)
        out["flops_per_step"] = counted["flops_per_step"]
        out["libm_per_step"] = counted["libm_per_step"]
    return out


def cost_line(cost: dict, *, seconds: bool = True) -> str:
    """One line of :func:`rule_cost` for the text output.

    Parameters
    ----------
    cost : dict
        From :func:`rule_cost`.
    seconds : bool
        End with the expected time per run (``validate`` prints it with the run instead).

    Returns
    -------
    str
        ``basis B: N rules per estimator (m sets on k states), W weights in all, F flops and
        L libm calls per control step; expected ~T s per run (at most ~C s)``.
    """
    time = (f"; expected ~{cost['expected_seconds']:.2g} s per run (at most ~"
            f"{cost['upper_seconds']:.2g} s)" if seconds else "")
    if not cost["weights"]:
        return f"no fuzzy estimators{time}"
    basis = cost["basis"] if isinstance(cost["basis"], str) else f"states {cost['basis']}"
    rules, m = cost["rules_per_estimator"], cost["sets_per_input"]
    shape = f" ({m} sets on {cost['states_per_estimator']} states)"
    flops = (f", {cost['flops_per_step']:,} flops and {cost['libm_per_step']} libm calls per "
             f"control step" if "flops_per_step" in cost else "")
    return (f"basis {basis}: {rules:,} rules per estimator{shape}, {cost['weights']:,} weights "
            f"in all{flops}{time}")


def rule_warning(plant, controllers, *, n_steps: int, substeps: int, dt: float,
                 where: str) -> str | None:
    """The warning for a basis over :data:`RULE_WARNING` rules per estimator, or None.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        One per loop.
    n_steps, substeps : int
        Control periods of the run and RK4 steps per period.
    dt : float
        Control period (s), for the horizon in the message.
    where : str
        What the basis belongs to (the file).

    Returns
    -------
    str or None
        One line: the rule count, the expected time per run and the fix (``controller.basis
        = "loop"`` with its rule count and time); None at or under the threshold.
    """
    from fvsafc.simulation.budget import typical_run_seconds

    cost = rule_cost(plant, controllers, n_steps=n_steps, substeps=substeps, flops=False)
    rules = cost["rules_per_estimator"]
    if rules <= RULE_WARNING:
        return None
    m, n, k = cost["sets_per_input"], plant.n_loops, cost["states_per_estimator"]
    loop_rules = m ** 2
    loop_s = typical_run_seconds(n_loops=n, n_steps=n_steps, substeps=substeps,
                                 n_rules=loop_rules)
    what = (f"the full-state basis has {rules:,} rules per estimator ({m}^{k})"
            if cost["basis"] == "full" else f"the basis has {rules:,} rules per estimator "
                                            f"({m}^{k})")
    if loop_rules < rules:
        fix = (f'set basis = "loop" in [controller] ({loop_rules} rules per estimator, each '
               f"loop its own states; ~{loop_s:.2g} s)")
    else:
        # Already a basis on the loop's own states: only fewer sets per input reduce it.
        m_max = max(1, int(math.floor(RULE_WARNING ** (1.0 / k) + 1e-9)))
        fix = (f"give fewer fuzzy sets per input (controller.centres: at most {m_max} "
               f"on {k} inputs stay within {RULE_WARNING:,} rules)")
    return (f"fvsafc: warning: {where}: {what}, {cost['weights']:,} weights in all, expected "
            f"~{cost['expected_seconds']:.2g} s per {n_steps * dt:g}-s run (over "
            f"{RULE_WARNING:,} rules); {fix}")
