/* MR damper force-velocity model (the seed paper's Eq. 67-69). Parameters in kN and m/s; returns N.
 *   F = k_d (A_n atan(n0 v) + C_n v),  A_n = q1 + (q2 |V|^e1 + q3 |V|^e2)^(1/3),  C_n = r1 + (r2 |V|^e1 + r3 |V|^e2)^(1/3)
 * The published formula lost an exponent; e1 = e2 = 1 by default, and every reading agrees at V = 1 V. */
#ifndef MR_DAMPER_H
#define MR_DAMPER_H
#include <math.h>

static inline double mr_damper_force(double velocity, double k_d, double q1, double q2, double q3, double r1,
                                     double r2, double r3, double n0, double voltage, double e1, double e2) {
    double av = fabs(voltage);
    double A_n = q1 + cbrt(q2 * pow(av, e1) + q3 * pow(av, e2));
    double C_n = r1 + cbrt(r2 * pow(av, e1) + r3 * pow(av, e2));
    return 1000.0 * k_d * (A_n * atan(n0 * velocity) + C_n * velocity);
}

/* The damper parameters are named alike in every model that has one. */
#define MR_DAMPER_FORCE(c, velocity) \
    mr_damper_force(velocity, R(k_d), R(q1), R(q2), R(q3), R(r1), R(r2), R(r3), R(n0), R(voltage), \
                    R(voltage_exponent1), R(voltage_exponent2))
#endif
