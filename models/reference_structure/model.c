/* Reference structure: M q'' + C q' + K q + e1 (F_MR(q1') - (1 - f)(k_e q1 + c_e q1')) = -M iota a_g,
 * where f = damage_factor once damaged (else 1) and F_MR = 0 without damper or once damaged. */
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "mr_damper.h"
#include "runtime.h"

typedef struct {
    double Minv[9];
} Derived;
const size_t model_state_size = sizeof(Derived);

void model_init(Instance *c) {
    inverse3(&R(M), MODEL(Derived)->Minv);
    R(c_e) = 2.0 * R(zeta_e) * sqrt(R(k_e) * R(m_e));
    BOOL(damaged) = BOOL(damage) && c->s.time >= R(t_damage);
}

static double damper_force(Instance *c) { return BOOL(damper) && !BOOL(damaged) ? MR_DAMPER_FORCE(c, R(v_1)) : 0.0; }

void model_derivatives(Instance *c) {
    const double *M = &R(M), *K = &R(K), *C = &R(C), *x = &R(x), *v = &R(v), *Minv = MODEL(Derived)->Minv;
    double ag = IN(a_g), force[3];
    for (int i = 0; i < 3; i++) {
        force[i] = 0.0;
        for (int j = 0; j < 3; j++) force[i] -= M[3 * i + j] * ag + K[3 * i + j] * x[j] + C[3 * i + j] * v[j];
    }
    if (BOOL(damaged)) force[0] += (1.0 - R(damage_factor)) * (R(k_e) * x[0] + R(c_e) * v[0]);
    force[0] -= damper_force(c);
    double *a = &R(a);
    for (int i = 0; i < 3; i++) a[i] = Minv[3 * i] * force[0] + Minv[3 * i + 1] * force[1] + Minv[3 * i + 2] * force[2];
}

void model_outputs(Instance *c) {
    model_derivatives(c);
    R(F_MR) = damper_force(c);
}

void model_event(Instance *c, bool end_of_step) {
    (void)end_of_step;
    if (BOOL(damage) && !BOOL(damaged) && c->s.time >= R(t_damage) - 1e-9) BOOL(damaged) = true;
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
