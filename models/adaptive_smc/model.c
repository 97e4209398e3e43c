/* Adaptive + robust controller of the seed paper, as applied to the benchmark.
 * BLS:    y = s (x_m - F u),  W = -s [F x_m, sF x_m],  F = 1/(s^2 + z2 s + z1),  s = z1 or 1,
 *         e = W Psi - y,  Psi' = -P W' e,  P' = theta P - P W'W P,  theta = theta0 (1 - |P|_2 / k0),
 *         alpha_hat = Psi + [z1, z2].
 * Kalman: [x, v]' = A(t) [x, v] + [0, u] + L (x_m - x),  L = P_k [1 0]' / R_k,
 *         P_k' = A P_k + P_k A' + Q - P_k C'C P_k / R_k,  A(t) = [0 1; -alpha_hat1 -alpha_hat2].
 * SMC:    E = (v - v_dc) + lambda (x - x_dc),  u = alpha_hat' [x, v] + a_dc - lambda (v - v_dc) - k sat(E/Phi),
 *         k = lambda1 Phi,  Phi' = alpha_bar' |[x, v]| + eta - k.
 * y_gc = (d3 s + 1)/(d1 d2 s + d1) u. */
#include <math.h>

#include "control.h"
#include "runtime.h"

const size_t model_state_size = 0;

void model_init(Instance *c) {
    double *P = &R(P), *P_k = &R(P_k);
    R(Psi_hat_1) = R(alpha_hat0_1) - R(z1);
    R(Psi_hat_2) = R(alpha_hat0_2) - R(z2);
    P[0] = P[3] = R(P0), P[1] = P[2] = 0.0;
    P_k[0] = P_k[3] = R(P_k0), P_k[1] = P_k[2] = 0.0;
}

/* the control law from the states and the inputs at the current time */
static void control_law(Instance *c) {
    R(x_dc) = phase_lead_output(IN(x_d), R(w_lead_1));
    R(v_dc) = phase_lead_output(IN(v_d), R(w_lead_2));
    R(a_dc) = phase_lead_output(IN(a_d), R(w_lead_3));
    R(alpha_hat1) = R(Psi_hat_1) + R(z1);
    R(alpha_hat2) = R(Psi_hat_2) + R(z2);
    double x = R(x_hat), v = R(v_hat), e1 = v - R(v_dc);
    R(E) = e1 + R(lambda) * (x - R(x_dc));
    double u_nominal = R(alpha_hat1) * x + R(alpha_hat2) * v + R(a_dc) - R(lambda) * e1;
    double k0 = R(alpha_bar_1) * fabs(x) + R(alpha_bar_2) * fabs(v);
    if (BOOL(boundary_layer)) {
        R(k) = R(lambda1) * R(Phi);
        R(Phi_rate) = R(eta) + k0 - R(k);
        R(u) = u_nominal - R(k) * boundary_sat(R(E), R(Phi));
    } else {
        R(k) = k0 + R(eta);
        R(Phi_rate) = 0.0;
        R(u) = u_nominal - R(k) * sign0(R(E));
    }
    R(y_gc) = command_filter_output(R(u), R(w_cmd), R(d1), R(d2), R(d3));
    /* |P| <= k0 holds exactly; rounding can exceed it by an ulp, which must not turn forgetting negative */
    R(theta) = R(theta0) * fmax(0.0, 1.0 - norm2_2x2(R(P_1_1), R(P_1_2), R(P_2_1), R(P_2_2)) / R(k0));
}

void model_outputs(Instance *c) { control_law(c); }

void model_derivatives(Instance *c) {
    control_law(c);
    double u = R(u), xm = IN(x_m);
    R(w_lead_rate_1) = phase_lead_rate(IN(x_d), R(w_lead_1), R(tau_lead));
    R(w_lead_rate_2) = phase_lead_rate(IN(v_d), R(w_lead_2), R(tau_lead));
    R(w_lead_rate_3) = phase_lead_rate(IN(a_d), R(w_lead_3), R(tau_lead));
    R(w_cmd_rate) = command_filter_rate(u, R(w_cmd), R(d2));

    /* BLS on the filtered regression */
    R(fx_rate_1) = R(fx_2), R(fx_rate_2) = xm - R(z2) * R(fx_2) - R(z1) * R(fx_1);
    R(fu_rate_1) = R(fu_2), R(fu_rate_2) = u - R(z2) * R(fu_2) - R(z1) * R(fu_1);
    double s = INT(regressor_scaling) ? R(z1) : 1.0;
    double y = s * (xm - R(fu_1)), W[2] = {-s * R(fx_1), -s * R(fx_2)};
    const double *P = &R(P);
    double e = W[0] * R(Psi_hat_1) + W[1] * R(Psi_hat_2) - y;
    double PW[2] = {P[0] * W[0] + P[1] * W[1], P[2] * W[0] + P[3] * W[1]}; /* P W' */
    double WP[2] = {W[0] * P[0] + W[1] * P[2], W[0] * P[1] + W[1] * P[3]}; /* W P */
    R(Psi_hat_rate_1) = -PW[0] * e;
    R(Psi_hat_rate_2) = -PW[1] * e;
    double *Pr = &R(P_rate);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) Pr[2 * i + j] = R(theta) * P[2 * i + j] - PW[i] * WP[j];

    /* time-varying Kalman filter on the adjusted plant with the current estimates */
    const double *Pk = &R(P_k);
    double A[4] = {0.0, 1.0, -R(alpha_hat1), -R(alpha_hat2)}, Q[4] = {R(Q_k_1), 0.0, 0.0, R(Q_k_2)};
    double innovation = xm - R(x_hat);
    R(x_hat_rate) = R(v_hat) + Pk[0] / R(R_k) * innovation;
    R(v_hat_rate) = A[2] * R(x_hat) + A[3] * R(v_hat) + u + Pk[2] / R(R_k) * innovation;
    double *Pkr = &R(P_k_rate);
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            double AP = A[2 * i] * Pk[j] + A[2 * i + 1] * Pk[2 + j];   /* (A P)_ij */
            double PA = Pk[2 * i] * A[2 * j] + Pk[2 * i + 1] * A[2 * j + 1]; /* (P A')_ij */
            Pkr[2 * i + j] = AP + PA + Q[2 * i + j] - Pk[2 * i] * Pk[j] / R(R_k);
        }
}

void model_event(Instance *c, bool end_of_step) {
    (void)end_of_step;
    /* keep the gains symmetric against rounding */
    R(P_1_2) = R(P_2_1) = 0.5 * (R(P_1_2) + R(P_2_1));
    R(P_k_1_2) = R(P_k_2_1) = 0.5 * (R(P_k_1_2) + R(P_k_2_1));
}

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
