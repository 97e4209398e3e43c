/* Forced Van der Pol oscillator with time-varying coefficients (the seed paper's Eq. 53):
 *   x'' = -alpha_v1(t) x - alpha_v2(t) (x^2 - 1) x' + b_v(t) u,   p(t) = mean + amplitude sin(frequency t + phase)
 * Output derivatives are exact: x' = v, v' = a, and a' by the chain rule with the input's derivative u'. */
#include <math.h>

#include "runtime.h"

const size_t model_state_size = 0;

typedef struct { double value, rate; } Varying;

static Varying varying(double mean, double amplitude, double frequency, double phase, double t) {
    return (Varying){mean + amplitude * sin(frequency * t + phase), amplitude * frequency * cos(frequency * t + phase)};
}
#define ALPHA1(t) varying(R(alpha1_mean), R(alpha1_amplitude), R(alpha1_frequency), R(alpha1_phase), t)
#define ALPHA2(t) varying(R(alpha2_mean), R(alpha2_amplitude), R(alpha2_frequency), R(alpha2_phase), t)
#define B(t) varying(R(b_mean), R(b_amplitude), R(b_frequency), R(b_phase), t)

void model_init(Instance *c) {
    R(x) = R(x0);
    R(v) = R(v0);
}

void model_outputs(Instance *c) {
    double t = c->s.time, x = R(x), v = R(v);
    R(alpha_v1) = ALPHA1(t).value;
    R(alpha_v2) = ALPHA2(t).value;
    R(b_v) = B(t).value;
    R(a) = -R(alpha_v1) * x - R(alpha_v2) * (x * x - 1.0) * v + R(b_v) * IN(u);
}

void model_derivatives(Instance *c) {
    model_outputs(c);
    R(x_rate) = R(v);
    R(v_rate) = R(a);
}

void model_event(Instance *c, bool end_of_step) { (void)c, (void)end_of_step; }

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    if (order != 1) return false;
    double t = c->s.time, x = R(x), v = R(v), a = R(a);
    Varying a1 = ALPHA1(t), a2 = ALPHA2(t), b = B(t);
    if (vr == VR_x) *value = v;
    else if (vr == VR_v) *value = a;
    else if (vr == VR_a)
        *value = -a1.rate * x - a1.value * v - a2.rate * (x * x - 1.0) * v - a2.value * (2.0 * x * v * v + (x * x - 1.0) * a) +
                 b.rate * IN(u) + b.value * rt_input_derivative(c, VR_u, 1);
    else if (vr == VR_alpha_v1) *value = a1.rate;
    else if (vr == VR_alpha_v2) *value = a2.rate;
    else if (vr == VR_b_v) *value = b.rate;
    else return false;
    return true;
}
