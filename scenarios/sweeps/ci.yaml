# The reduced comparison that runs in the default tests (tests/test_paper.py): El Centro, case 4, the three
# structures, nominal, and one perturbed plant for the damaged structure, in both configurations.
description: CI subset of the paper matrix
benchmark: {controller: adaptive_smc, excitation: elcentro}
matrix:
  - structure: [intact_without_damper, intact_with_damper, damaged_with_damper]
    case: [4]
    plant: [nominal]
    configuration: [paper, paper_calibrated]
  - structure: [damaged_with_damper]
    case: [4]
    plant: [1]
    configuration: [paper, paper_calibrated]
