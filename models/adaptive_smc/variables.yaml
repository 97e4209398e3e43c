name: adaptive_smc
description: >-
  The seed controller: phase lead on the designated motion, bounded-gain forgetting least squares (BLS)
  estimator on x_m and u, time-varying Kalman filter, sliding mode law with adaptive boundary layer, command filter.
max_output_derivative_order: 0
variables:
  # design (the seed paper's; defaults: configuration `paper`)
  - {name: tau_lead, causality: parameter, unit: s, start: 2.44140625e-4, min: 1e-12, description: "phase lead (2 tau s + 1)/(tau s + 1)"}
  - {name: d1, causality: parameter, unit: 1/s2, start: 53354, description: "command filter y_gc = (d3 s + 1)/(d1 d2 s + d1) u"}
  - {name: d2, causality: parameter, unit: s, start: 1.0595e-4, min: 1e-12, description: command filter}
  - {name: d3, causality: parameter, unit: s, start: 2.1072e-2, description: command filter}
  - {name: alpha_hat0, shape: [2], causality: parameter, start: [54290, 221.64], description: "initial estimates [alpha1 (1/s2), alpha2 (1/s)]"}
  - {name: alpha_bar, shape: [2], causality: parameter, start: [54290, 221.64], min: 0, description: error bounds of the estimates (Eq. 76)}
  - {name: lambda, causality: parameter, unit: 1/s, start: 188, min: 0, description: sliding surface E = e' + lambda e}
  - {name: lambda1, causality: parameter, unit: 1/s, start: 188, min: 0, description: "in-layer cut-off: k = lambda1 Phi"}
  - {name: eta, causality: parameter, start: 0.1, min: 0, description: reaching margin}
  - {name: boundary_layer, causality: parameter, type: Boolean, start: true, description: "adaptive boundary layer (sw = 1); false: sign(E) with k = k0 + eta"}
  - {name: z1, causality: parameter, unit: 1/s2, start: 1600, min: 0, description: "BLS filter 1/(s^2 + z2 s + z1)"}
  - {name: z2, causality: parameter, unit: 1/s, start: 10, min: 0, description: "BLS filter (10 paper, 2 paper_calibrated)"}
  - {name: theta0, causality: parameter, start: 10, min: 0, description: "forgetting-factor scale (10 paper, 0.1 paper_calibrated)"}
  - {name: k0, causality: parameter, start: 1e6, min: 0, description: bound on the BLS gain norm}
  - {name: P0, causality: parameter, start: 1e6, min: 0, description: "initial BLS gain P(0) = P0 I (k0 in the paper)"}
  - {name: regressor_scaling, causality: parameter, type: Integer, start: 1, min: 0, max: 1, description: "1: y and W scaled by z1 (unit-DC-gain filter), 0: unscaled"}
  - {name: P_k0, causality: parameter, unit: m2, start: 1e-10, min: 0, description: "Kalman P_k(0) = P_k0 I"}
  - {name: Q_k, shape: [2], causality: parameter, start: [0, 0], min: 0, description: diagonal process-noise covariance}
  - {name: R_k, causality: parameter, unit: m2, start: 2.56e-10, min: 1e-30, description: measurement-noise covariance}
  # inputs
  - {name: x_d, causality: input, unit: m, start: 0, description: designated displacement (uncompensated)}
  - {name: v_d, causality: input, unit: m/s, start: 0, description: designated velocity}
  - {name: a_d, causality: input, unit: m/s2, start: 0, description: designated acceleration}
  - {name: x_m, causality: input, unit: m, start: 0, description: measured displacement}
  # states
  - {name: w_lead, shape: [3], causality: local, start: 0, description: phase-lead states for x_d v_d a_d}
  - {name: w_lead_rate, shape: [3], causality: local, der: w_lead, description: phase-lead rates}
  - {name: fx, shape: [2], causality: local, start: 0, description: "F(s) x_m and its rate"}
  - {name: fx_rate, shape: [2], causality: local, der: fx, description: rates}
  - {name: fu, shape: [2], causality: local, start: 0, description: "F(s) u and its rate"}
  - {name: fu_rate, shape: [2], causality: local, der: fu, description: rates}
  - {name: Psi_hat, shape: [2], causality: local, start: [52690, 211.64], description: "alpha_hat - [z1, z2] (set from alpha_hat0 at init)"}
  - {name: Psi_hat_rate, shape: [2], causality: local, der: Psi_hat, description: estimator rate}
  - {name: P, shape: [2, 2], causality: local, start: [[1e6, 0], [0, 1e6]], description: BLS gain (set from P0 at init)}
  - {name: P_rate, shape: [2, 2], causality: local, der: P, description: BLS gain rate}
  - {name: x_hat, causality: output, unit: m, start: 0, description: Kalman estimate of x}
  - {name: v_hat, causality: output, unit: m/s, start: 0, description: Kalman estimate of x'}
  - {name: x_hat_rate, causality: local, unit: m/s, der: x_hat, description: rate}
  - {name: v_hat_rate, causality: local, unit: m/s2, der: v_hat, description: rate}
  - {name: P_k, shape: [2, 2], causality: local, start: [[1e-10, 0], [0, 1e-10]], description: Kalman covariance (set from P_k0 at init)}
  - {name: P_k_rate, shape: [2, 2], causality: local, der: P_k, description: Riccati rate}
  - {name: Phi, causality: output, unit: m/s, start: 0, description: boundary-layer thickness}
  - {name: Phi_rate, causality: local, unit: m/s2, der: Phi, description: boundary-layer rate}
  - {name: w_cmd, causality: local, start: 0, description: command filter state}
  - {name: w_cmd_rate, causality: local, der: w_cmd, description: command filter rate}
  # outputs
  - {name: y_gc, causality: output, unit: m, depends: [x_d, v_d, a_d], description: actuator command}
  - {name: u, causality: output, unit: m/s2, depends: [x_d, v_d, a_d], description: adjusted command}
  - {name: E, causality: output, unit: m/s, depends: [x_d, v_d], description: sliding variable}
  - {name: k, causality: output, unit: m/s2, description: robust gain}
  - {name: alpha_hat1, causality: output, unit: 1/s2, description: estimated stiffness-like parameter}
  - {name: alpha_hat2, causality: output, unit: 1/s, description: estimated damping-like parameter}
  - {name: theta, causality: output, description: forgetting factor}
  - {name: x_dc, causality: output, unit: m, depends: [x_d], description: phase-led x_d}
  - {name: v_dc, causality: output, unit: m/s, depends: [v_d], description: phase-led v_d}
  - {name: a_dc, causality: output, unit: m/s2, depends: [a_d], description: phase-led a_d}
