"""How the compiled loop calls a plant's f and g: through C function pointers.

The loop of :mod:`fvsafc.simulation.loop_template` is the same for every plant; only f_i(x, t)
and g_i(x(t - tau_i), t) of (1) differ. Each plant's module prints them as numba functions of
arrays and wraps each in a C callback of :data:`ACCEL_SIGNATURE` (``@cfunc``); the loop
receives the two callbacks as arguments, typed by that signature alone, so one compiled loop
serves every plant and a new plant compiles its two small functions, not the loop. The loop
passes its arrays by :func:`data_pointer`.

The arithmetic is unchanged: the same printed expressions, evaluated in the same order, give
the same bits whether inlined into the loop or called through a pointer (numba contracts no
multiply-add without ``fastmath``).
"""

from __future__ import annotations

import warnings

from numba import types
from numba.core.errors import NumbaExperimentalFeatureWarning, TypingError
from numba.extending import intrinsic

__all__ = ["ACCEL_SIGNATURE", "data_pointer"]

# numba calls first-class function types experimental, and says so on every compilation of a
# loop that takes one. The callbacks are plain C functions of a fixed signature, and the
# bit-identity and reference tests cover the loop that calls them.
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

#: ``void(t, x, p, out)``: time, state (or the delayed states, loop by loop, row-major),
#: coefficients and the per-loop output, as pointers to float64.
ACCEL_SIGNATURE = types.void(types.float64, types.CPointer(types.float64),
                             types.CPointer(types.float64), types.CPointer(types.float64))


@intrinsic
def data_pointer(typingctx, a):
    """Pointer to the first element of a C-contiguous float64 array, for a plant callback.

    Parameters
    ----------
    typingctx : numba typing context
        Passed by numba (a call from compiled code gives ``a`` alone).
    a : ndarray of float64, C-contiguous (any dimension)
        The array; it must outlive the call the pointer is passed to.

    Returns
    -------
    CPointer(float64)
    """
    if not (isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C"):
        raise TypingError(f"data_pointer takes a C-contiguous float64 array, got {a}")

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return types.CPointer(types.float64)(a), codegen
