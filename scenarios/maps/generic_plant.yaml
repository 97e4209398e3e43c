# Robustness map: the seed controller, untuned (paper) and tuned from rths identify of each cell, on the
# generic plant (actuator natural frequency x damping ratio), default chirp, Intact w/o d, case 4.
# rths map scenarios/maps/generic_plant.yaml   (24 runs of 90 s)
description: seed controller on the generic plant, actuator frequency x damping
scenario:
  benchmark: {structure: intact_without_damper, case: 4, excitation: chirp_0.1_40, controller: adaptive_smc,
              command_coupling: y_gc_held}
  fmus: {plant: {model: generic_plant}}
x: {key: fmus.plant.parameters.frequency, values: [5, 10, 30, 60], label: actuator natural frequency (Hz)}
y: {key: fmus.plant.parameters.damping, values: [0.3, 0.7, 1.0], label: actuator damping ratio}
controllers:
  paper: {benchmark: {configuration: paper}}
  tuned: {benchmark: {configuration: paper}, identify: true}
