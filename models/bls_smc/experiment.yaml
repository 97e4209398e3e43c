# Reference experiment (reference.csv): reformed plant 1 tracking a trajectory on the Van der Pol plant.
stop_time: 2.0
fmus:
  bls_smc: {model: bls_smc}
  plant: {model: van_der_pol_plant}
excitations:
  motion: {type: trajectory, power: 4.0e-4, seed: 1, duration: 2.0}
connections:
  - {from: motion.x_d, to: bls_smc.x_d}
  - {from: motion.v_d, to: bls_smc.v_d}
  - {from: motion.a_d, to: bls_smc.a_d}
  - {from: plant.x, to: bls_smc.x}
  - {from: plant.v, to: bls_smc.v}
  - {from: plant.a, to: bls_smc.a}
  - {from: bls_smc.u, to: plant.u, coupling: extrapolate}
