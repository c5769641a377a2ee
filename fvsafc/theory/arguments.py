"""Argument checks of the settling-time functions: finite arrays, admissible sets, no NaN out.

Each raises :class:`fvsafc.common.errors.ParameterError` naming the constraint and the first
offending value (with its index for arrays).
"""

from __future__ import annotations

import numpy as np

from fvsafc.common.errors import ParameterError


# ----------------------------------------------------------------------------- validation
def _as_array(name: str, value) -> np.ndarray:
    # np.asarray("1", float) is 1.0 and None becomes nan: only numbers are numbers here.
    raw = np.asarray(value)
    odd = raw.dtype.kind not in "iufO" or (raw.dtype.kind == "O" and any(
        v is None or isinstance(v, (str, bytes, bool, np.bool_)) for v in raw.flat))
    try:
        if odd:
            raise TypeError
        arr = raw.astype(float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number or array, got "
                             f"{type(value).__name__} {value!r}") from None
    if not np.isfinite(arr).all():
        bad = arr[~np.isfinite(arr)].flat[0]
        raise ParameterError(f"{name} must be finite, got {bad}")
    return arr


def _first_bad(arr: np.ndarray, ok: np.ndarray) -> str:
    bad = np.flatnonzero(~np.broadcast_to(ok, arr.shape))[0]
    value = arr.flat[bad]
    index = tuple(int(i) for i in np.unravel_index(bad, arr.shape))
    where = f" (at index {index})" if arr.ndim else ""
    return f"{value:g}{where}"


def _require(name: str, arr: np.ndarray, ok: np.ndarray, constraint: str) -> None:
    if not np.all(ok):
        raise ParameterError(f"{name} must {constraint}, got {_first_bad(arr, ok)}")


def _positive(name: str, value) -> np.ndarray:
    arr = _as_array(name, value)
    _require(name, arr, arr > 0, "be > 0")
    return arr


def _nonnegative(name: str, value) -> np.ndarray:
    arr = _as_array(name, value)
    _require(name, arr, arr >= 0, "be >= 0")
    return arr


def _result(out: np.ndarray, what: str, *, allow_inf: bool = False):
    """Return a float for 0-d results; refuse to hand back NaN (and inf unless allowed)."""
    if np.isnan(out).any() or (not allow_inf and np.isinf(out).any()):
        raise OverflowError(f"{what} is not representable in float64 for these arguments "
                            f"(got {out[~np.isfinite(out)].flat[0]})")
    return float(out) if out.ndim == 0 else out


def _broadcast(*arrays):
    shape = np.broadcast_shapes(*(arr.shape for arr in arrays))
    flat = [np.broadcast_to(arr, shape).ravel() for arr in arrays]
    return shape, flat
