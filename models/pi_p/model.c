/* The benchmark's sample controller V-PI (the benchmark's PI-P, behind A/D and D/A), discrete at the communication step.
 * x_d -> A/D -> G_T(z) -> D/A -> y_p;   (y_p - x_m) -> A/D -> C(z) -> D/A -> y_gc
 * G_T(s) = (n1 s + n0)/(s + p), C(s) = Kp + Ki/s, both by Tustin at sample_time (no prewarping).
 * A/D: saturate to +-range, then quantise; D/A: quantise, then saturate; quantise(u) = q round(u/q).
 * Inputs are sampled at the communication point t_k (the values set, never extrapolated); the outputs at t_k
 * follow from them (direct feedthrough, as Simulink's discrete blocks); the states advance once per step. */
#include <math.h>

#include "runtime.h"

const size_t model_state_size = 0;

typedef struct { double b0, b1, a1, c0, c1; } Tustin; /* G_T(z) = (b0 + b1/z)/(1 + a1/z), C(z) = (c0 + c1/z)/(1 - 1/z) */

void model_init(Instance *c) { (void)c; }

static Tustin coefficients(const Instance *c) {
    double k = 2.0 / R(sample_time), n1 = R(lead_numerator_1), n0 = R(lead_numerator_2), p = R(lead_pole);
    double h = 0.5 * R(Ki) * R(sample_time);
    return (Tustin){(k * n1 + n0) / (k + p), (n0 - k * n1) / (k + p), (p - k) / (k + p), R(Kp) + h, h - R(Kp)};
}

static double quantise(const Instance *c, double u) { return R(quantum) > 0 ? R(quantum) * round(u / R(quantum)) : u; }
static double saturate(const Instance *c, double u) { return fmin(fmax(u, -R(converter_range)), R(converter_range)); }
static double a_to_d(const Instance *c, double u) { return BOOL(converters) ? quantise(c, saturate(c, u)) : u; }
static double d_to_a(const Instance *c, double u) { return BOOL(converters) ? saturate(c, quantise(c, u)) : u; }

static void sample(Instance *c, const Tustin *z) {
    R(lead_raw) = z->b0 * a_to_d(c, R(x_d)) + R(lead_state);
    R(y_p) = d_to_a(c, R(lead_raw));
    R(error) = a_to_d(c, R(y_p) - R(x_m));
    R(pi_raw) = z->c0 * R(error) + R(pi_state);
    R(y_gc) = d_to_a(c, R(pi_raw));
}

void model_outputs(Instance *c) {
    Tustin z = coefficients(c);
    sample(c, &z);
}

void model_derivatives(Instance *c) { (void)c; }

void model_event(Instance *c, bool end_of_step) {
    if (!end_of_step) return;
    double step = c->s.time - c->s.step_start;
    if (fabs(step - R(sample_time)) > 1e-9 * R(sample_time)) {
        rt_fail(c, "pi_p samples once per communication step: the step %.9g s is not its sample_time %.9g s", step,
                R(sample_time));
        return;
    }
    Tustin z = coefficients(c);
    sample(c, &z); /* the values at t_k, from the inputs sampled at t_k */
    R(lead_state) = z.b1 * a_to_d(c, R(x_d)) - z.a1 * R(lead_raw);
    R(pi_state) = z.c1 * R(error) + R(pi_raw);
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
