name: pi_p
description: >-
  The benchmark's sample controller (V-PI): Tustin-discretised phase-lead pre-compensator on x_d and a PI
  tracking controller on (y_p - x_m), with A/D and D/A converters (saturation and 2^-18 quantisation).
max_output_derivative_order: 0
variables:
  # design (the benchmark's sample controller)
  - {name: sample_time, causality: parameter, unit: s, start: 2.44140625e-4, min: 1e-12, description: "sample time of the Tustin discretisation; step the FMU at this period"}
  - {name: lead_numerator, shape: [2], causality: parameter, start: [50.83163360273612, 8570.397339444286], description: "G_T(s) = (n1 s + n0)/(s + p): [n1, n0 (1/s)]"}
  - {name: lead_pole, causality: parameter, unit: 1/s, start: 8570.397339444286, min: 0, description: "G_T(s) pole p"}
  - {name: Kp, causality: parameter, start: 2, description: proportional gain}
  - {name: Ki, causality: parameter, unit: 1/s, start: 95, description: integral gain}
  - {name: converters, causality: parameter, type: Boolean, start: true, description: "A/D and D/A converters on (saturation and quantisation)"}
  - {name: converter_range, causality: parameter, unit: m, start: 3.8, min: 0, description: "converters saturate at +-converter_range"}
  - {name: quantum, causality: parameter, unit: m, start: 3.814697265625e-6, min: 0, description: "quantiser step 2^-18 (0: no quantisation)"}
  # inputs
  - {name: x_d, causality: input, unit: m, start: 0, description: designated displacement}
  - {name: x_m, causality: input, unit: m, start: 0, description: measured displacement}
  # discrete states (updated at the end of each communication step)
  - {name: lead_state, causality: local, unit: m, start: 0, description: G_T(z) state (transposed direct form II)}
  - {name: pi_state, causality: local, unit: m, start: 0, description: C(z) state (transposed direct form II)}
  - {name: lead_raw, causality: local, unit: m, start: 0, description: G_T(z) output before the D/A}
  - {name: pi_raw, causality: local, unit: m, start: 0, description: C(z) output before the D/A}
  # outputs
  - {name: y_p, causality: output, unit: m, depends: [x_d], description: pre-compensated displacement}
  - {name: y_gc, causality: output, unit: m, depends: [x_d, x_m], description: actuator command}
  - {name: error, causality: output, unit: m, depends: [x_d, x_m], description: "y_p - x_m after the A/D"}
