# Reference experiment (reference.csv): the sample controller tracking a trajectory in closed loop with the
# plant (y_gc held, as a D/A converter holds it; the plant's command gain 1.0261).
stop_time: 2.0
fmus:
  pi_p: {model: pi_p}
  plant: {model: plant, parameters: {command_input: 0, command_gain: 1.0261}}
excitations:
  motion: {type: trajectory, power: 1.0e-7, seed: 1, duration: 2.0}
connections:
  - {from: motion.x_d, to: pi_p.x_d}
  - {from: plant.x_m, to: pi_p.x_m, coupling: hold}
  - {from: pi_p.y_gc, to: plant.y_gc, coupling: hold}
