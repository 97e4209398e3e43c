name: generic_plant
description: >-
  A generic physical substructure: a second-order actuator loop following the command through a pure delay,
  a linear specimen whose force is the measured force, and seeded LVDT and load-cell noise.
max_output_derivative_order: 1
variables:
  # command path
  - {name: y_gc, causality: input, unit: m, start: 0, description: actuator command}
  - {name: delay, causality: parameter, unit: s, start: 0, min: 0, description: "pure delay of the command (0: held over each integration sub-step, a D/A)"}
  # actuator loop x'' = w^2 (y(t - delay) - x) - 2 zeta w x',  w = 2 pi frequency
  - {name: frequency, causality: parameter, unit: Hz, start: 20, min: 1e-6, description: natural frequency of the actuator loop}
  - {name: damping, causality: parameter, start: 0.7, min: 0, description: damping ratio of the actuator loop}
  # specimen
  - {name: m_e, causality: parameter, unit: kg, start: 0, min: 0, description: "specimen mass (0: the measured force is the restoring force)"}
  - {name: k_e, causality: parameter, unit: N/m, start: 1.19e6, min: 0, description: specimen stiffness}
  - {name: c_e, causality: parameter, unit: N.s/m, start: 114.22, min: 0, description: specimen damping}
  # sensors (the benchmark's defaults)
  - {name: noise_power_x, causality: parameter, unit: m2.s, start: 6.25e-14, min: 0, description: LVDT noise power (PSD height)}
  - {name: noise_power_F, causality: parameter, unit: N2.s, start: 1.16e-3, min: 0, description: load-cell noise power (PSD height)}
  - {name: noise_sample_time, causality: parameter, unit: s, start: 2.44140625e-4, min: 1e-9, description: noise sample time (held in between)}
  - {name: noise_seed_x, causality: parameter, type: Integer, start: 1, min: 0, description: LVDT noise seed}
  - {name: noise_seed_F, causality: parameter, type: Integer, start: 2, min: 0, description: load-cell noise seed}
  # states
  - {name: x, causality: output, unit: m, start: 0, description: true specimen (actuator) displacement}
  - {name: v, causality: output, unit: m/s, start: 0, der: x, description: true specimen velocity}
  - {name: acc, causality: output, unit: m/s2, der: v, description: specimen acceleration}
  # outputs
  - {name: x_m, causality: output, unit: m, description: measured displacement (LVDT)}
  - {name: F_m, causality: output, unit: N, description: measured force (load cell)}
  - {name: f_a, causality: output, unit: N, description: "specimen force m_e x'' + c_e x' + k_e x (noise-free)"}
  - {name: y_gc_applied, causality: output, unit: m, description: the delayed command the actuator follows}
  - {name: n_x, causality: local, variability: discrete, unit: m, description: current LVDT noise sample}
  - {name: n_F, causality: local, variability: discrete, unit: N, description: current load-cell noise sample}
