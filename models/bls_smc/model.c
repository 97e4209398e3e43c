/* Second-order BLS + SMC with input-gain uncertainty (seed-method.md §2-§4).
 * Control plant  x'' = -alpha f + b u:  original f = [x, (x^2-1) v], reformed 1 f = [x, v], reformed 2 f = [x]
 * BLS     W = [-f, u], y = a, e = W Psi - y, Psi' = -P W' e, P' = theta P - P W'W P, theta = theta0 (1 - |P|/k0)
 * SMC     e = x - x_d, E = e' + lambda e, h = a_d - lambda e',  b_hat u_eq = alpha_hat f + h
 *         rho1 = b/(b - sgn(b) b_bar), rho2 = b/(b + sgn(b) b_bar),  k0 = rho1 alpha_bar |f| + (rho1 - 1)|b_hat u_eq|
 *         k = lambda1 rho2 Phi,  Phi' = eta - (k - k0)/rho1 (k >= k0) or eta - (k - k0)/rho2 (k < k0)
 *         u = (b_hat u_eq - k sat(E/Phi)) / b_hat */
#include <math.h>

#include "control.h"
#include "linalg.h"
#include "runtime.h"

const size_t model_state_size = 0;

/* number of alpha parameters of the control plant; the input gain follows them in Psi */
static int n_alpha(const Instance *c) { return INT(control_plant) == 2 ? 1 : 2; }

static void regressor_functions(const Instance *c, double *f) {
    double x = IN(x), v = IN(v);
    f[0] = x;
    f[1] = INT(control_plant) == 0 ? (x * x - 1.0) * v : INT(control_plant) == 1 ? v : 0.0;
}

void model_init(Instance *c) {
    int m = n_alpha(c);
    double *Psi = &R(Psi_hat), *P = &R(P);
    Psi[0] = R(alpha_hat0_1), Psi[1] = m == 2 ? R(alpha_hat0_2) : R(b_hat0), Psi[2] = m == 2 ? R(b_hat0) : 0.0;
    for (int i = 0; i < 9; i++) P[i] = (i % 4 == 0 && i / 4 <= m) ? R(P0) : 0.0;
}

static void control_law(Instance *c) {
    int m = n_alpha(c);
    const double *Psi = &R(Psi_hat);
    double f[2];
    regressor_functions(c, f);
    double b_hat = Psi[m];
    R(alpha_hat1) = Psi[0], R(alpha_hat2) = m == 2 ? Psi[1] : 0.0, R(b_hat) = b_hat;

    double e0 = IN(x) - IN(x_d), e1 = IN(v) - IN(v_d);
    R(E) = e1 + R(lambda) * e0;
    double h = IN(a_d) - R(lambda) * e1;
    double bu_eq = h, bound = 0.0;
    for (int i = 0; i < m; i++) {
        double alpha_bar = BOOL(online_bounds) ? R(bound_factor) * fabs(Psi[i]) : (&R(alpha_bar_1))[i];
        bu_eq += Psi[i] * f[i];
        bound += alpha_bar * fabs(f[i]);
    }
    double b_bar = BOOL(online_bounds) ? R(bound_factor) * fabs(b_hat) : R(b_bar);
    double rho1 = b_hat / (b_hat - sign0(b_hat) * b_bar), rho2 = b_hat / (b_hat + sign0(b_hat) * b_bar);
    double k0 = rho1 * bound + (BOOL(printed_k0) ? 1.0 - rho2 : rho1 - 1.0) * fabs(bu_eq);
    R(k) = R(lambda1) * rho2 * R(Phi);
    R(Phi_rate) = R(eta) - (R(k) - k0) / (R(k) >= k0 ? rho1 : rho2);
    R(u) = (bu_eq - R(k) * boundary_sat(R(E), R(Phi))) / b_hat;

    const double *P = &R(P);
    double norm = m == 2 ? sym3_largest_eigenvalue(P) : norm2_2x2(P[0], P[1], P[3], P[4]);
    R(theta) = R(theta0) * fmax(0.0, 1.0 - norm / R(k0));
}

void model_outputs(Instance *c) { control_law(c); }

void model_derivatives(Instance *c) {
    control_law(c);
    int n = n_alpha(c) + 1;
    const double *Psi = &R(Psi_hat), *P = &R(P);
    double *Psi_rate = &R(Psi_hat_rate), *P_rate = &R(P_rate);
    double f[2], W[3] = {0.0, 0.0, 0.0};
    regressor_functions(c, f);
    for (int i = 0; i < n - 1; i++) W[i] = -f[i];
    W[n - 1] = R(u);
    double e = -IN(a), PW[3] = {0.0, 0.0, 0.0}; /* P W' (= (W P)' as P is symmetric) */
    for (int i = 0; i < n; i++) {
        e += W[i] * Psi[i];
        for (int j = 0; j < n; j++) PW[i] += P[3 * i + j] * W[j];
    }
    for (int i = 0; i < 3; i++) {
        Psi_rate[i] = i < n ? -PW[i] * e : 0.0;
        for (int j = 0; j < 3; j++) P_rate[3 * i + j] = i < n && j < n ? R(theta) * P[3 * i + j] - PW[i] * PW[j] : 0.0;
    }
}

void model_event(Instance *c, bool end_of_step) {
    (void)end_of_step;
    double *P = &R(P); /* keep the gain symmetric against rounding (seed-method.md §2) */
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++) P[3 * i + j] = P[3 * j + i] = 0.5 * (P[3 * i + j] + P[3 * j + i]);
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
