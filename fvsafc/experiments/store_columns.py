"""The columns of the sweep result store (:mod:`fvsafc.experiments.store`) and their version.

Per loop ``i`` a stored case has ``<name>_<i>`` for every name of :data:`LOOP_METRICS`: the
metrics of :data:`fvsafc.simulation.metrics.METRICS`, then the sweep's analytic columns
:data:`SWEEP_COLUMNS`: s(0) and the reaching bound (32) from it, then the reaching figures of
:data:`REACHING_COLUMNS` (:mod:`fvsafc.simulation.reaching`: the entry into the self-consistent
layer in N-time against the corrected Lemma 1 time, and the checks (33)-(37) after it). Those
need one traced run per case and are filled only by a sweep whose file sets
``[sweep] reaching = true``; otherwise, and wherever a figure does not exist (a loop that never
enters its layer, a law other than (15), a failed run), they hold NULL, never a number.
"""

from __future__ import annotations

from fvsafc.simulation.metrics import METRIC_NAMES

__all__ = ["SCHEMA_VERSION", "SCHEMA_CONTENTS", "REACHING_COLUMNS", "REACHING_NAMES",
           "SWEEP_COLUMNS", "LOOP_METRICS", "CASE_COLUMNS", "STATUS_INVALID"]

#: Version of the table layout; bumped whenever the columns change meaning or number.
#: 1: ``diverged`` flag, metrics of the former batch schema; 2: ``status`` and ``message``, the
#: metrics of :data:`fvsafc.simulation.metrics.METRICS` (energy of the held control); 3: the
#: reaching columns :data:`REACHING_COLUMNS`.
SCHEMA_VERSION = 3
#: What this version's rows hold, for the message refusing another version's store.
SCHEMA_CONTENTS = ("per-case status, the metrics of fvsafc.simulation.metrics.METRICS and the "
                   "reaching columns of fvsafc.experiments.store_columns.REACHING_COLUMNS")

#: Reaching figures per loop: (column, key path in a loop object of
#: :func:`fvsafc.simulation.reaching.loop_reaching`, meaning). Booleans are stored as 1/0.
REACHING_COLUMNS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("t_r", ("t_r",), "entry time into the self-consistent layer |s| <= delta (s)"),
    ("theta_r", ("theta_r",), "N-time theta(t_r) = integral_0^t_r N dt of (22)"),
    ("T_to_delta", ("T_to_delta",), "corrected Lemma 1 time of (15) from |s0| to delta"),
    ("theta_ratio", ("ratio",), "theta_r / T_to_delta (> 1: slower than the bound)"),
    ("theta_ratio_low", ("ratio_low",), "the ratio at the sample before t_r (the entry lies "
     "between the two): > 1 is slower than the bound beyond the sampling"),
    ("theta_end_ratio", ("theta_end_ratio",),
     "theta(T_end) / T_to_delta of a loop that never enters (a lower bound of the ratio)"),
    ("N_min", ("N_min",), "inf of the input gain N over [0, t_r] (0: e' = 0 there)"),
    ("t_bound", ("t_bound",), "physical-time bound T_to_delta / N_min (NULL if N_min = 0)"),
    ("bound_holds", ("bound_holds",), "t_r <= t_bound (1/0)"),
    ("layer_D", ("layer", "D"), "D = sup |Delta| over [t_r, T_end] of (33)-(35)"),
    ("layer_delta", ("layer", "delta"), "self-consistent delta (33)-(34), floored at the band"),
    ("layer_invariant", ("layer", "invariant"), "|s| <= delta for all t >= t_r (1/0)"),
    ("max_s_over_delta", ("layer", "max_s_over_delta"), "max |s| / delta over t >= t_r"),
    ("e36_entry", ("layer", "e36_entry"), "first time after t_r with |e| inside (36)"),
    ("e36_holds", ("layer", "e36_holds"), "|e| stays inside (36) after e36_entry (1/0)"),
    ("e37_holds", ("layer", "e37_holds"), "|e'| stays inside (37) after e36_entry (1/0)"),
    ("max_e_over_e36", ("layer", "max_e_over_e36"), "max |e| / (36) after e36_entry"),
    ("max_edot_over_e37", ("layer", "max_edot_over_e37"), "max |e'| / (37) after e36_entry"),
)
#: The names of :data:`REACHING_COLUMNS`, in order.
REACHING_NAMES: tuple[str, ...] = tuple(c[0] for c in REACHING_COLUMNS)

#: Per-loop analytic columns a sweep adds to the metrics of a run.
SWEEP_COLUMNS = (
    "s0",                 # surface (2) at t = 0
    "reach_bound",        # exact reaching time of the two-power law from s0 (bounds, (32))
    *REACHING_NAMES,      # only with [sweep] reaching = true
)
#: Per-loop columns of a stored case: the run's metrics, then the sweep's columns.
LOOP_METRICS = (*METRIC_NAMES, *SWEEP_COLUMNS)
#: Columns of a case before the per-loop ones.
CASE_COLUMNS = ("key", "case_index", "seed", "params", "drawn", "status", "message",
                "fail_step")
#: Status of a case whose configuration was refused before it ran (a gain outside its
#: admissible set, a delay shorter than the step...); its ``message`` gives the reason.
STATUS_INVALID = "invalid"
