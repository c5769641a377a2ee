"""The values a sweep writes in each per-loop column of the result store, and their check.

:func:`fvsafc.experiments.store_checks.check_rows` refuses a value of a type no sweep writes
(text in a metric column); :func:`check_values` refuses a number of the right type that no
sweep writes there either, which a summary would otherwise average, rank and print: an RMS of
``inf`` or ``-5``, a metric NULL in a case that ran to ``t_final``, a metric in a case that
failed. What each column may hold follows from how its rows are made
(:func:`fvsafc.experiments.sweep_chunk._case_rows`,
:func:`fvsafc.experiments.sweep_groups.invalid_row`), from the definitions of
:data:`fvsafc.simulation.metrics.METRICS` and from the figures of
:func:`fvsafc.simulation.reaching.loop_reaching`; :data:`RULES` gives one rule per name of
:data:`~fvsafc.experiments.store_columns.LOOP_METRICS`. SQLite stores NaN as NULL, so a stored
number is finite or +-inf.

One query over the table finds the first such row (about 10 ms for 10,000 two-loop cases), a
second one reads it to name the column.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fvsafc.experiments.store_checks import RESTORE, StoreDamaged, database_error, loop_columns
from fvsafc.experiments.store_columns import LOOP_METRICS, STATUS_INVALID
from fvsafc.simulation.metrics import METRIC_NAMES
from fvsafc.simulation.result import STATUS_OK

__all__ = ["ColumnRule", "RULES", "check_values", "check_contents"]

#: How SQLite writes +inf in SQL text (a literal beyond the double range reads as inf).
_INF = "9e999"


@dataclass(frozen=True)
class ColumnRule:
    """The non-NULL values a sweep writes in one per-loop column, and whether an ``ok`` case
    may hold NULL there.

    Attributes
    ----------
    sql : str
        Condition on ``{c}`` (the column) true of a value of an ``ok`` case that no sweep writes
        (``{t}`` is the store's ``t_final``); written without NOT and true of NULL only where
        NULL is wrong, since a comparison with NULL is NULL, never true, and a query of ORs
        stops at the first true term (NOT of every term took 2.5 times as long).
    what : str
        The condition in words, for the refusal.
    test : callable
        The same condition on a value ``v`` and ``t_final`` ``t``, in Python (to name the
        column of the row the query found).
    null_ok : bool
        Whether a case with status ``ok`` may hold NULL (a figure that does not exist).
    """

    sql: str
    what: str
    test: Callable[[float, float], bool]
    null_ok: bool = False


_MAGNITUDE = ColumnRule("{c} IS NULL OR {c} < 0", "a magnitude, >= 0", lambda v, t: v >= 0)
_FINITE_MAGNITUDE = ColumnRule(f"{{c}} IS NULL OR {{c}} < 0 OR {{c}} >= {_INF}",
                               "finite and >= 0", lambda v, t: 0 <= v < math.inf)
# Sample times of the run: the first one is 0, the last one before t_final; inf is "never".
_TIME = ColumnRule(f"{{c}} IS NULL OR {{c}} < 0 OR ({{c}} > {{t}} AND {{c}} < {_INF})",
                   "a sample time within [0, t_final] or inf (never)",
                   lambda v, t: 0 <= v <= t or v == math.inf)
_REACHING_TIME = ColumnRule("{c} < 0 OR {c} > {t}", "a sample time within [0, t_final]",
                            lambda v, t: 0 <= v <= t, null_ok=True)
_REACHING_FIGURE = ColumnRule("{c} < 0", "a time, ratio, gain or layer, >= 0",
                              lambda v, t: v >= 0, null_ok=True)
_FLAG = ColumnRule("{c} NOT IN (0, 1)", "a flag, 1 or 0", lambda v, t: v in (0.0, 1.0),
                   null_ok=True)

#: One rule per name of :data:`LOOP_METRICS`. Why each is what it is:
#:
#: - ``rms``, ``rms_edot``: the errors of a run that reached t_final stay within the divergence
#:   bound (the loop stops any run whose state leaves it), so their RMS is finite;
#: - ``max_abs_u``: the loop stops any run whose control is not finite;
#: - ``chattering``, ``energy``, ``max_abs_eps_tail``: sums and peaks of a control or an
#:   estimation error that nothing bounds may overflow to inf in a run that still reached
#:   t_final; the chattering index of a run of one control period is 0 / 0 (NaN, stored NULL);
#: - settle, entry and reaching times: ``inf`` when never (:mod:`fvsafc.simulation.metrics`);
#: - ``delta``: the band, a layer (33)-(34) at least the band, or a saturation width, > 0;
#: - ``s0``: the surface at the finite initial state; NULL for a loop without surface;
#: - ``reach_bound``: the two-power law's time from a finite |s0|; NULL for other laws;
#: - reaching figures: N >= 0, so theta and its ratios are >= 0 (inf where N is); NULL where a
#:   figure does not exist, and everywhere without ``[sweep] reaching = true``.
RULES: dict[str, ColumnRule] = {
    "rms": _FINITE_MAGNITUDE, "rms_edot": _FINITE_MAGNITUDE, "max_abs_u": _FINITE_MAGNITUDE,
    "chattering": ColumnRule("{c} < 0", "a magnitude, >= 0", lambda v, t: v >= 0,
                             null_ok=True),
    "energy": _MAGNITUDE, "max_abs_eps_tail": _MAGNITUDE,
    **{name: _TIME for name in METRIC_NAMES
       if name.startswith(("settle_", "first_entry_")) or name == "reach_time"},
    "delta": ColumnRule("{c} IS NULL OR {c} <= 0", "a layer width, > 0", lambda v, t: v > 0),
    "s0": ColumnRule(f"{{c}} <= -{_INF} OR {{c}} >= {_INF}", "finite",
                     lambda v, t: math.isfinite(v), null_ok=True),
    "reach_bound": ColumnRule(f"{{c}} < 0 OR {{c}} >= {_INF}", "finite and >= 0",
                              lambda v, t: 0 <= v < math.inf, null_ok=True),
    "t_r": _REACHING_TIME, "e36_entry": _REACHING_TIME,
    **{name: _FLAG for name in ("bound_holds", "layer_invariant", "e36_holds", "e37_holds")},
}
RULES.update({name: _REACHING_FIGURE for name in LOOP_METRICS if name not in RULES})
# A metric added to METRICS needs a rule of its own: the reaching default is not one.
_UNRULED = [name for name in METRIC_NAMES if RULES[name] is _REACHING_FIGURE]
if _UNRULED:
    raise RuntimeError(f"store_values.RULES has no rule for the metrics {_UNRULED}")


def _column_name(column: str) -> str:
    """``rms`` of ``rms_2``."""
    return column.rsplit("_", 1)[0]


def _problem(column: str, value, status: str, t_final: float) -> str | None:
    """Why ``value`` in ``column`` of a case of ``status`` is no value a sweep writes, or None.

    The same rules as the query of :func:`check_values`, in Python, to name the column.
    """
    rule = RULES[_column_name(column)]
    if status != STATUS_OK:
        if value is None:
            return None
        what = "was refused before it ran" if status == STATUS_INVALID else "stopped early"
        return f"status {status!r}: a case that {what} has no metrics, NULL"
    if value is None:
        return None if rule.null_ok else ("status 'ok': a case that ran to t_final has a "
                                          "number in every metric column")
    return None if rule.test(float(value), t_final) else rule.what


def check_values(db: sqlite3.Connection, path: Path, n_loops: int,
                 t_final: float | None) -> None:
    """Refuse the first row whose per-loop columns hold a number or a NULL no sweep writes.

    A case with status ``ok`` holds a number in every metric column (NULL only where
    :data:`RULES` allows it) and every number meets its column's rule; a failed or refused
    case holds NULL in every per-loop column, and ``fail_step`` is -1 unless the run failed.

    Parameters
    ----------
    db : sqlite3.Connection
        A connection to the store, whose ``cases`` table has passed
        :func:`~fvsafc.experiments.store_checks.check_rows` (its columns and types).
    path : Path
        The store, for messages.
    n_loops : int
        Its loop count.
    t_final : float or None
        The horizon its ``meta`` records; None (a store written before it was recorded): the
        times are checked against no upper bound.

    Raises
    ------
    StoreDamaged
        Naming the case, the column and the value.
    """
    t = repr(float(t_final)) if t_final is not None else _INF
    columns = loop_columns(n_loops)
    wrong_ok = " OR ".join(f"({RULES[_column_name(c)].sql.format(c=c, t=t)})" for c in columns)
    wrong_failed = " OR ".join(f"{c} IS NOT NULL" for c in columns)
    failed = f"status NOT IN ('{STATUS_OK}', '{STATUS_INVALID}')"
    where = (f"(status = '{STATUS_OK}' AND ({wrong_ok})) OR (status != '{STATUS_OK}' AND "
             f"({wrong_failed})) OR fail_step < -1 OR (NOT {failed} AND fail_step != -1)")
    row = db.execute(f"SELECT * FROM cases WHERE {where} ORDER BY case_index LIMIT 1"
                     ).fetchone()
    if row is None:
        return
    names = [c[0] for c in db.execute("SELECT * FROM cases LIMIT 0").description]
    values = dict(zip(names, row))
    status, index = values["status"], values["case_index"]
    for column in loop_columns(n_loops):
        reason = _problem(column, values[column], status, float(t))
        if reason is not None:
            shown = "NULL" if values[column] is None else repr(float(values[column]))
            raise StoreDamaged(f"store {path} is damaged: case {index} has {shown} in column "
                               f"{column}, not a value a sweep writes there ({reason}); "
                               f"{RESTORE}")
    raise StoreDamaged(f"store {path} is damaged: case {index} has fail_step "
                       f"{values['fail_step']} with status {status!r}, not a value a sweep "
                       f"writes there (-1 unless the run failed at a step >= 0); {RESTORE}")


def check_contents(db: sqlite3.Connection, path: Path, meta: dict) -> None:
    """The checks of a store's values beyond their types: :func:`check_values` and the draws
    (:func:`fvsafc.experiments.store_draws.check_draws`).

    Parameters
    ----------
    db : sqlite3.Connection
        A connection to a store that passed
        :func:`~fvsafc.experiments.store_checks.inspect_store`.
    path : Path
        The store, for messages.
    meta : dict
        Its ``meta`` table.

    Raises
    ------
    StoreDamaged
        Naming the case, the column and the value.
    """
    from fvsafc.experiments.store_draws import check_draws

    try:
        if db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'cases'"
                      ).fetchone() is None:
            return
        t_final = json.loads(meta["t_final"]) if "t_final" in meta else None
        check_values(db, path, int(meta["n_loops"]), t_final)
        check_draws(db, path, meta)
    except sqlite3.DatabaseError as exc:
        raise database_error(path, exc) from None
