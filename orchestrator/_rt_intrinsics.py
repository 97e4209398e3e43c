"""numba intrinsics of the stop path and the pacing: atomic loads and stores at an address, the stop slot
(a symbol the process registers, so that cached code finds it), and clock calls by address."""

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._intrinsics import _caller

_i64 = types.int64


@intrinsic
def load_i64(typingctx, address):
    def codegen(context, builder, signature, args):
        return builder.load_atomic(builder.inttoptr(args[0], ir.IntType(64).as_pointer()), "monotonic", 8)
    return types.int64(types.int64), codegen


@intrinsic
def store_i64(typingctx, address, value):
    def codegen(context, builder, signature, args):
        builder.store_atomic(args[1], builder.inttoptr(args[0], ir.IntType(64).as_pointer()), "monotonic", 8)
        return context.get_dummy_value()
    return types.void(types.int64, types.int64), codegen


@intrinsic
def slot_address(typingctx):
    """The value of the process's ``rths_stop_slot`` (``stop._slot``): the control block's address."""
    def codegen(context, builder, signature, args):
        slot = builder.module.globals.get("rths_stop_slot")
        if slot is None:
            slot = ir.GlobalVariable(builder.module, ir.IntType(64), "rths_stop_slot")
            slot.linkage = "external"
        return builder.load_atomic(slot, "monotonic", 8)
    return types.int64(), codegen


@intrinsic
def call_gettime(typingctx, address, clock, timespec):
    """clock_gettime(clock, struct timespec *)"""
    return _caller((_i64, _i64))(typingctx, address, clock, timespec)


@intrinsic
def call_sleep(typingctx, address, clock, flags, request, remain):
    """clock_nanosleep(clock, flags, const struct timespec *request, struct timespec *remain)"""
    return _caller((_i64, _i64, _i64, _i64))(typingctx, address, clock, flags, request, remain)
