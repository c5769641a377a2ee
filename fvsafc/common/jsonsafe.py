"""Values as plain JSON types: the one conversion every writer of JSON uses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["json_safe", "without_keys", "WALL_TIME_KEYS"]


def json_safe(obj: Any) -> Any:
    """``obj`` with JSON types only: numpy scalars and arrays to Python, non-finite floats
    (a time never reached, a bound that does not exist) to ``None``, tuples to lists, mapping
    keys to strings.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars, numbers, strings, None.

    Returns
    -------
    object
        The same structure in JSON types; any other object becomes its ``str``.
    """
    kind = type(obj)
    # The exact builtins first, as the chain below returns them: most values are of these, and
    # the chain of isinstance tests took most of the time of a run's gains.
    if kind is float:
        return obj if math.isfinite(obj) else None
    if kind is str or kind is int or obj is None:
        return obj
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


#: Keys of wall times: they differ between runs, the numbers beside them must not.
WALL_TIME_KEYS = ("wall_time_s", "seconds")


def without_keys(obj: Any, keys: tuple[str, ...] = WALL_TIME_KEYS) -> Any:
    """``obj`` without the entries ``keys`` of its dicts, in nested dicts and lists.

    Parameters
    ----------
    obj : object
        Nested dicts and lists.
    keys : tuple of str
        Keys to leave out (default :data:`WALL_TIME_KEYS`: files rewritten by a rerun stay
        byte-identical).

    Returns
    -------
    object
        A copy of the structure without those keys.
    """
    if isinstance(obj, dict):
        return {k: without_keys(v, keys) for k, v in obj.items() if k not in keys}
    if isinstance(obj, list):
        return [without_keys(v, keys) for v in obj]
    return obj
