/* The master's per-step loop (orchestrator/drivers.py `_loop`) written in plain C over the same tables:
 * the yardstick for the numba-compiled loop. Compiled and called by master_overhead.py. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

typedef int (*SetReal)(void *, const unsigned *, size_t, double *);
typedef int (*Derivatives)(void *, const unsigned *, size_t, const int *, double *);
typedef int (*DoStep)(void *, double, double, int);
typedef int (*GetInt)(void *, const unsigned *, size_t, int *);
enum { SET_REAL, GET_REAL, DO_STEP, SET_INPUT_DER, GET_OUTPUT_DER, SET_INTEGER, GET_INTEGER, SET_BOOLEAN, GET_BOOLEAN,
       GET_BOOLEAN_STATUS, N_FUNCTIONS };
enum { REAL, INTEGER, BOOLEAN };
enum { HOLD, EXTRAPOLATE, EXACT };
enum { DONE, FMI_ERROR, NOT_FINITE };

#define FN(f, which) ((void *)(intptr_t)functions[(f) * N_FUNCTIONS + (which)])
#define COMP(f) ((void *)(intptr_t)components[f])
#define FAIL(kind_, f, vr) do { outcome[0] = k; outcome[1] = kind_; outcome[2] = f; outcome[3] = vr; return; } while (0)

void loop(int64_t k_begin, int64_t k_end, int64_t n_points, double t0, double h, const int64_t *components,
          int64_t n_fmus, const int64_t *functions, const int64_t *ops, int64_t n_ops, const double *values,
          const double *slopes, const int64_t *log_vars, int64_t n_log, int64_t every, double *log, double *previous,
          int64_t *outcome, int64_t *warnings) {
    unsigned vr;
    double value, der;
    int order;
    for (int64_t k = k_begin; k < k_end; k++) {
        double t = t0 + k * h;
        for (int64_t j = 0; j < n_ops; j++) {
            const int64_t *op = ops + 8 * j; /* (kind, src, src_vr, dst, dst_vr, coupling, order, inner): single-rate */
            int64_t kind = op[0], src = op[1], src_vr = op[2], dst = op[3], dst_vr = op[4], coupling = op[5];
            if (kind == 0) {
                value = values[src * n_points + k];
            } else {
                vr = (unsigned)src_vr;
                if (((SetReal)FN(src, GET_REAL))(COMP(src), &vr, 1, &value) >= 2) FAIL(FMI_ERROR, src, src_vr);
            }
            if (!isfinite(value)) FAIL(NOT_FINITE, src, src_vr);
            vr = (unsigned)dst_vr;
            if (((SetReal)FN(dst, SET_REAL))(COMP(dst), &vr, 1, &value) >= 2) FAIL(FMI_ERROR, dst, dst_vr);
            int slope_known = 0;
            if (coupling == EXTRAPOLATE && k > 0) der = (value - previous[j]) / h, slope_known = 1;
            else if (coupling == EXACT && kind == 0) der = slopes[src * n_points + k], slope_known = 1;
            if (slope_known) {
                order = 1;
                if (((Derivatives)FN(dst, SET_INPUT_DER))(COMP(dst), &vr, 1, &order, &der) >= 2)
                    FAIL(FMI_ERROR, dst, dst_vr);
            } else if (coupling == EXACT) {
                for (order = 1; order <= op[6]; order++) {
                    unsigned svr = (unsigned)src_vr;
                    if (((Derivatives)FN(src, GET_OUTPUT_DER))(COMP(src), &svr, 1, &order, &der) >= 2)
                        FAIL(FMI_ERROR, src, src_vr);
                    if (((Derivatives)FN(dst, SET_INPUT_DER))(COMP(dst), &vr, 1, &order, &der) >= 2)
                        FAIL(FMI_ERROR, dst, dst_vr);
                }
            }
            previous[j] = value;
        }
        if (k % every == 0) {
            for (int64_t j = 0; j < n_log; j++) {
                /* (fmu, vr, type): every type logged as a double, every Real checked finite, as _loop does */
                int64_t f = log_vars[3 * j], type = log_vars[3 * j + 2];
                double *slot = &log[(k / every) * n_log + j];
                vr = (unsigned)log_vars[3 * j + 1];
                if (f < 0) {  /* a logged excitation */
                    *slot = values[vr * n_points + k];
                    continue;
                }
                if (type == REAL) {
                    if (((SetReal)FN(f, GET_REAL))(COMP(f), &vr, 1, slot) >= 2) FAIL(FMI_ERROR, f, vr);
                    if (!isfinite(*slot)) FAIL(NOT_FINITE, f, vr);
                } else {
                    int discrete;
                    if (((GetInt)FN(f, type == INTEGER ? GET_INTEGER : GET_BOOLEAN))(COMP(f), &vr, 1, &discrete) >= 2)
                        FAIL(FMI_ERROR, f, vr);
                    *slot = type == INTEGER ? (double)discrete : (double)(discrete != 0);
                }
            }
        }
        if (k == n_points - 1) {
            outcome[0] = k + 1;
            return;
        }
        for (int64_t f = 0; f < n_fmus; f++) {
            int status = ((DoStep)FN(f, DO_STEP))(COMP(f), t, h, 1);
            if (status == 1) warnings[f]++; /* fmi2Warning: counted, not fatal */
            else if (status >= 2) FAIL(FMI_ERROR, f, -1);
        }
        outcome[0] = k + 1;
    }
}

/* FMI functions that do nothing (getters write zeros): the loops over the same tables calling these instead of
 * the FMUs' cost the master's own work only. Stepping the real FMUs with nothing exchanged instead would run
 * them open loop on other trajectories (the adaptive controller's estimator then decays into subnormal numbers,
 * whose arithmetic is many times slower): not the FMUs' work of the coupled run. */
int noop_set(void *c, const unsigned *vr, size_t n, const void *v) { (void)c, (void)vr, (void)n, (void)v; return 0; }
int noop_get_real(void *c, const unsigned *vr, size_t n, double *v) {
    (void)c, (void)vr;
    for (size_t i = 0; i < n; i++) v[i] = 0.0;
    return 0;
}
int noop_get_int(void *c, const unsigned *vr, size_t n, int *v) {
    (void)c, (void)vr;
    for (size_t i = 0; i < n; i++) v[i] = 0;
    return 0;
}
int noop_set_der(void *c, const unsigned *vr, size_t n, const int *order, const double *v) {
    (void)c, (void)vr, (void)n, (void)order, (void)v;
    return 0;
}
int noop_get_der(void *c, const unsigned *vr, size_t n, const int *order, double *v) {
    (void)order;
    return noop_get_real(c, vr, n, v);
}
int noop_step(void *c, double t, double h, int no_set_prior) {
    (void)c, (void)t, (void)h, (void)no_set_prior;
    return 0;
}
int noop_status(void *c, int kind, int *v) { (void)c, (void)kind, *v = 0; return 0; }
