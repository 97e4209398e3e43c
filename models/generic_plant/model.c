/* Generic plant: a second-order actuator loop behind a pure delay, a linear specimen, noisy sensors.
 *   y_d(t) = y_gc(t - delay)                  (ring buffer of the command, linear interpolation)
 *   x'' = w^2 (y_d - x) - 2 zeta w x',  w = 2 pi frequency
 *   f_a = m_e x'' + c_e x' + k_e x,  x_m = x + n_x,  F_m = f_a + n_F
 * The buffer holds the command sampled at the end of every integration sub-step, the sample at a communication
 * point being the input set there; a delay shorter than the newest sample's age holds the newest sample (a D/A),
 * so no output depends directly on the current input. */
#include <math.h>

#include "runtime.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define DELAY_SAMPLES 8192 /* the longest delay is DELAY_SAMPLES - 2 integration sub-steps */

typedef struct {
    RtRandom gen_x, gen_F;
    long long noise_index;
    double time[DELAY_SAMPLES], value[DELAY_SAMPLES];
    long long count; /* samples pushed so far; the newest is at (count - 1) % DELAY_SAMPLES */
} State;
const size_t model_state_size = sizeof(State);

static void draw_noise(Instance *c) {
    State *s = MODEL(State);
    R(n_x) = sqrt(R(noise_power_x) / R(noise_sample_time)) * rt_random_normal(&s->gen_x);
    R(n_F) = sqrt(R(noise_power_F) / R(noise_sample_time)) * rt_random_normal(&s->gen_F);
}

static void push_command(Instance *c) {
    State *s = MODEL(State);
    long long k = s->count++ % DELAY_SAMPLES;
    s->time[k] = c->s.time;
    s->value[k] = IN(y_gc);
}

static double delayed_command(Instance *c) {
    State *s = MODEL(State);
    double t = c->s.time - R(delay);
    long long newest = s->count - 1, oldest = s->count > DELAY_SAMPLES ? s->count - DELAY_SAMPLES : 0;
    long long k = newest;
    while (k > oldest && s->time[k % DELAY_SAMPLES] > t) k--;
    double t0 = s->time[k % DELAY_SAMPLES], y0 = s->value[k % DELAY_SAMPLES];
    if (t < t0) {
        if (k > 0) rt_fail(c, "delay %g s is longer than the command buffer (%d sub-steps)", R(delay), DELAY_SAMPLES - 2);
        return y0; /* before the first sample: the initial command */
    }
    if (k == newest) return y0;
    double t1 = s->time[(k + 1) % DELAY_SAMPLES], y1 = s->value[(k + 1) % DELAY_SAMPLES];
    return y0 + (y1 - y0) * (t - t0) / (t1 - t0);
}

static double acceleration(Instance *c) {
    double w = 2.0 * M_PI * R(frequency);
    return w * w * (R(y_gc_applied) - R(x)) - 2.0 * R(damping) * w * R(v);
}

void model_init(Instance *c) {
    State *s = MODEL(State);
    rt_random_seed(&s->gen_x, (uint64_t)INT(noise_seed_x));
    rt_random_seed(&s->gen_F, (uint64_t)INT(noise_seed_F));
    s->noise_index = 0;
    s->count = 0;
    push_command(c);
    draw_noise(c);
}

void model_derivatives(Instance *c) {
    State *s = MODEL(State);
    if (c->s.time == c->s.step_start && s->count > 0)  /* first stage of a step: the input just set */
        s->value[(s->count - 1) % DELAY_SAMPLES] = IN(y_gc);
    R(y_gc_applied) = delayed_command(c);
    R(acc) = acceleration(c);
}

void model_outputs(Instance *c) {
    model_derivatives(c);
    R(f_a) = R(m_e) * R(acc) + R(c_e) * R(v) + R(k_e) * R(x);
    R(x_m) = R(x) + R(n_x);
    R(F_m) = R(f_a) + R(n_F);
}

void model_event(Instance *c, bool end_of_step) {
    (void)end_of_step;
    State *s = MODEL(State);
    push_command(c);
    long long index = (long long)floor(c->s.time / R(noise_sample_time) + 1e-6);
    while (s->noise_index < index) {
        s->noise_index++;
        draw_noise(c);
    }
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    if (order != 1) return false;
    if (vr == VR_x || vr == VR_x_m) *value = R(v);
    else if (vr == VR_v) *value = R(acc);
    else return false;
    return true;
}
