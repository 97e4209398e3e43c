# Reference experiment (reference.csv): the full structure with the MR damper, damaged at 1 s, under a chirp.
stop_time: 2.0
fmus:
  reference_structure: {model: reference_structure, parameters: {damper: true, damage: true, t_damage: 1.0}}
excitations:
  ground: {type: chirp, f1: 0.5, f2: 10.0, T: 2.0, scale: 1.0}
connections:
  - {from: ground, to: reference_structure.a_g}
