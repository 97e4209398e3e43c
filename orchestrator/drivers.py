"""The per-step loop of the master: propagate values through the wiring, log, step every FMU.

Two drivers run the same loop over the same tables and give bit-identical results:

* ``numba``: compiled with ``@njit(cache=True)``; FMI functions are called through their C addresses, which
  arrive as plain integers (so the compiled code holds no addresses and can be cached);
* ``python``: the same statements in plain Python with ctypes calls, the fallback and the debugging path.

Tables (built by ``wiring.py``; the loop knows nothing about particular models):

``ops[j] = (kind, src, src_vr, dst, dst_vr, coupling, order, inner)``, executed in this order at every
communication point; kind 0 = an excitation (``src`` indexes ``src_values``), kind 1 = a Real FMU output into a
Real input (``src`` is the FMU), kind 2 = a general connection: ``typed[j] = (source type, target type, source
kind, delayed)`` with the types REAL, INTEGER, BOOLEAN, ``gains[j] = (scale, offset)``, and, for the ops listed in
``delayed``, the source's value read at the start of the communication point, before any input is set (a
one-step delay: what a Jacobi master does). The all-Real benchmark runs kinds 0 and 1 only, whose path does
not touch these tables.
coupling 0 = hold, 1 = extrapolate linearly from the last two values, 2 = the source's output derivatives up to
``order`` (for excitations: their exact slope); inner 0 = the target steps at h, 1 = the target is in the fast
group and the source is not, 2 = both are in the fast group (multi-rate).
Excitation i at point k is ``src_values[i, k % W]`` (a window, ``excitation_window.py``). ``log_vars[j] = (fmu,
vr, type)`` (fmu -1: excitation vr) read every ``every``-th point into row (k // every) % R of the ring ``log``
(``log_ring.py``). ``functions[f]``: the addresses of ``STEP_FUNCTIONS`` of FMU f, ``components[f]``: its
instance. Every Real value read is checked finite; ``warnings[f]`` counts FMU f's fmi2Warning returns.
"""

from __future__ import annotations

import collections

import numpy as np

from ._ctypes_callers import call_der, call_set, call_status, call_step
from .realtime import PACED, pace
from .stop import EXCITATIONS_BEHIND, LOG_BEHIND

HOLD, EXTRAPOLATE, EXACT = 0, 1, 2
COUPLINGS = {"hold": HOLD, "extrapolate": EXTRAPOLATE, "exact": EXACT}  # scenario name -> code in ops
EXCITATION, FMU_OUTPUT, GENERAL = 0, 1, 2
REAL, INTEGER, BOOLEAN = 0, 1, 2
SET_REAL, GET_REAL, DO_STEP, SET_INPUT_DER, GET_OUTPUT_DER, SET_INTEGER, GET_INTEGER, SET_BOOLEAN, GET_BOOLEAN, \
    GET_BOOLEAN_STATUS = range(10)
# outcome[0] = communication points done, outcome[1] = what stopped the run, [2] = FMU, [3] = value reference
# STOPPED: [2] = the cause (stop.py); outcome[DRAINED] = log rows the writer has drained (log_ring.py),
# outcome[FILLED] = points of the excitations the feeder has filled (excitation_window.py)
DONE, FMI_ERROR, NOT_FINITE, INTERLOCK, TERMINATED, LOOP_DIVERGED, STOPPED, WAIT = 0, 1, 2, 3, 4, 5, 6, 7
DRAINED, FILLED, OUTCOME_SLOTS = 4, 5, 6
ABORT, WARN = 0, 1
FMI_WARNING, FMI_DISCARD = 1, 2  # statuses >= FMI_DISCARD stop the run (a Discard with fmi2Terminated: normally)
INT32_MIN, INT32_MAX = -2147483648.0, 2147483647.0
FMI_TERMINATED = 3  # fmi2StatusKind: fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated


def _get(functions, components, f, vr, kind, vr_buf, val_buf, int_buf):
    """(status, value as float) of one variable of any type."""
    vr_buf[0] = vr
    if kind == REAL:
        status = call_set(functions[f, GET_REAL], components[f], vr_buf.ctypes.data, 1, val_buf.ctypes.data)
        return status, val_buf[0]
    status = call_set(functions[f, GET_INTEGER if kind == INTEGER else GET_BOOLEAN], components[f],
                      vr_buf.ctypes.data, 1, int_buf.ctypes.data)
    if kind == INTEGER:
        return status, float(int_buf[0])
    return status, 1.0 if int_buf[0] != 0 else 0.0


def _get_finite(functions, components, f, vr, kind, vr_buf, val_buf, int_buf, outcome, k):
    """(True, value), or (False, 0.0) with outcome recording why: the FMU refused, or the value is not finite."""
    status, value = _get(functions, components, f, vr, kind, vr_buf, val_buf, int_buf)
    if status >= 2 or not np.isfinite(value):
        outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR if status >= 2 else NOT_FINITE, f, vr
        return False, 0.0
    return True, value


def _set(functions, components, f, vr, kind, value, vr_buf, val_buf, int_buf):
    """Set one variable of any type from a float (Integer: rounded to nearest, clipped to 32 bits; Boolean:
    non-zero is true)."""
    vr_buf[0] = vr
    if kind == REAL:
        val_buf[0] = value
        return call_set(functions[f, SET_REAL], components[f], vr_buf.ctypes.data, 1, val_buf.ctypes.data)
    int_buf[0] = int(np.rint(min(max(value, INT32_MIN), INT32_MAX))) if kind == INTEGER else (1 if value != 0 else 0)
    return call_set(functions[f, SET_INTEGER if kind == INTEGER else SET_BOOLEAN], components[f],
                    vr_buf.ctypes.data, 1, int_buf.ctypes.data)


def _loop(k_begin, k_end, n_points, t0, h, components, functions, ops, src_values, src_slopes, log_vars, every,
          log, previous, outcome, vr_buf, val_buf, order_buf, fast, n_inner, poly, interlocks, limits, trips,
          typed, gains, delayed, delay_values, int_buf, warnings, period, refresh, segments, loop_limits, loop_prev,
          control, step_times):
    """Communication points k_begin .. k_end-1. Written once: run as Python with ctypes callers, or compiled
    by numba with the same code and intrinsic callers (``_compile_numba``).

    Multi-rate: FMUs with ``fast[f] = 1`` step ``n_inner`` times per step of h. Before each of their sub-steps
    i > 0 the inputs they receive are set again: from a fast source, read anew (``ops[j, 7] = 2``); from a
    slow source or an excitation, the polynomial set at t_k evaluated at the sub-step (``ops[j, 7] = 1``).
    ``poly[j]`` keeps (value, d1, d2, orders) as set at t_k.

    Slower FMUs: FMU f with ``period[f] = P > 1`` communicates every P points, at t_s = k_s h (k_s a multiple
    of P): its inputs are set there only, and it steps from t_s by P h at the last point of its period, so its
    outputs stay those of t_s in between. Op j is refreshed every ``refresh[j]`` points (the larger period of its
    two ends); in between, an op into a faster target sets the polynomial of t_s at the point (held, or with
    the slope where the coupling gives one).

    Interlocks, checked at every communication point: ``interlocks[m] = (fmu, vr, fmu2, vr2, action, type,
    type2)`` trips once |value (- the second signal if vr2 >= 0)| >= ``limits[m, 0]`` held at ``limits[m, 1]``
    points in a row (``trips[m]`` = tripped points, the first, the value there, the row); ABORT stops there.

    Algebraic loops (``algebraic_loops``): ``segments[s] = (first op, last op + 1, iterate)`` cover the ops in
    order; an iterated segment (its connections form a loop through direct feedthrough) is run again until no
    value it sets changes by more than ``loop_limits[1]`` from one pass to the next, at most ``loop_limits[0]``
    passes (``outcome[1] = LOOP_DIVERGED`` else). Inputs are set and outputs read again at the same
    communication point, which FMI 2.0 allows: no FMU state is rolled back.

    An fmi2Discard of fmi2DoStep with fmi2GetBooleanStatus(fmi2Terminated) true ends the run normally
    (``outcome[1] = TERMINATED``) after the point k, the last the FMU completed.

    A log row is never written before the writer drained the one R rows back (``outcome[DRAINED]``), an
    excitation never read before the feeder filled it (``outcome[FILLED]``): else an unpaced loop returns at k
    before anything of k ran (``outcome[1] = WAIT``: called again at k), a paced one stops.

    The stop path (``stop.py``): a cause in ``control[0]`` stops the run at the next communication point.
    Real time (``realtime.py``): with ``control[realtime.PACED]`` set, ``pace`` records each point's timing in
    ``step_times`` and waits for its deadline."""
    p_vr, p_val, p_order = vr_buf.ctypes.data, val_buf.ctypes.data, order_buf.ctypes.data  # once per call
    h_inner, width = h / n_inner, src_values.shape[1]
    for k in range(k_begin, k_end):
        if control[0] != 0:
            outcome[0], outcome[1], outcome[2], outcome[3] = k, STOPPED, control[0], -1
            return
        full = k % every == 0 and k // every - outcome[DRAINED] >= log.shape[0]  # the log ring is full
        if full or k >= outcome[FILLED]:  # ... or the excitations of k are not there yet
            if control[PACED] == 0:
                outcome[0], outcome[1] = k, WAIT
                return
            control[0] = LOG_BEHIND if full else EXCITATIONS_BEHIND
            outcome[0], outcome[1], outcome[2], outcome[3] = k, STOPPED, control[0], -1
            return
        t = t0 + k * h
        for i in range(n_inner):
            dt = i * h_inner
            if i == 0:
                for d in range(delayed.shape[0]):  # delayed sources: read before any input of this point is set
                    j = delayed[d]
                    ok, delay_values[j] = _get_finite(functions, components, ops[j, 1], ops[j, 2], typed[j, 0], vr_buf,
                                                      val_buf, int_buf, outcome, k)
                    if not ok:
                        return
            for seg in range(segments.shape[0]):  # a segment: ops run once, or an algebraic loop iterated
                first, last, iterate = segments[seg, 0], segments[seg, 1], segments[seg, 2]
                passes = int(loop_limits[0]) if iterate == 1 else 1
                for it in range(passes):
                    change = 0.0
                    for j in range(first, last):
                        kind, src, src_vr, dst, dst_vr, coupling, order, inner = ops[j, 0], ops[j, 1], ops[j, 2], \
                            ops[j, 3], ops[j, 4], ops[j, 5], ops[j, 6], ops[j, 7]
                        if i > 0 and inner == 0:
                            continue
                        source = kind if kind != GENERAL else typed[j, 2]
                        between = refresh[j] > 1 and k % refresh[j] != 0  # between the points of a slower FMU
                        if between and period[dst] > 1:
                            continue
                        if (i > 0 and inner == 1) or between:
                            since = dt if i > 0 else (k % refresh[j]) * h
                            value = poly[j, 0] + since * (poly[j, 1] + 0.5 * since * poly[j, 2])
                            d1, d2, orders = poly[j, 1] + since * poly[j, 2], poly[j, 2], int(poly[j, 3])
                        else:
                            if kind == EXCITATION:
                                value = src_values[src, k % width]
                            elif kind == FMU_OUTPUT:
                                vr_buf[0] = src_vr
                                status = call_set(functions[src, GET_REAL], components[src], p_vr, 1, p_val)
                                if status >= 2:
                                    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, src, src_vr
                                    return
                                value = val_buf[0]
                            elif source == EXCITATION:
                                value = src_values[src, k % width]
                            elif typed[j, 3] == 1:
                                value = delay_values[j]
                            else:
                                ok, value = _get_finite(functions, components, src, src_vr, typed[j, 0], vr_buf,
                                                        val_buf, int_buf, outcome, k)
                                if not ok:
                                    return
                            if not np.isfinite(value):
                                outcome[0], outcome[1], outcome[2], outcome[3] = k, NOT_FINITE, src, src_vr
                                return
                            if kind == GENERAL:
                                value = value * gains[j, 0] + gains[j, 1]
                            d1, d2, orders = 0.0, 0.0, 0
                            if coupling == EXTRAPOLATE and (k > 0 or i > 0):
                                d1, orders = (value - previous[j]) / (h_inner if inner == 2 else h * refresh[j]), 1
                            elif coupling == EXACT and source == EXCITATION:
                                d1, orders = src_slopes[src, k % width], 1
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
                            if kind == GENERAL and orders > 0:
                                d1, d2 = d1 * gains[j, 0], d2 * gains[j, 0]
                            previous[j] = value
                            poly[j, 0], poly[j, 1], poly[j, 2], poly[j, 3] = value, d1, d2, orders
                        if kind == GENERAL and typed[j, 1] != REAL:
                            status = _set(functions, components, dst, dst_vr, typed[j, 1], value, vr_buf, val_buf,
                                          int_buf)
                        else:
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
                        if iterate == 1:
                            change = max(change, abs(value - loop_prev[j]))
                            loop_prev[j] = value
                    if iterate == 0 or (it > 0 and change <= loop_limits[1]):
                        break
                    if it == passes - 1:
                        outcome[0], outcome[1], outcome[2], outcome[3] = k, LOOP_DIVERGED, seg, -1
                        return
            if i == 0:
                for m in range(interlocks.shape[0]):
                    value = 0.0
                    for side in range(2):
                        f, vr = interlocks[m, 2 * side], interlocks[m, 2 * side + 1]
                        if vr < 0:
                            continue
                        ok, read = _get_finite(functions, components, f, vr, interlocks[m, 5 + side], vr_buf,
                                               val_buf, int_buf, outcome, k)
                        if not ok:
                            return
                        value = value + read if side == 0 else value - read
                    trips[m, 3] = trips[m, 3] + 1 if abs(value) >= limits[m, 0] else 0  # points in a row
                    if trips[m, 3] >= limits[m, 1]:
                        if trips[m, 0] == 0:
                            trips[m, 1], trips[m, 2] = k, value
                        trips[m, 0] += 1
                        if interlocks[m, 4] == ABORT:
                            outcome[0], outcome[1], outcome[2], outcome[3] = k, INTERLOCK, m, -1
                            return
                if k % every == 0:
                    row = (k // every) % log.shape[0]
                    for j in range(log_vars.shape[0]):
                        f, vr = log_vars[j, 0], log_vars[j, 1]
                        if f < 0:
                            log[row, j] = src_values[vr, k % width]
                            continue
                        ok, log[row, j] = _get_finite(functions, components, f, vr, log_vars[j, 2], vr_buf, val_buf,
                                                      int_buf, outcome, k)
                        if not ok:
                            return
                if k == n_points - 1:
                    outcome[0] = k + 1
                    return
                for f in range(components.shape[0]):
                    if fast[f] == 0 and period[f] == 1:
                        status = call_step(functions[f, DO_STEP], components[f], t, h, 1)
                        if status != 0 and _step_ended(status, functions, components, f, warnings, outcome, k,
                                                       int_buf, k):
                            return
                    elif fast[f] == 0 and (k + 1) % period[f] == 0:
                        status = call_step(functions[f, DO_STEP], components[f], t0 + (k + 1 - period[f]) * h,
                                           period[f] * h, 1)
                        if status != 0 and _step_ended(status, functions, components, f, warnings, outcome, k,
                                                       int_buf, k + 1 - period[f]):
                            return
            if n_inner > 1:
                for f in range(components.shape[0]):
                    if fast[f] == 1:
                        status = call_step(functions[f, DO_STEP], components[f], t + dt, h_inner, 1)
                        if status != 0 and _step_ended(status, functions, components, f, warnings, outcome, k,
                                                       int_buf, k):
                            return
        if control[PACED] != 0:
            pace(k, control, step_times)
        outcome[0] = k + 1


# the arguments of ``_loop`` after (k_begin, k_end, n_points, t0, h), by name (``master.loop_arrays``)
LoopArgs = collections.namedtuple("LoopArgs", _loop.__code__.co_varnames[5:_loop.__code__.co_argcount])


def _step_ended(status, functions, components, f, warnings, outcome, k, int_buf, k_start):
    """After an fmi2DoStep that did not return fmi2OK: count a warning (False: go on), or record why the run
    ends (True): fmi2Terminated after a Discard (the run ends at k_start, where the step that asked began: an
    FMU slower than h stepped from there), else the FMU's failure."""
    if status == FMI_WARNING:
        warnings[f] += 1
        return False
    if status == FMI_DISCARD:
        int_buf[0] = 0
        if call_status(functions[f, GET_BOOLEAN_STATUS], components[f], FMI_TERMINATED,
                       int_buf.ctypes.data) < 2 and int_buf[0] != 0:
            outcome[0], outcome[1], outcome[2], outcome[3] = k_start + 1, TERMINATED, f, -1
            return True
    outcome[0], outcome[1], outcome[2], outcome[3] = k, FMI_ERROR, f, -1
    return True


# the python driver: ctypes callers (``_ctypes_callers.py``); the numba driver: the same loop, compiled, with
# intrinsics that call an address (``_intrinsics.py``)
_numba_loop = None


def _compile_numba():
    global _numba_loop
    if _numba_loop is None:
        import sys

        from . import _intrinsics, _rt_intrinsics, realtime
        from ._compiled import compile_cached
        namespace = dict(globals(), call_set=_intrinsics.call_set, call_der=_intrinsics.call_der,
                         call_step=_intrinsics.call_step, call_status=_intrinsics.call_status,
                         pace=realtime.compiled_pace())
        here = (sys.modules[__name__], _intrinsics)
        # the same code objects, with globals in which the callers are intrinsics (helpers first: the loop
        # calls them through the same globals)
        for helper in (_get, _get_finite, _set, _step_ended):
            namespace[helper.__name__] = compile_cached(helper, namespace, here)
        # nogil: a writer thread drains the log while a paced in-process loop runs (one call for the whole run)
        _numba_loop = compile_cached(_loop, namespace, (*here, realtime, _rt_intrinsics), nogil=True)
    return _numba_loop


def run_numba(*args):
    _compile_numba()(*args)


DRIVERS = {"numba": run_numba, "python": _loop}
