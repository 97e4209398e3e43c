# The embedded default: the seed controller on the Damaged w/ d structure, partitioning case 4, under the
# benchmark's 0.1-40 Hz chirp (90 s). Needs nothing from outside the repository.
description: adaptive SMC, Damaged w/ d, case 4, chirp 0.1-40 Hz, nominal plant
benchmark:
  structure: damaged_with_damper
  case: 4
  excitation: chirp_0.1_40
  plant: nominal
  controller: adaptive_smc
  configuration: paper
output:
  folder: runs/default
