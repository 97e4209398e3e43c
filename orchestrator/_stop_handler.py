"""The stop path's C signal handler (``stop.signals_stop``), compiled once and cached: importing this module
loads it. It writes the signal's number into the stop flag of the control block whose address is in the
process-wide slot ``rths_stop_slot``, unless a cause is there already. Async-signal-safe: two atomic loads
and a store, no call."""

import ctypes

import llvmlite.binding as ll
from numba import cfunc, types

from ._rt_intrinsics import load_i64, slot_address, store_i64

slot = ctypes.c_int64(0)  # the control block's address (0: none)
ll.add_symbol("rths_stop_slot", ctypes.addressof(slot))


@cfunc(types.void(types.int32), cache=True)
def handler(signum):
    block = slot_address()
    if block != 0 and load_i64(block) == 0:
        store_i64(block, signum)
