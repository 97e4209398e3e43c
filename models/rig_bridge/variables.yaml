name: rig_bridge
description: >-
  A plant FMU that is a bridge to a real rig: each doStep sends the actuator command to the rig controller over
  UDP and returns the measurements it replies with (protocol in the readme).
max_output_derivative_order: 0
can_interpolate_inputs: false  # the command is sent once per step: connect it with coupling hold
variables:
  - {name: address, shape: [4], type: Integer, causality: parameter, start: [127, 0, 0, 1], min: 0, max: 255, description: IPv4 address of the rig controller}
  - {name: port, type: Integer, causality: parameter, start: 47000, min: 1, max: 65535, description: UDP port of the rig controller}
  - {name: timeout, causality: parameter, unit: s, start: 0.5, min: 1e-6, description: "longest wait for the reply to one step's command"}
  - {name: command_input, type: Integer, causality: parameter, start: 0, min: 0, max: 1, description: "0: send y_gc, 1: send the adjusted command u"}
  - {name: y_gc, causality: input, unit: m, start: 0, optional: true, description: actuator command (command_input = 0)}
  - {name: u, causality: input, unit: m/s2, start: 0, optional: true, description: adjusted command (command_input = 1)}
  - {name: measured, shape: [4], causality: local, start: [0, 0, 0, 0], description: "the last reply: x_m, F_m, x, f_a"}
  - {name: x_m, causality: output, unit: m, description: measured displacement (LVDT)}
  - {name: F_m, causality: output, unit: N, description: measured force (load cell)}
  - {name: x, causality: output, unit: m, description: "true displacement, where the rig knows it (a rig that does not sends x_m)"}
  - {name: f_a, causality: output, unit: N, description: "actuator force, where the rig reports it"}
  - {name: steps, type: Integer, causality: output, start: 0, description: commands sent and answered}
