"""numba intrinsics that call a C function given its address as an integer.

Addresses arrive as arguments, so compiled code holds none and ``cache=True`` works across processes.
Pointer arguments are passed as 64-bit integers (``array.ctypes.data``), which the C calling convention
treats exactly like pointers.
"""

from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def _caller(target_types):
    def typer(typingctx, address, *args):
        sig = types.int32(address, *args)

        def codegen(context, builder, signature, llargs):
            values = [context.cast(builder, v, t, target) for v, t, target in
                      zip(llargs[1:], signature.args[1:], target_types)]
            fnty = ir.FunctionType(ir.IntType(32), [context.get_value_type(t) for t in target_types])
            address_value = context.cast(builder, llargs[0], signature.args[0], types.int64)
            fn = builder.inttoptr(address_value, fnty.as_pointer())
            return builder.call(fn, values)

        return sig, codegen

    return typer


_i64, _f64, _i32 = types.int64, types.float64, types.int32


@intrinsic
def call_set(typingctx, address, comp, vrs, n, values):
    """fmi2SetReal / fmi2GetReal(comp, vr[], n, value[])"""
    return _caller((_i64, _i64, _i64, _i64))(typingctx, address, comp, vrs, n, values)


@intrinsic
def call_der(typingctx, address, comp, vrs, n, orders, values):
    """fmi2SetRealInputDerivatives / fmi2GetRealOutputDerivatives(comp, vr[], n, order[], value[])"""
    return _caller((_i64, _i64, _i64, _i64, _i64))(typingctx, address, comp, vrs, n, orders, values)


@intrinsic
def call_step(typingctx, address, comp, t, h, flag):
    """fmi2DoStep(comp, t, h, noSetFMUStatePriorToCurrentPoint)"""
    return _caller((_i64, _f64, _f64, _i32))(typingctx, address, comp, t, h, flag)


@intrinsic
def call_status(typingctx, address, comp, kind, value):
    """fmi2GetBooleanStatus(comp, kind, value*)"""
    return _caller((_i64, _i32, _i64))(typingctx, address, comp, kind, value)
