/* Numerical substructure: MN q'' + CN q' + KN q = -M iota a_g - e1 F_fb  (the benchmark's).
 * MN = M - m_e e1e1', KN = K - k_e e1e1', CN = C - c_e e1e1'. F_fb is F_m delayed by one communication
 * step (unit delay, initial output 0), so the outputs have no direct feedthrough from F_m. */
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "runtime.h"

typedef struct {
    double A21[9], A22[9]; /* -MN^-1 KN, -MN^-1 CN */
    double B_ag[3];        /* -MN^-1 M iota */
    double B_F[3];         /* -MN^-1 e1 */
} Derived;
const size_t model_state_size = sizeof(Derived);

void model_init(Instance *c) {
    Derived *d = MODEL(Derived);
    R(c_e) = 2.0 * R(zeta_e) * sqrt(R(k_e) * R(m_e));
    double MN[9], KN[9], CN[9], Minv[9];
    memcpy(MN, &R(M), sizeof MN), memcpy(KN, &R(K), sizeof KN), memcpy(CN, &R(C), sizeof CN);
    MN[0] -= R(m_e), KN[0] -= R(k_e), CN[0] -= R(c_e);
    inverse3(MN, Minv);
    const double *M = &R(M);
    for (int i = 0; i < 3; i++) {
        d->B_ag[i] = 0.0;
        for (int j = 0; j < 3; j++) {
            double sk = 0.0, sc = 0.0;
            for (int k = 0; k < 3; k++) sk += Minv[3 * i + k] * KN[3 * k + j], sc += Minv[3 * i + k] * CN[3 * k + j];
            d->A21[3 * i + j] = -sk, d->A22[3 * i + j] = -sc;
            for (int k = 0; k < 3; k++) d->B_ag[i] -= Minv[3 * i + k] * M[3 * k + j];
        }
        d->B_F[i] = -Minv[3 * i];
    }
}

/* z'' for the state derivative zd = [v; a]: the rows of [A_ns B_ns] applied to [zd; w'] */
static void accel_rate(const Derived *d, const double *x, const double *v, double ag, double F, double *out) {
    for (int i = 0; i < 3; i++) {
        out[i] = d->B_ag[i] * ag + d->B_F[i] * F;
        for (int j = 0; j < 3; j++) out[i] += d->A21[3 * i + j] * x[j] + d->A22[3 * i + j] * v[j];
    }
}

void model_derivatives(Instance *c) { accel_rate(MODEL(Derived), &R(x), &R(v), IN(a_g), R(F_fb), &R(a)); }

void model_outputs(Instance *c) {
    model_derivatives(c);
    R(x_d) = R(x_1), R(v_d) = R(v_1), R(a_d) = R(a_1);
}

void model_event(Instance *c, bool end_of_step) {
    if (end_of_step) R(F_fb) = R(F_m); /* the value set at the start of the step: F_m(t_k) */
}

/* Exact output derivatives along the chain x -> v -> a -> jerk -> snap of the state equations. */
bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    const Derived *d = MODEL(Derived);
    if (vr == VR_x_d) vr = VR_x;
    else if (vr == VR_v_d) vr = VR_v;
    else if (vr == VR_a_d) vr = VR_a;
    int level, floor;
    if (vr >= VR_x && vr < VR_x + 3) level = 0, floor = vr - VR_x;
    else if (vr >= VR_v && vr < VR_v + 3) level = 1, floor = vr - VR_v;
    else if (vr >= VR_a && vr < VR_a + 3) level = 2, floor = vr - VR_a;
    else return false;
    int target = level + order; /* 1: velocity, 2: acceleration, 3: jerk, 4: snap */
    if (target == 1) {
        *value = (&R(v))[floor];
    } else if (target == 2) {
        *value = (&R(a))[floor];
    } else {
        /* F_fb is constant over the step, so the input rate is [a_g'; 0] */
        double jerk[3], snap[3];
        accel_rate(d, &R(v), &R(a), rt_input_derivative(c, VR_a_g, 1), 0.0, jerk);
        if (target == 3) {
            *value = jerk[floor];
        } else {
            accel_rate(d, &R(a), jerk, rt_input_derivative(c, VR_a_g, 2), 0.0, snap);
            *value = snap[floor];
        }
    }
    return true;
}
