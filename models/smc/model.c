/* Non-adaptive sliding mode controllers of the benchmark: V-SMC (the SMC paper's public code) and V-NSMC
 * (the non-adaptive controller of the public ASMC code).
 * Kalman:  [x, v]' = [v, -alpha1 x - alpha2 v + u] + L (x_m - x)      (L = 0: open-loop design model)
 * E = (v - v_dc) + lambda (x - x_dc),  u_nominal = alpha1 x + alpha2 v + a_dc - lambda (v - v_dc)
 * V-SMC:   k = b_M |v| + c_M |x| + eta,  Phi' = b_M |v_dc| + c_M |x_dc| + eta - lambda Phi,  k-bar = k - Phi'
 * V-NSMC:  k = lambda1 Phi,  Phi' = alpha_bar1 |x| + alpha_bar2 |v| + eta - k
 * u = u_nominal - k sat(E/Phi);  y_gc = (d3 s + 1)/(d1 d2 s + d1) u. */
#include <math.h>

#include "control.h"
#include "runtime.h"

const size_t model_state_size = 0;

void model_init(Instance *c) { (void)c; }

static void control_law(Instance *c) {
    R(x_dc) = phase_lead_output(IN(x_d), R(w_lead_1));
    R(v_dc) = phase_lead_output(IN(v_d), R(w_lead_2));
    R(a_dc) = phase_lead_output(IN(a_d), R(w_lead_3));
    double x = R(x_hat), v = R(v_hat), e1 = v - R(v_dc);
    R(E) = e1 + R(lambda) * (x - R(x_dc));
    double u_nominal = R(alpha_1) * x + R(alpha_2) * v + R(a_dc) - R(lambda) * e1;
    double bound = R(alpha_bar_1) * fabs(x) + R(alpha_bar_2) * fabs(v);
    if (!BOOL(boundary_layer)) {
        R(Phi_rate) = 0.0;
        R(k) = bound + R(eta);
        R(u) = u_nominal - R(k) * sign0(R(E));
    } else if (INT(variant) == 0) {
        double bound_d = R(alpha_bar_1) * fabs(R(x_dc)) + R(alpha_bar_2) * fabs(R(v_dc));
        R(Phi_rate) = bound_d + R(eta) - R(lambda) * R(Phi);
        R(k) = bound + R(eta) - R(Phi_rate);
        R(u) = u_nominal - R(k) * boundary_sat(R(E), R(Phi));
    } else {
        R(k) = R(lambda1) * R(Phi);
        R(Phi_rate) = R(eta) + bound - R(k);
        R(u) = u_nominal - R(k) * boundary_sat(R(E), R(Phi));
    }
    R(y_gc) = command_filter_output(R(u), R(w_cmd), R(d1), R(d2), R(d3));
}

void model_outputs(Instance *c) { control_law(c); }

void model_derivatives(Instance *c) {
    control_law(c);
    R(w_lead_rate_1) = phase_lead_rate(IN(x_d), R(w_lead_1), R(tau_lead));
    R(w_lead_rate_2) = phase_lead_rate(IN(v_d), R(w_lead_2), R(tau_lead));
    R(w_lead_rate_3) = phase_lead_rate(IN(a_d), R(w_lead_3), R(tau_lead));
    R(w_cmd_rate) = command_filter_rate(R(u), R(w_cmd), R(d2));
    double innovation = IN(x_m) - R(x_hat);
    R(x_hat_rate) = R(v_hat) + R(L_1) * innovation;
    R(v_hat_rate) = -R(alpha_1) * R(x_hat) - R(alpha_2) * R(v_hat) + R(u) + R(L_2) * innovation;
}

void model_event(Instance *c, bool end_of_step) { (void)c, (void)end_of_step; }

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}
