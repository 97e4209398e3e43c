/* Second-order BLS + SMC with input-gain uncertainty (the seed paper's general second-order form).
 * Control plant  x'' = -alpha f + b u:  original f = [x, (x^2-1) v], reformed 1 f = [x, v], reformed 2 f = [x]
 * BLS     W = [-f, u], y = a, e = W Psi - y, Psi' = -P W' e, P' = theta P - P W'W P, theta = theta0 (1 - |P|/k0)
 * SMC     e = x - x_d, E = e' + lambda e, h = a_d - lambda e',  b_hat u_eq = alpha_hat f + h
 *         rho1 = b/(b - sgn(b) b_bar), rho2 = b/(b + sgn(b) b_bar),  k0 = rho1 alpha_bar |f| + (rho1 - 1)|b_hat u_eq|
 *         k = lambda1 rho2 Phi,  Phi' = eta - (k - k0)/rho1 (k >= k0) or eta - (k - k0)/rho2 (k < k0)
 *         u = (b_hat u_eq - k sat(E/Phi)) / b_hat
 * The BLS is integrated in information form, S = P^-1 and q = S Psi:  S' = -theta S + W'W,  q' = -theta q + W'y.
 * This is the same ODE (S' = -P^-1 P' P^-1, (S Psi)' = S' Psi + S Psi'), but linear with rate theta instead of
 * stiff with rate |P| |W|^2 (P(0) = 4000 I and u ~ 20 m/s2 give 1.6e6 1/s, far beyond RK4 at tau). */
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
    int n = n_alpha(c) + 1;
    double Psi0[3] = {R(alpha_hat0_1), n == 3 ? R(alpha_hat0_2) : R(b_hat0), n == 3 ? R(b_hat0) : 0.0};
    double *S = &R(S), *q = &R(q);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) S[3 * i + j] = i != j ? 0.0 : i < n ? 1.0 / R(P0) : 1.0; /* unused row: 1 */
        q[i] = i < n ? Psi0[i] / R(P0) : 0.0;
    }
}

/* P = S^-1, Psi = P q, theta from |P| (the estimator's leading n x n block) */
static void estimates(Instance *c) {
    int n = n_alpha(c) + 1;
    double *P = &R(P), *Psi = &R(Psi_hat);
    const double *q = &R(q);
    inverse3(&R(S), P);
    for (int i = 0; i < 3; i++) Psi[i] = P[3 * i] * q[0] + P[3 * i + 1] * q[1] + P[3 * i + 2] * q[2];
    double norm = n == 3 ? sym3_largest_eigenvalue(P) : norm2_2x2(P[0], P[1], P[3], P[4]);
    R(theta) = R(theta0) * fmax(0.0, 1.0 - norm / R(k0));
}

static void control_law(Instance *c) {
    estimates(c);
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
}

void model_outputs(Instance *c) { control_law(c); }

void model_derivatives(Instance *c) {
    control_law(c);
    int n = n_alpha(c) + 1;
    const double *S = &R(S), *q = &R(q);
    double *S_rate = &R(S_rate), *q_rate = &R(q_rate);
    double f[2], W[3] = {0.0, 0.0, 0.0};
    regressor_functions(c, f);
    for (int i = 0; i < n - 1; i++) W[i] = -f[i];
    W[n - 1] = R(u);
    for (int i = 0; i < 3; i++) {
        q_rate[i] = i < n ? -R(theta) * q[i] + W[i] * IN(a) : 0.0;
        for (int j = 0; j < 3; j++) S_rate[3 * i + j] = i < n && j < n ? -R(theta) * S[3 * i + j] + W[i] * W[j] : 0.0;
    }
}

void model_event(Instance *c, bool end_of_step) {
    (void)end_of_step;
    estimates(c);
    double b0 = R(b_hat0), b = (&R(Psi_hat))[n_alpha(c)];
    if (!(b * b0 > 0)) {
        rt_fail(c, "the input-gain estimate b_hat = %g has lost the sign of b_hat0 = %g (the method needs a known sign)",
                b, b0);
        return;
    }
    double *S = &R(S); /* keep the information matrix symmetric against rounding */
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++) S[3 * i + j] = S[3 * j + i] = 0.5 * (S[3 * i + j] + S[3 * j + i]);
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
