# Reference experiment (reference.csv): the plant with damper, damage at 1 s and seeded noise, driven by y_gc.
stop_time: 2.0
fmus:
  plant: {model: plant, parameters: {command_input: 0, damper: true, damage: true, t_damage: 1.0}}
excitations:
  command: {type: chirp, f1: 0.5, f2: 20.0, T: 2.0, scale: 2.0e-3}
connections:
  - {from: command, to: plant.y_gc}
