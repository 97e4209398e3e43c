# The adaptive controller's full matrix, as in the seed paper (docs/reproduction.md): 288 runs.
#   rths sweep scenarios/sweeps/paper.yaml --out runs/paper
#   rths compare runs/paper scenarios/baselines/published_elcentro.csv --select configuration=paper_calibrated --tol all=0.5
description: the paper's matrix, adaptive SMC, both configurations
benchmark: {controller: adaptive_smc}
matrix:
  - structure: [intact_without_damper, intact_with_damper, damaged_with_damper]
    case: [1, 2, 3, 4]
    excitation: [elcentro]
    plant: [nominal, 1, 2, 3, 4, 5]
    configuration: [paper, paper_calibrated]
  - structure: [intact_without_damper, intact_with_damper, damaged_with_damper]
    case: [4]
    excitation: [kobe, morgan, chirp_0.1_40, chirp_0_10]
    plant: [nominal, 1, 2, 3, 4, 5]
    configuration: [paper, paper_calibrated]
