"""How the compiled loop calls a plant's f and g: through C function pointers.

The loop of :mod:`fvsafc.simulation.loop_template` is the same for every plant; only f_i(x, t)
and g_i(x(t - tau_i), t) of (1) differ. Each plant's module prints them as numba functions of
arrays and wraps each in a C callback of :data:`ACCEL_SIGNATURE` (``@cfunc``). The loop
receives the two callbacks' addresses as integers and calls them with :func:`call_plant`, so
one compiled loop serves every plant and a new plant compiles its two small functions, not
the loop. (numba's first-class function arguments would do the same, but are typed in Python
on every call of the loop: 55 us more per call than these two integers.)

The arithmetic is unchanged: the same printed expressions, evaluated in the same order, give
the same bits whether inlined into the loop or called through a pointer (numba contracts no
multiply-add without ``fastmath``).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core.errors import TypingError
from numba.extending import intrinsic

__all__ = ["ACCEL_SIGNATURE", "call_plant"]

#: ``void(t, x, p, out)``: time, state (or the delayed states, loop by loop, row-major),
#: coefficients and the per-loop output, as pointers to float64.
ACCEL_SIGNATURE = types.void(types.float64, types.CPointer(types.float64),
                             types.CPointer(types.float64), types.CPointer(types.float64))


def _c_float64_array(a, name: str) -> None:
    if not (isinstance(a, types.Array) and a.dtype == types.float64 and a.layout == "C"):
        raise TypingError(f"{name} takes a C-contiguous float64 array, got {a}")


@intrinsic
def call_plant(typingctx, address, t, x, p, out):
    """Call the callback of :data:`ACCEL_SIGNATURE` at ``address`` on three arrays.

    Parameters
    ----------
    typingctx : numba typing context
        Passed by numba (a call from compiled code gives the five arguments below).
    address : int
        The callback's address (``cfunc.address`` of the plant module's ``accel_*_c``); it
        must stay loaded while the loop runs.
    t : float
        Time.
    x, p, out : ndarray of float64, C-contiguous
        State (or delayed states), coefficients, output: passed by their data pointers.

    Returns
    -------
    None
    """
    if not isinstance(address, types.Integer):
        raise TypingError(f"call_plant takes the callback's address as an integer, got {address}")
    for a, name in ((x, "x"), (p, "p"), (out, "out")):
        _c_float64_array(a, f"call_plant's {name}")

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [double] + [double.as_pointer()] * 3)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        t_value = context.cast(builder, args[1], signature.args[1], types.float64)
        pointers = [context.make_array(ty)(context, builder, value).data
                    for ty, value in zip(signature.args[2:], args[2:])]
        builder.call(fn, [t_value, *pointers])
        return context.get_dummy_value()

    return types.void(address, t, x, p, out), codegen
