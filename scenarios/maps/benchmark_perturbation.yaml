# Robustness map of the benchmark's own plant: the servo-valve stiffness beta2 and the actuator pole a3 at
# -3 to +3 standard deviations of the benchmark's perturbation distribution (beta2 9.9976e4 +- 3.3e3 1/s2,
# a3 3.3 +- 1.3 1/s, kept >= 0), for paper and paper_calibrated. Default chirp, Intact w/o d, case 4.
description: benchmark plant, beta2 x a3 within 3 sigma
scenario:
  benchmark: {structure: intact_without_damper, case: 4, excitation: chirp_0.1_40, controller: adaptive_smc}
x: {key: fmus.plant.parameters.beta2, values: [90076.0, 96676.0, 99976.0, 103276.0, 109876.0], label: beta2 (1/s2)}
y: {key: fmus.plant.parameters.a3, values: [0.0, 2.0, 3.3, 4.6, 7.2], label: a3 (1/s)}
controllers:
  paper: {benchmark: {configuration: paper}}
  paper_calibrated: {benchmark: {configuration: paper_calibrated}}
