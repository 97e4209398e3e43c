# The same matrix's nominal runs with the benchmark's baseline controllers (V-SMC, the benchmark's sample controller PI-P):
# V-SMC (its x_hat is an open-loop model with L = 0, so compare it on x_m and x: rths compare --on measured)
# and the sample controller pi_p (no state estimate). Default damper (configuration paper). 48 runs.
description: baseline controllers smc and pi_p, nominal plant
benchmark: {plant: nominal, configuration: paper}
matrix:
  - controller: [smc, pi_p]
    structure: [intact_without_damper, intact_with_damper, damaged_with_damper]
    case: [1, 2, 3, 4]
    excitation: [elcentro]
  - controller: [smc, pi_p]
    structure: [intact_without_damper, intact_with_damper, damaged_with_damper]
    case: [4]
    excitation: [kobe, morgan, chirp_0.1_40, chirp_0_10]
