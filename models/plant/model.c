/* Servo-hydraulic actuator + specimen + sensors of the benchmark, with the seed paper's MR damper and damage.
 *   e_v = g y_gc - x,  s_v'' = a1b0 e_v - beta1 s_v' - beta2 s_v,  f' = s_v - a2 x' - a3 f,
 *   f_a = clip(f, +-force_limit),  m_e x'' = f_a - c_e x' - k_e x - F_MR(x'),
 *   x_m = x + n_x,  F_m = f_a + n_F  (noise samples drawn every noise_sample_time, held in between).
 * With command_input = 1 the command is y_gc = (d3 s + 1)/(d1 d2 s + d1) u, integrated here. */
#include <math.h>

#include "control.h"
#include "mr_damper.h"
#include "runtime.h"

typedef struct {
    RtRandom gen_x, gen_F;
    uint32_t simulink_x, simulink_F;
    long long noise_index; /* index of the current noise sample */
} Noise;
const size_t model_state_size = sizeof(Noise);

static double draw(Instance *c, RtRandom *g, uint32_t *s) {
    return INT(noise_generator) == 1 ? rt_simulink_normal(s) : rt_random_normal(g);
}

static void draw_noise(Instance *c) {
    Noise *n = MODEL(Noise);
    R(n_x) = sqrt(R(noise_power_x) / R(noise_sample_time)) * draw(c, &n->gen_x, &n->simulink_x);
    R(n_F) = sqrt(R(noise_power_F) / R(noise_sample_time)) * draw(c, &n->gen_F, &n->simulink_F);
}

void model_init(Instance *c) {
    Noise *n = MODEL(Noise);
    R(c_e) = 2.0 * R(zeta_e) * sqrt(R(k_e) * R(m_e));
    rt_random_seed(&n->gen_x, (uint64_t)INT(noise_seed_x));
    rt_random_seed(&n->gen_F, (uint64_t)INT(noise_seed_F));
    n->simulink_x = rt_simulink_seed(INT(noise_seed_x));
    n->simulink_F = rt_simulink_seed(INT(noise_seed_F));
    n->noise_index = 0;
    BOOL(damaged) = BOOL(damage) && c->s.time >= R(t_damage);
    draw_noise(c);
}

static double command(Instance *c) {
    return INT(command_input) == 1 ? command_filter_output(IN(u), R(w_cmd), R(d1), R(d2), R(d3)) : IN(y_gc);
}

static double clip(double f, double limit) { return f > limit ? limit : f < -limit ? -limit : f; }

static double damper_force(Instance *c, double velocity) {
    return BOOL(damper) && !BOOL(damaged) ? MR_DAMPER_FORCE(c, velocity) : 0.0;
}

void model_derivatives(Instance *c) {
    double factor = BOOL(damaged) ? R(damage_factor) : 1.0;
    double f_a = clip(R(f_raw), R(force_limit));
    R(acc) = (f_a - factor * (R(c_e) * R(v) + R(k_e) * R(x)) - damper_force(c, R(v))) / R(m_e);
    R(s_v_acc) = R(a1b0) * (R(command_gain) * command(c) - R(x)) - R(beta1) * R(s_v_rate) - R(beta2) * R(s_v);
    R(f_raw_rate) = R(s_v) - R(a2) * R(v) - R(a3) * R(f_raw);
    R(w_cmd_rate) = INT(command_input) == 1 ? command_filter_rate(IN(u), R(w_cmd), R(d2)) : 0.0;
}

void model_outputs(Instance *c) {
    R(f_a) = clip(R(f_raw), R(force_limit));
    R(F_MR) = damper_force(c, R(v));
    R(x_m) = R(x) + R(n_x);
    R(F_m) = R(f_a) + R(n_F);
    R(y_gc_applied) = command(c);
}

void model_event(Instance *c, bool end_of_step) {
    Noise *n = MODEL(Noise);
    /* noise samples on their own grid k * noise_sample_time, independent of the communication step */
    long long index = (long long)floor(c->s.time / R(noise_sample_time) + 1e-6);
    while (n->noise_index < index) {
        n->noise_index++;
        draw_noise(c);
    }
    if (BOOL(damage) && !BOOL(damaged) && c->s.time >= R(t_damage) - 1e-9) {
        BOOL(damaged) = true;
        rt_log(c, fmi2OK, "logEvents", "specimen damaged at t = %.6f s", c->s.time);
    }
    if (end_of_step && fabs(R(f_raw)) > R(force_limit)) INT(clip_count)++;
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    if (order != 1) return false;
    if (vr == VR_x || vr == VR_x_m) *value = R(v);
    else if (vr == VR_f_a || vr == VR_F_m)
        *value = fabs(R(f_raw)) > R(force_limit) ? 0.0 : R(s_v) - R(a2) * R(v) - R(a3) * R(f_raw);
    else return false;
    return true;
}
