/* Building blocks shared by the controllers: phase lead, command filter, saturation. */
#ifndef CONTROL_H
#define CONTROL_H
#include <math.h>

/* Phase lead H(s) = (2 tau s + 1)/(tau s + 1) as y = 2 u - w, tau w' = u - w. */
static inline double phase_lead_output(double u, double w) { return 2.0 * u - w; }
static inline double phase_lead_rate(double u, double w, double tau) { return (u - w) / tau; }

/* Command filter y = (d3 s + 1)/(d1 d2 s + d1) u as y = D u + D (1/d3 - 1/d2) w, w' = u - w/d2, D = d3/(d1 d2). */
static inline double command_filter_output(double u, double w, double d1, double d2, double d3) {
    double D = d3 / (d1 * d2);
    return D * u + D * (1.0 / d3 - 1.0 / d2) * w;
}
static inline double command_filter_rate(double u, double w, double d2) { return u - w / d2; }

static inline double sign0(double x) { return (x > 0) - (x < 0); }

/* sat(E/Phi) as the benchmark writes it: sign(E) where |E| >= Phi (sign(0) = 0), else E/Phi. */
static inline double boundary_sat(double E, double Phi) { return fabs(E) >= Phi ? sign0(E) : E / Phi; }

/* Largest singular value of a 2x2 matrix [a b; c d]. */
static inline double norm2_2x2(double a, double b, double c, double d) {
    double s = a * a + b * b + c * c + d * d, det = a * d - b * c;
    return sqrt(0.5 * (s + sqrt(fmax(s * s - 4.0 * det * det, 0.0))));
}
#endif
