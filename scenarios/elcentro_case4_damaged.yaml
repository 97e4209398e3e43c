# El Centro (the benchmark's record, shipped with the package), case 4, Damaged w/ d, nominal plant.
description: adaptive SMC, Damaged w/ d, case 4, El Centro, nominal plant
benchmark:
  structure: damaged_with_damper
  case: 4
  excitation: elcentro
  plant: nominal
  controller: adaptive_smc
  configuration: paper
output:
  folder: runs/elcentro_case4_damaged
