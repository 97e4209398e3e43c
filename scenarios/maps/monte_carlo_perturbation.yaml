# Robustness map in the Monte Carlo's own scenario (scenarios/sweeps/monte_carlo.yaml: El Centro, case 4,
# Damaged w/ d): the servo-valve stiffness beta2 from -3 to +3 standard deviations of the benchmark's
# perturbation distribution (9.9976e4 +- 3.3e3 1/s2) x the actuator pole a3 (3.3 +- 1.3 1/s, kept >= 0),
# the other parameters nominal, for paper and paper_calibrated. docs/reproduction.md shows the maps.
description: Monte Carlo scenario, beta2 x a3 within 3 sigma
scenario:
  benchmark: {structure: damaged_with_damper, case: 4, excitation: elcentro, controller: adaptive_smc}
x: {key: fmus.plant.parameters.beta2, values: [90076.0, 91726.0, 93376.0, 95026.0, 96676.0, 98326.0, 99976.0, 104926.0, 109876.0], label: beta2 (1/s2)}
y: {key: fmus.plant.parameters.a3, values: [0.0, 2.0, 3.3, 4.6, 7.2], label: a3 (1/s)}
controllers:
  paper: {benchmark: {configuration: paper}}
  paper_calibrated: {benchmark: {configuration: paper_calibrated}}
