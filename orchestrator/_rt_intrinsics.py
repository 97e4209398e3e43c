"""numba intrinsics of the stop path and the pacing: atomic loads and stores at an address, the process's slots
(symbols it registers, so that cached code finds them), and clock and alarm calls by address."""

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


def process_slot(symbol: str):
    """Intrinsics of an int64 the process registers under ``symbol`` (``llvmlite.binding.add_symbol``), so that
    cached code finds it in any process: (its value, read atomically; its address)."""
    def global_of(builder):
        variable = builder.module.globals.get(symbol)
        if variable is None:
            variable = ir.GlobalVariable(builder.module, ir.IntType(64), symbol)
            variable.linkage = "external"
        return variable

    @intrinsic
    def value(typingctx):
        def codegen(context, builder, signature, args):
            return builder.load_atomic(global_of(builder), "monotonic", 8)
        return types.int64(), codegen

    @intrinsic
    def address(typingctx):
        def codegen(context, builder, signature, args):
            return builder.ptrtoint(global_of(builder), ir.IntType(64))
        return types.int64(), codegen
    return value, address


@intrinsic
def call_alarm(typingctx, address, seconds):
    """alarm(seconds)"""
    return _caller((_i64,))(typingctx, address, seconds)


@intrinsic
def call_gettime(typingctx, address, clock, timespec):
    """clock_gettime(clock, struct timespec *)"""
    return _caller((_i64, _i64))(typingctx, address, clock, timespec)


@intrinsic
def call_sleep(typingctx, address, clock, flags, request, remain):
    """clock_nanosleep(clock, flags, const struct timespec *request, struct timespec *remain)"""
    return _caller((_i64, _i64, _i64, _i64))(typingctx, address, clock, flags, request, remain)
