/* Small dense linear algebra for the structural models (row-major 3x3). */
#ifndef LINALG_H
#define LINALG_H

static inline void inverse3(const double *m, double *inv) {
    double c00 = m[4] * m[8] - m[5] * m[7], c01 = m[5] * m[6] - m[3] * m[8], c02 = m[3] * m[7] - m[4] * m[6];
    double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    inv[0] = c00 / det, inv[3] = c01 / det, inv[6] = c02 / det;
    inv[1] = (m[2] * m[7] - m[1] * m[8]) / det, inv[4] = (m[0] * m[8] - m[2] * m[6]) / det;
    inv[7] = (m[1] * m[6] - m[0] * m[7]) / det;
    inv[2] = (m[1] * m[5] - m[2] * m[4]) / det, inv[5] = (m[2] * m[3] - m[0] * m[5]) / det;
    inv[8] = (m[0] * m[4] - m[1] * m[3]) / det;
}
#endif
