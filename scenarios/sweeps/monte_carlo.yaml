# Monte Carlo of perturbed plants: 100 plants drawn from the benchmark's
# distributions, El Centro, case 4, Damaged w/ d, both configurations (200 runs).
#   rths sweep scenarios/sweeps/monte_carlo.yaml --out runs/monte_carlo [--executor dask]
description: Monte Carlo, 100 perturbed plants
benchmark: {controller: adaptive_smc, excitation: elcentro, structure: damaged_with_damper, case: 4}
perturbations: {count: 100, seed: 2026}
matrix:
  configuration: [paper, paper_calibrated]
