# Reference experiment (reference.csv): a 40 Hz actuator loop (zeta 0.7) behind a 2 ms delay, seeded noise, chirp command.
stop_time: 2.0
fmus:
  generic_plant: {model: generic_plant, parameters: {frequency: 40.0, damping: 0.7, delay: 2.0e-3}}
excitations:
  command: {type: chirp, f1: 0.5, f2: 20.0, T: 2.0, scale: 2.0e-3}
connections:
  - {from: command, to: generic_plant.y_gc}
