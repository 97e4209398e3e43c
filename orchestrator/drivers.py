"""The per-step loop of the master: propagate values through the wiring, log, step every FMU.

Two drivers run the same loop over the same tables and give bit-identical results:

* ``numba``: compiled with ``@njit(cache=True)``; FMI functions are called through their C addresses, which
  arrive as plain integers (so the compiled code holds no addresses and can be cached);
* ``python``: the same statements in plain Python with ctypes calls, the fallback and the debugging path.

Tables (built by ``master.py``; the loop knows nothing about particular models):

``ops[j] = (kind, src, src_vr, dst, dst_vr, coupling, order)``, executed in this order at every communication
point; kind 0 = an excitation (``src`` indexes ``src_values``), kind 1 = an FMU output (``src`` is the FMU);
coupling 0 = hold, 1 = extrapolate linearly from the last two values, 2 = the source's output derivatives up
to ``order`` (for excitations: their exact slope).
``log_vars[j] = (fmu, vr)`` read every ``every``-th point. ``functions[f]`` holds the addresses of
``STEP_FUNCTIONS`` of FMU f and ``components[f]`` its instance.
"""

from __future__ import annotations

import ctypes

import numpy as np

HOLD, EXTRAPOLATE, EXACT = 0, 1, 2
SET_REAL, GET_REAL, DO_STEP, SET_INPUT_DER, GET_OUTPUT_DER = range(5)
# outcome[0] = communication points done, outcome[1] = what stopped the run, [2] = FMU, [3] = value reference
DONE, FMI_ERROR, NOT_FINITE = 0, 1, 2
FMI_ERROR_STATUS = 3  # fmi2Error; Discard (2) is treated as an error as well, Warning (1) is not


def _loop(k_begin, k_end, n_points, t0, h, components, functions, ops, src_values, src_slopes, log_vars, every,
          log, previous, outcome, vr_buf, val_buf, order_buf):
    """Communication points k_begin .. k_end-1. Written once: run as Python with ctypes callers, or compiled
    by numba with the same code and intrinsic callers (``_compile_numba``)."""
    p_vr, p_val, p_order = vr_buf.ctypes.data, val_buf.ctypes.data, order_buf.ctypes.data  # once per call
    for k in range(k_begin, k_end):
        t = t0 + k * h
        for j in range(ops.shape[0]):
            kind, src, src_vr, dst, dst_vr, coupling, order = ops[j, 0], ops[j, 1], ops[j, 2], ops[j, 3], \
                ops[j, 4], ops[j, 5], ops[j, 6]
            if kind == 0:
                value = src_values[src, k]
            else:
                vr_buf[0] = src_vr
                status = call_set(functions[src, GET_REAL], components[src], p_vr, 1,
                                    p_val)
                if status >= 2:
                    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, src, src_vr
                    return
                value = val_buf[0]
            if not np.isfinite(value):
                outcome[0], outcome[1], outcome[2], outcome[3] = k, NOT_FINITE, src, src_vr
                return
            vr_buf[0] = dst_vr
            val_buf[0] = value
            status = call_set(functions[dst, SET_REAL], components[dst], p_vr, 1, p_val)
            if status >= 2:
                outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, dst, dst_vr
                return
            slope_known = False
            if coupling == EXTRAPOLATE and k > 0:
                val_buf[0] = (value - previous[j]) / h
                slope_known = True
            elif coupling == EXACT and kind == 0:
                val_buf[0] = src_slopes[src, k]
                slope_known = True
            if slope_known:
                order_buf[0] = 1
                status = call_der(functions[dst, SET_INPUT_DER], components[dst], p_vr, 1,
                                    p_order, p_val)
                if status >= 2:
                    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, dst, dst_vr
                    return
            elif coupling == EXACT:
                for n in range(1, order + 1):
                    vr_buf[0] = src_vr
                    order_buf[0] = n
                    status = call_der(functions[src, GET_OUTPUT_DER], components[src], p_vr, 1,
                                        p_order, p_val)
                    if status >= 2:
                        outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, src, src_vr
                        return
                    vr_buf[0] = dst_vr
                    status = call_der(functions[dst, SET_INPUT_DER], components[dst], p_vr, 1,
                                        p_order, p_val)
                    if status >= 2:
                        outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, dst, dst_vr
                        return
            previous[j] = value
        if k % every == 0:
            row = k // every
            for j in range(log_vars.shape[0]):
                vr_buf[0] = log_vars[j, 1]
                f = log_vars[j, 0]
                status = call_set(functions[f, GET_REAL], components[f], p_vr, 1, p_val)
                if status >= 2:
                    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, log_vars[j, 1]
                    return
                log[row, j] = val_buf[0]
        if k == n_points - 1:
            outcome[0] = k + 1
            return
        for f in range(components.shape[0]):
            status = call_step(functions[f, DO_STEP], components[f], t, h, 1)
            if status >= 2:
                outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, -1
                return
        outcome[0] = k + 1


# ---- python driver: ctypes callers -------------------------------------------------------------------

_SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
_DER = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                        ctypes.c_void_p)
_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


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


# ---- numba driver: the same loop, compiled, with intrinsics that call an address ---------------------

_numba_loop = None


def _compile_numba():
    global _numba_loop
    if _numba_loop is None:
        import types as pytypes

        from numba import njit

        from . import _intrinsics
        namespace = dict(globals(), call_set=_intrinsics.call_set, call_der=_intrinsics.call_der,
                         call_step=_intrinsics.call_step)
        compiled_source = pytypes.FunctionType(_loop.__code__, namespace, "_loop")
        _numba_loop = njit(cache=True)(compiled_source)
    return _numba_loop


def run_numba(*args):
    _compile_numba()(*args)


DRIVERS = {"numba": run_numba, "python": _loop}
