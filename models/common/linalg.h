/* Small dense linear algebra for the structural models (row-major 3x3). */
#ifndef LINALG_H
#define LINALG_H
#include <math.h>

static inline void inverse3(const double *m, double *inv) {
    double c00 = m[4] * m[8] - m[5] * m[7], c01 = m[5] * m[6] - m[3] * m[8], c02 = m[3] * m[7] - m[4] * m[6];
    double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    inv[0] = c00 / det, inv[3] = c01 / det, inv[6] = c02 / det;
    inv[1] = (m[2] * m[7] - m[1] * m[8]) / det, inv[4] = (m[0] * m[8] - m[2] * m[6]) / det;
    inv[7] = (m[1] * m[6] - m[0] * m[7]) / det;
    inv[2] = (m[1] * m[5] - m[2] * m[4]) / det, inv[5] = (m[2] * m[3] - m[0] * m[5]) / det;
    inv[8] = (m[0] * m[4] - m[1] * m[3]) / det;
}

/* Largest eigenvalue of a symmetric 3x3 matrix (the 2-norm when it is positive semi-definite), by the
 * trigonometric solution of the characteristic cubic (Smith 1961). */
static inline double sym3_largest_eigenvalue(const double *m) {
    double p1 = m[1] * m[1] + m[2] * m[2] + m[5] * m[5], q = (m[0] + m[4] + m[8]) / 3.0;
    if (p1 == 0.0) return fmax(m[0], fmax(m[4], m[8]));
    double a = m[0] - q, d = m[4] - q, f = m[8] - q;
    double p = sqrt((a * a + d * d + f * f + 2.0 * p1) / 6.0);
    /* det((m - q I)/p) / 2 */
    double r = (a * (d * f - m[5] * m[5]) - m[1] * (m[1] * f - m[5] * m[2]) + m[2] * (m[1] * m[5] - d * m[2])) /
               (2.0 * p * p * p);
    double phi = r <= -1.0 ? 1.0471975511965976 /* pi/3 */ : r >= 1.0 ? 0.0 : acos(r) / 3.0;
    return q + 2.0 * p * cos(phi);
}
#endif
