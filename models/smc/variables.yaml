name: smc
description: >-
  The benchmark's non-adaptive sliding mode controllers V-SMC and V-NSMC: phase lead on the designated motion,
  Kalman filter with fixed model (steady-state gain L, zero by default), sliding mode law, command filter.
max_output_derivative_order: 0
variables:
  # design (V-SMC and V-NSMC)
  - {name: variant, causality: parameter, type: Integer, start: 0, min: 0, max: 1, description: "0: V-SMC (boundary layer driven by the desired state), 1: V-NSMC (driven by the estimated state)"}
  - {name: tau_lead, causality: parameter, unit: s, start: 2.44140625e-4, min: 1e-12, description: "phase lead (2 tau s + 1)/(tau s + 1)"}
  - {name: d1, causality: parameter, unit: 1/s2, start: 53354, description: "command filter y_gc = (d3 s + 1)/(d1 d2 s + d1) u"}
  - {name: d2, causality: parameter, unit: s, start: 1.0595e-4, min: 1e-12, description: command filter}
  - {name: d3, causality: parameter, unit: s, start: 2.1072e-2, description: command filter}
  - {name: alpha, shape: [2], causality: parameter, start: [54290, 221.64], description: "model [alpha1 (1/s2), alpha2 (1/s)] (c-bar, b-bar of V-SMC)"}
  - {name: alpha_bar, shape: [2], causality: parameter, start: [5429, 79.7904], min: 0, description: "error bounds [10 %, 36 %] of alpha (c_M, b_M of V-SMC)"}
  - {name: lambda, causality: parameter, unit: 1/s, start: 188, min: 0, description: sliding surface E = e' + lambda e}
  - {name: lambda1, causality: parameter, unit: 1/s, start: 188, min: 0, description: "V-NSMC in-layer cut-off: k = lambda1 Phi"}
  - {name: eta, causality: parameter, start: 0.1, min: 0, description: reaching margin}
  - {name: boundary_layer, causality: parameter, type: Boolean, start: true, description: "boundary layer (sw = 1); false: sign(E)"}
  - {name: L, shape: [2], causality: parameter, start: [0, 0], description: "Kalman gain [1/s, 1/s2]: 0 is the steady-state solution with Q = 0"}
  # inputs
  - {name: x_d, causality: input, unit: m, start: 0, description: designated displacement (uncompensated)}
  - {name: v_d, causality: input, unit: m/s, start: 0, description: designated velocity}
  - {name: a_d, causality: input, unit: m/s2, start: 0, description: designated acceleration}
  - {name: x_m, causality: input, unit: m, start: 0, description: measured displacement}
  # states
  - {name: w_lead, shape: [3], causality: local, start: 0, description: phase-lead states for x_d v_d a_d}
  - {name: w_lead_rate, shape: [3], causality: local, der: w_lead, description: phase-lead rates}
  - {name: x_hat, causality: output, unit: m, start: 0, description: Kalman estimate of x}
  - {name: v_hat, causality: output, unit: m/s, start: 0, description: Kalman estimate of x'}
  - {name: x_hat_rate, causality: local, unit: m/s, der: x_hat, description: rate}
  - {name: v_hat_rate, causality: local, unit: m/s2, der: v_hat, description: rate}
  - {name: Phi, causality: output, unit: m/s, start: 0, description: boundary-layer thickness}
  - {name: Phi_rate, causality: local, unit: m/s2, der: Phi, description: boundary-layer rate}
  - {name: w_cmd, causality: local, start: 0, description: command filter state}
  - {name: w_cmd_rate, causality: local, der: w_cmd, description: command filter rate}
  # outputs
  - {name: y_gc, causality: output, unit: m, depends: [x_d, v_d, a_d], description: actuator command}
  - {name: u, causality: output, unit: m/s2, depends: [x_d, v_d, a_d], description: adjusted command}
  - {name: E, causality: output, unit: m/s, depends: [x_d, v_d], description: sliding variable}
  - {name: k, causality: output, unit: m/s2, depends: [x_d, v_d], description: "switching gain (k-bar of V-SMC)"}
  - {name: x_dc, causality: output, unit: m, depends: [x_d], description: phase-led x_d}
  - {name: v_dc, causality: output, unit: m/s, depends: [v_d], description: phase-led v_d}
  - {name: a_dc, causality: output, unit: m/s2, depends: [a_d], description: phase-led a_d}
