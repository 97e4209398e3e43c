"""The per-step loop of the master: propagate values through the wiring, log, step every FMU.

Two drivers run the same loop over the same tables and give bit-identical results:

* ``numba``: compiled with ``@njit(cache=True)``; FMI functions are called through their C addresses, which
  arrive as plain integers (so the compiled code holds no addresses and can be cached);
* ``python``: the same statements in plain Python with ctypes calls, the fallback and the debugging path.

Tables (built by ``master.py``; the loop knows nothing about particular models):

``ops[j] = (kind, src, src_vr, dst, dst_vr, coupling, order, inner)``, executed in this order at every
communication point; kind 0 = an excitation (``src`` indexes ``src_values``), kind 1 = an FMU output (``src`` is
the FMU); coupling 0 = hold, 1 = extrapolate linearly from the last two values, 2 = the source's output
derivatives up to ``order`` (for excitations: their exact slope); inner 0 = the target steps at h, 1 = the
target is in the fast group and the source is not, 2 = both are in the fast group (multi-rate).
``log_vars[j] = (fmu, vr)`` read every ``every``-th point. ``functions[f]`` holds the addresses of
``STEP_FUNCTIONS`` of FMU f and ``components[f]`` its instance.
"""

from __future__ import annotations

import ctypes

import numpy as np

from .realtime import PACED, pace

HOLD, EXTRAPOLATE, EXACT = 0, 1, 2
SET_REAL, GET_REAL, DO_STEP, SET_INPUT_DER, GET_OUTPUT_DER = range(5)
# outcome[0] = communication points done, outcome[1] = what stopped the run, [2] = FMU, [3] = value reference
DONE, FMI_ERROR, NOT_FINITE, INTERLOCK, STOPPED = 0, 1, 2, 3, 4  # STOPPED: [2] = the cause (stop.py)
ABORT, WARN = 0, 1
FMI_ERROR_STATUS = 3  # fmi2Error; Discard (2) is treated as an error as well, Warning (1) is not


def _loop(k_begin, k_end, n_points, t0, h, components, functions, ops, src_values, src_slopes, log_vars, every,
          log, previous, outcome, vr_buf, val_buf, order_buf, fast, n_inner, poly, interlocks, limits, trips, control,
          step_times):
    """Communication points k_begin .. k_end-1. Written once: run as Python with ctypes callers, or compiled
    by numba with the same code and intrinsic callers (``_compile_numba``).

    Multi-rate: FMUs with ``fast[f] = 1`` step ``n_inner`` times per step of h. Before each of their sub-steps
    i > 0 the inputs they receive are set again: from a fast source, read anew (``ops[j, 7] = 2``); from a
    slow source or an excitation, the polynomial set at t_k evaluated at the sub-step (``ops[j, 7] = 1``).
    ``poly[j]`` keeps (value, d1, d2, orders) as set at t_k.

    Interlocks, checked at every communication point: ``interlocks[m] = (fmu, vr, fmu2, vr2, action)`` trips
    when |value (minus the second signal, if vr2 >= 0)| >= ``limits[m]``; ``trips[m]`` counts the points,
    keeps the first and the value there; ``action`` ABORT stops the run at that point.

    The stop path (``stop.py``): a cause in ``control[0]`` stops the run at the next communication point.
    Real time (``realtime.py``): with ``control[realtime.PACED]`` set, ``pace`` records each point's timing in
    ``step_times`` and waits for its deadline."""
    p_vr, p_val, p_order = vr_buf.ctypes.data, val_buf.ctypes.data, order_buf.ctypes.data  # once per call
    h_inner = h / n_inner
    for k in range(k_begin, k_end):
        if control[0] != 0:
            outcome[0], outcome[1], outcome[2], outcome[3] = k, STOPPED, control[0], -1
            return
        t = t0 + k * h
        for i in range(n_inner):
            dt = i * h_inner
            for j in range(ops.shape[0]):
                kind, src, src_vr, dst, dst_vr, coupling, order, inner = ops[j, 0], ops[j, 1], ops[j, 2], \
                    ops[j, 3], ops[j, 4], ops[j, 5], ops[j, 6], ops[j, 7]
                if i > 0 and inner == 0:
                    continue
                if i > 0 and inner == 1:
                    value = poly[j, 0] + dt * (poly[j, 1] + 0.5 * dt * poly[j, 2])
                    d1, d2, orders = poly[j, 1] + dt * poly[j, 2], poly[j, 2], int(poly[j, 3])
                else:
                    if kind == 0:
                        value = src_values[src, k]
                    else:
                        vr_buf[0] = src_vr
                        status = call_set(functions[src, GET_REAL], components[src], p_vr, 1, p_val)
                        if status >= 2:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, src, src_vr
                            return
                        value = val_buf[0]
                    if not np.isfinite(value):
                        outcome[0], outcome[1], outcome[2], outcome[3] = k, NOT_FINITE, src, src_vr
                        return
                    d1, d2, orders = 0.0, 0.0, 0
                    if coupling == EXTRAPOLATE and (k > 0 or i > 0):
                        d1, orders = (value - previous[j]) / (h_inner if inner == 2 else h), 1
                    elif coupling == EXACT and kind == 0:
                        d1, orders = src_slopes[src, k], 1
                    elif coupling == EXACT:
                        for n in range(1, order + 1):
                            vr_buf[0] = src_vr
                            order_buf[0] = n
                            status = call_der(functions[src, GET_OUTPUT_DER], components[src], p_vr, 1, p_order,
                                              p_val)
                            if status >= 2:
                                outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, src, src_vr
                                return
                            if n == 1:
                                d1 = val_buf[0]
                            else:
                                d2 = val_buf[0]
                        orders = order
                    previous[j] = value
                    poly[j, 0], poly[j, 1], poly[j, 2], poly[j, 3] = value, d1, d2, orders
                vr_buf[0] = dst_vr
                val_buf[0] = value
                status = call_set(functions[dst, SET_REAL], components[dst], p_vr, 1, p_val)
                if status < 2 and orders >= 1:
                    order_buf[0] = 1
                    val_buf[0] = d1
                    status = call_der(functions[dst, SET_INPUT_DER], components[dst], p_vr, 1, p_order, p_val)
                if status < 2 and orders >= 2:
                    order_buf[0] = 2
                    val_buf[0] = d2
                    status = call_der(functions[dst, SET_INPUT_DER], components[dst], p_vr, 1, p_order, p_val)
                if status >= 2:
                    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, dst, dst_vr
                    return
            if i == 0:
                for m in range(interlocks.shape[0]):
                    value = 0.0
                    for side in range(2):
                        f, vr = interlocks[m, 2 * side], interlocks[m, 2 * side + 1]
                        if vr < 0:
                            continue
                        vr_buf[0] = vr
                        status = call_set(functions[f, GET_REAL], components[f], p_vr, 1, p_val)
                        if status >= 2:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, vr
                            return
                        value = value + val_buf[0] if side == 0 else value - val_buf[0]
                    if abs(value) >= limits[m]:
                        if trips[m, 0] == 0:
                            trips[m, 1], trips[m, 2] = k, value
                        trips[m, 0] += 1
                        if interlocks[m, 4] == ABORT:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, INTERLOCK, m, -1
                            return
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
                    if fast[f] == 0:
                        status = call_step(functions[f, DO_STEP], components[f], t, h, 1)
                        if status >= 2:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, -1
                            return
            if n_inner > 1:
                for f in range(components.shape[0]):
                    if fast[f] == 1:
                        status = call_step(functions[f, DO_STEP], components[f], t + dt, h_inner, 1)
                        if status >= 2:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, -1
                            return
        if control[PACED] != 0:
            pace(k, control, step_times)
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
        from .realtime import compiled_pace
        namespace = dict(globals(), call_set=_intrinsics.call_set, call_der=_intrinsics.call_der,
                         call_step=_intrinsics.call_step, pace=compiled_pace())
        # the same code object, with globals in which the callers are intrinsics
        compiled_source = pytypes.FunctionType(_loop.__code__, namespace, "_loop")
        _numba_loop = njit(cache=True)(compiled_source)
    return _numba_loop


def run_numba(*args):
    _compile_numba()(*args)


DRIVERS = {"numba": run_numba, "python": _loop}
