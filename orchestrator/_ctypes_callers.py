"""The Python driver's callers: a C function called by its address through ctypes (the numba driver calls
the same addresses through intrinsics, ``_intrinsics.py``)."""

from __future__ import annotations

import ctypes

_SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
_DER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                        ctypes.c_void_p)
_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
_STATUS = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p)


class _CtypesCaller:
    """Calls a C function given its address, with one ctypes prototype per address."""

    def __init__(self, prototype):
        self.prototype, self.cache = prototype, {}

    def __call__(self, address, component, *args):
        fn = self.cache.get(address)
        if fn is None:
            fn = self.cache[address] = self.prototype(int(address))
        return fn(int(component), *args)  # ctypes takes no numpy integers as pointers


call_set, call_der, call_step = _CtypesCaller(_SET), _CtypesCaller(_DER), _CtypesCaller(_STEP)
call_status = _CtypesCaller(_STATUS)
