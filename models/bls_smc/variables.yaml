name: bls_smc
description: >-
  The seed method's second-order controller: BLS estimator of the stiffness-, damping-like
  parameters and the input gain from full states and acceleration, sliding mode law with input-gain uncertainty
  (rho1, rho2) and an adaptive boundary layer, on one of three control plants.
max_output_derivative_order: 0
variables:
  - {name: control_plant, causality: parameter, type: Integer, start: 1, min: 0, max: 2, description: "0: original [-x, -(x^2-1)x', u], 1: reformed 1 [-x, -x', u], 2: reformed 2 [-x, u]"}
  - {name: alpha_hat0, shape: [2], causality: parameter, start: [1, 1], description: "initial alpha estimates (the second is unused by reformed 2)"}
  - {name: b_hat0, causality: parameter, start: 1, description: initial input-gain estimate (its sign is known and kept)}
  - {name: theta0, causality: parameter, start: 200, min: 0, description: forgetting-factor scale}
  - {name: k0, causality: parameter, start: 4000, min: 0, description: bound on the BLS gain norm}
  - {name: P0, causality: parameter, start: 4000, min: 0, description: "initial BLS gain P(0) = P0 I (k0 in the paper)"}
  - {name: lambda, causality: parameter, unit: 1/s, start: 100, min: 0, description: sliding surface E = e' + lambda e}
  - {name: lambda1, causality: parameter, unit: 1/s, start: 100, min: 0, description: "in-layer cut-off: k = lambda1 rho2 Phi"}
  - {name: eta, causality: parameter, start: 0.1, min: 0, description: reaching margin}
  - {name: online_bounds, causality: parameter, type: Boolean, start: true, description: "error bounds bound_factor |estimate| (Eq. 52); false: alpha_bar, b_bar"}
  - {name: bound_factor, causality: parameter, start: 0.9, min: 0, max: 0.999999, description: online bound factor}
  - {name: alpha_bar, shape: [2], causality: parameter, start: [0.5, 0.5], min: 0, description: fixed error bounds of the alpha estimates}
  - {name: b_bar, causality: parameter, start: 0.5, min: 0, description: fixed error bound of the input gain (below |b_hat|)}
  - {name: printed_k0, causality: parameter, type: Boolean, start: false, description: "k0 with (1 - rho2) as printed in the paper instead of (rho1 - 1)"}
  # inputs
  - {name: x_d, causality: input, unit: m, start: 0, description: designated displacement}
  - {name: v_d, causality: input, unit: m/s, start: 0, description: designated velocity}
  - {name: a_d, causality: input, unit: m/s2, start: 0, description: designated acceleration}
  - {name: x, causality: input, unit: m, start: 0, description: plant displacement}
  - {name: v, causality: input, unit: m/s, start: 0, description: plant velocity}
  - {name: a, causality: input, unit: m/s2, start: 0, description: "plant acceleration (the BLS output y = x'')"}
  # states
  - {name: S, shape: [3, 3], causality: local, start: [[2.5e-4, 0, 0], [0, 2.5e-4, 0], [0, 0, 2.5e-4]], description: "information matrix P^-1 (set from P0 at init)"}
  - {name: S_rate, shape: [3, 3], causality: local, der: S, description: information rate}
  - {name: q, shape: [3], causality: local, start: [2.5e-4, 2.5e-4, 2.5e-4], description: "information vector S Psi_hat (set at init)"}
  - {name: q_rate, shape: [3], causality: local, der: q, description: information-vector rate}
  - {name: Psi_hat, shape: [3], causality: local, description: "estimates [alpha_hat..., b_hat] = S^-1 q"}
  - {name: P, shape: [3, 3], causality: local, description: "BLS gain S^-1"}
  - {name: Phi, causality: output, unit: m/s, start: 0, description: boundary-layer thickness}
  - {name: Phi_rate, causality: local, unit: m/s2, der: Phi, description: boundary-layer rate}
  # outputs
  - {name: u, causality: output, unit: m/s2, depends: [x_d, v_d, a_d, x, v], description: control input}
  - {name: E, causality: output, unit: m/s, depends: [x_d, v_d, x, v], description: sliding variable}
  - {name: k, causality: output, unit: m/s2, description: robust gain}
  - {name: alpha_hat1, causality: output, description: estimate of the first alpha}
  - {name: alpha_hat2, causality: output, description: estimate of the second alpha (0 for reformed 2)}
  - {name: b_hat, causality: output, description: input-gain estimate}
  - {name: theta, causality: output, description: forgetting factor}
