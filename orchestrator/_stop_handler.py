"""The stop path's C signal handler (``stop.signals_stop``), compiled once and cached: importing this module
loads it. It writes the signal's number into the stop flag of the control block whose address is in the
process-wide slot ``rths_stop_slot``, unless a cause is there already. In the process that calls the FMUs it
also arms ``alarm(rths_alarm_seconds)``, once (``stop.fmu_calls_end_after_a_stop``): an FMU call that never
returns cannot see the flag. Async-signal-safe: atomic loads and stores, and alarm(2)."""

import ctypes

import llvmlite.binding as ll
from numba import cfunc, types

from ._rt_intrinsics import call_alarm, load_i64, process_slot, store_i64

slot = ctypes.c_int64(0)           # the control block's address (0: none)
alarm_seconds = ctypes.c_int64(0)  # 0: a stop arms no alarm (this process calls no FMU, or it is armed)
alarm_function = ctypes.c_int64(ctypes.cast(ctypes.CDLL(None).alarm, ctypes.c_void_p).value)
for _symbol, _value in (("rths_stop_slot", slot), ("rths_alarm_seconds", alarm_seconds),
                        ("rths_alarm_function", alarm_function)):
    ll.add_symbol(_symbol, ctypes.addressof(_value))
_block, _ = process_slot("rths_stop_slot")
_seconds, _seconds_address = process_slot("rths_alarm_seconds")
_function, _ = process_slot("rths_alarm_function")


@cfunc(types.void(types.int32), cache=True)
def handler(signum):
    block = _block()
    if block != 0 and load_i64(block) == 0:
        store_i64(block, signum)
    seconds = _seconds()
    if seconds > 0:
        store_i64(_seconds_address(), 0)
        call_alarm(_function(), seconds)
