name: van_der_pol_plant
description: >-
  The seed method's illustrative plant: a forced Van der Pol oscillator with time-varying
  stiffness, damping and input gain, unknown to the controller.
max_output_derivative_order: 1
variables:
  # x'' = -alpha_v1(t) x - alpha_v2(t) (x^2 - 1) x' + b_v(t) u,   p(t) = mean + amplitude sin(frequency t + phase)
  - {name: alpha1_mean, causality: parameter, unit: 1/s2, start: 40, description: "alpha_v1(t) = mean + amplitude sin(frequency t + phase)"}
  - {name: alpha1_amplitude, causality: parameter, unit: 1/s2, start: 4, description: alpha_v1 variation}
  - {name: alpha1_frequency, causality: parameter, unit: rad/s, start: 2.0943951023931953, description: "alpha_v1 variation (2 pi/3)"}
  - {name: alpha1_phase, causality: parameter, unit: rad, start: 0.7853981633974483, description: "alpha_v1 variation (pi/4)"}
  - {name: alpha2_mean, causality: parameter, unit: 1/(m2.s), start: 2, description: "alpha_v2(t), same form"}
  - {name: alpha2_amplitude, causality: parameter, unit: 1/(m2.s), start: 0.2, description: alpha_v2 variation}
  - {name: alpha2_frequency, causality: parameter, unit: rad/s, start: 4.1887902047863905, description: "alpha_v2 variation (4 pi/3)"}
  - {name: alpha2_phase, causality: parameter, unit: rad, start: -0.7853981633974483, description: "alpha_v2 variation (-pi/4)"}
  - {name: b_mean, causality: parameter, start: 1, description: "b_v(t), same form"}
  - {name: b_amplitude, causality: parameter, start: 0.1, description: b_v variation}
  - {name: b_frequency, causality: parameter, unit: rad/s, start: 1.5707963267948966, description: "b_v variation (pi/2)"}
  - {name: b_phase, causality: parameter, unit: rad, start: 0.5235987755982988, description: "b_v variation (pi/6)"}
  - {name: x0, causality: parameter, unit: m, start: 0, description: initial displacement}
  - {name: v0, causality: parameter, unit: m/s, start: 0, description: initial velocity}
  # input
  - {name: u, causality: input, unit: m/s2, start: 0, description: control input}
  # states and outputs
  - {name: x, causality: output, unit: m, start: 0, description: displacement (set from x0 at init)}
  - {name: v, causality: output, unit: m/s, start: 0, description: "velocity x' (set from v0 at init)"}
  - {name: x_rate, causality: local, unit: m/s, der: x, description: rate}
  - {name: v_rate, causality: local, unit: m/s2, der: v, description: rate}
  - {name: a, causality: output, unit: m/s2, depends: [u], description: "acceleration x''"}
  - {name: alpha_v1, causality: output, unit: 1/s2, description: true stiffness-like coefficient}
  - {name: alpha_v2, causality: output, unit: 1/(m2.s), description: true damping-like coefficient}
  - {name: b_v, causality: output, description: true input gain}
