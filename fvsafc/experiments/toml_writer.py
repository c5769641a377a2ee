"""Writing experiment files: TOML text of a configuration, for replays of single cases.

:func:`config_document` turns a resolved configuration back into an experiment document (no
sweep) and :func:`dumps_toml` prints it; ``fvsafc simulate`` on the result reruns exactly that
case. ``tomllib`` reads only, so the small writer here covers what experiment files hold.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping

from fvsafc.experiments.schema import PLANT_OPTIONS

__all__ = ["dumps_toml", "config_document"]


def dumps_toml(doc: Mapping) -> str:
    """TOML text of a nested mapping.

    Parameters
    ----------
    doc : mapping
        Tables, arrays of tables, strings, booleans, numbers (``nan`` and ``inf`` included) and
        arrays of them: what experiment files hold.

    Returns
    -------
    str
        Text that ``tomllib.loads`` reads back to an equal mapping.
    """
    lines: list[str] = []

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "nan"
            if math.isinf(v):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, Mapping):
            return "{" + ", ".join(f"{key(k)} = {value(x)}" for k, x in v.items()) + "}"
        raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML")

    def key(k: str) -> str:
        return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)

    def is_table_array(v) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, Mapping) for x in v)

    def emit(table: Mapping, prefix: str) -> None:
        simple = [(k, v) for k, v in table.items()
                  if not isinstance(v, Mapping) and not is_table_array(v)]
        if prefix and (simple or not table):
            lines.append(f"\n[{prefix}]")
        for k, v in simple:
            lines.append(f"{key(k)} = {value(v)}")
        for k, v in table.items():
            name = f"{prefix}.{key(k)}" if prefix else key(k)
            if isinstance(v, Mapping):
                emit(v, name)
            elif is_table_array(v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    for k2, v2 in item.items():
                        lines.append(f"{key(k2)} = {value(v2)}")

    emit(doc, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def config_document(cfg: Mapping, *, name: str, description: str = "",
                    tuning: Mapping | None = None) -> dict:
    """An experiment document without a sweep holding a resolved configuration.

    Parameters
    ----------
    cfg : mapping
        A resolved configuration (:meth:`fvsafc.experiments.config.Experiment.resolve`).
    name : str
        ``experiment.name`` of the document.
    description : str
        ``experiment.description``.
    tuning : mapping or None
        The ``[tuning]`` table of the file the case came from (its objective weights), kept
        so that ``fvsafc compare`` and ``fvsafc report`` of the document rank the controllers
        as they do on that file; None writes none.

    Returns
    -------
    dict
        Plain values only, so that ``fvsafc simulate`` reruns exactly that case (the weights
        seed included).
    """
    doc: dict = {"experiment": {"name": name, "description": description}}
    p = cfg["plant"]
    plant = {k: p[k] for k in ("example", "variant", *PLANT_OPTIONS) if k in p}
    plant["loops"] = p["loops"]
    for k in ("f", "g", "tau", "d", "units"):
        if k in p:
            plant[k] = list(p[k])
    plant["x0"] = [float(v) for v in p["x0"]]
    plant["parameters"] = dict(p["parameters"])
    for k in ("variation", "noise"):
        if k in p:
            plant[k] = dict(p[k])
    doc["plant"] = plant
    c = cfg["controller"]
    doc["controller"] = {k: v for k, v in c.items() if k != "loop"}
    doc["controller"]["loop"] = [dict(g) for g in c["loop"]]
    doc["simulation"] = dict(cfg["simulation"])
    if tuning:
        doc["tuning"] = {"weights": [float(w) for w in tuning["weights"]]}
    return doc
