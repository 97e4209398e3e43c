# Reference experiment (reference.csv): the controller tracking a trajectory in closed loop with the plant
# (through the adjusted command u, as in the benchmark).
stop_time: 2.0
fmus:
  smc: {model: smc}
  plant: {model: plant, parameters: {command_input: 1}}
excitations:
  motion: {type: trajectory, power: 1.0e-7, seed: 1, duration: 2.0}
connections:
  - {from: motion.x_d, to: smc.x_d}
  - {from: motion.v_d, to: smc.v_d}
  - {from: motion.a_d, to: smc.a_d}
  - {from: plant.x_m, to: smc.x_m, coupling: extrapolate}
  - {from: smc.u, to: plant.u, coupling: extrapolate}
