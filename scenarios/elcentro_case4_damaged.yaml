# El Centro (from the benchmark's data beside the repository), case 4, Damaged w/ d, nominal plant.
description: adaptive SMC, Damaged w/ d, case 4, El Centro, nominal plant
benchmark:
  structure: damaged_with_damper
  case: 4
  excitation: {type: record, file: ../../shared/data/ground_motions/elcentro.csv}
  plant: nominal
  controller: adaptive_smc
  configuration: paper
output:
  folder: runs/elcentro_case4_damaged
