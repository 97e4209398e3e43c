name: plant
description: >-
  Physical substructure of the vRTHS benchmark: servo-valve, actuator with control-structure interaction,
  +-8900 N force clip, specimen (optionally with MR damper and damage) and noisy LVDT and load cell.
max_output_derivative_order: 1
variables:
  # command path
  - {name: command_input, causality: parameter, type: Integer, start: 0, min: 0, max: 1, description: "which input drives the actuator: 0 = y_gc, 1 = u through the command filter"}
  - {name: y_gc, causality: input, unit: m, start: 0, optional: true, description: actuator command (used when command_input = 0)}
  - {name: u, causality: input, unit: m/s2, start: 0, optional: true, description: adjusted command of the controller (used when command_input = 1)}
  - {name: d1, causality: parameter, unit: 1/s2, start: 53354, description: command filter (d3 s + 1)/(d1 d2 s + d1)}
  - {name: d2, causality: parameter, unit: s, start: 1.0595e-4, min: 1e-12, description: command filter}
  - {name: d3, causality: parameter, unit: s, start: 2.1072e-2, description: command filter}
  - {name: command_gain, causality: parameter, start: 1.0, description: "gain on the command at the servo-valve (1.0261 in V-PI)"}
  # actuator (the benchmark's servo-hydraulic model, nominal values)
  - {name: a1b0, causality: parameter, unit: N/(m.s3), start: 2.1283e13, description: servo-valve gain a1*beta0}
  - {name: a2, causality: parameter, unit: N/m, start: 4.2297e6, description: CSI gain on the specimen velocity}
  - {name: a3, causality: parameter, unit: 1/s, start: 3.3, description: actuator pole}
  - {name: beta1, causality: parameter, unit: 1/s, start: 425, description: servo-valve damping coefficient}
  - {name: beta2, causality: parameter, unit: 1/s2, start: 9.9976e4, description: servo-valve stiffness coefficient}
  - {name: force_limit, causality: parameter, unit: N, start: 8900, min: 0, description: actuator force clip}
  # specimen
  - {name: m_e, causality: parameter, unit: kg, start: 29.13, min: 0, description: specimen mass}
  - {name: k_e, causality: parameter, unit: N/m, start: 1.19e6, min: 0, description: specimen stiffness}
  - {name: zeta_e, causality: parameter, start: 0.0097, min: 0, description: specimen damping ratio}
  - {name: c_e, causality: calculatedParameter, unit: N.s/m, description: "2 zeta_e sqrt(k_e m_e)"}
  - include: mr_damper
  - include: damage
  # sensors
  - {name: noise_power_x, causality: parameter, unit: m2.s, start: 6.25e-14, min: 0, description: LVDT noise power (PSD height)}
  - {name: noise_power_F, causality: parameter, unit: N2.s, start: 1.16e-3, min: 0, description: load-cell noise power (PSD height)}
  - {name: noise_sample_time, causality: parameter, unit: s, start: 2.44140625e-4, min: 1e-9, description: noise sample time (held in between)}
  - {name: noise_seed_x, causality: parameter, type: Integer, start: 1, min: 0, description: LVDT noise seed}
  - {name: noise_seed_F, causality: parameter, type: Integer, start: 2, min: 0, description: load-cell noise seed}
  - {name: noise_generator, causality: parameter, type: Integer, start: 0, min: 0, max: 1, description: "0 = xoshiro256** (independent streams), 1 = Simulink Random Number block"}
  # states
  - {name: x, causality: output, unit: m, start: 0, description: true specimen displacement}
  - {name: v, causality: output, unit: m/s, start: 0, der: x, description: true specimen velocity}
  - {name: acc, causality: local, unit: m/s2, der: v, description: specimen acceleration}
  - {name: s_v, causality: local, unit: N/s, start: 0, description: servo-valve output}
  - {name: s_v_rate, causality: local, start: 0, der: s_v, description: "servo-valve output rate, N/s2"}
  - {name: s_v_acc, causality: local, der: s_v_rate, description: servo-valve second derivative}
  - {name: f_raw, causality: output, unit: N, start: 0, description: actuator force before the clip}
  - {name: f_raw_rate, causality: local, unit: N/s, der: f_raw, description: actuator force rate}
  - {name: w_cmd, causality: local, start: 0, description: command filter state}
  - {name: w_cmd_rate, causality: local, der: w_cmd, description: command filter state rate}
  # outputs
  - {name: x_m, causality: output, unit: m, description: measured displacement (LVDT)}
  - {name: F_m, causality: output, unit: N, description: measured force (load cell)}
  - {name: f_a, causality: output, unit: N, description: actuator force after the clip}
  - {name: F_MR, causality: output, unit: N, description: MR damper force}
  - {name: y_gc_applied, causality: output, unit: m, depends: [y_gc, u], description: the actuator command in effect}
  - {name: n_x, causality: local, variability: discrete, unit: m, description: current LVDT noise sample}
  - {name: n_F, causality: local, variability: discrete, unit: N, description: current load-cell noise sample}
  - {name: clip_count, causality: output, type: Integer, variability: discrete, description: communication steps that ended with the force clipped}
