# Reference experiment (reference.csv): the case-4 numerical part under a chirp, with a force fed back.
stop_time: 2.0
fmus:
  numerical_substructure: {model: numerical_substructure}
excitations:
  ground: {type: chirp, f1: 0.5, f2: 10.0, T: 2.0, scale: 1.0}
  force: {type: chirp, f1: 3.0, f2: 3.0, T: 2.0, scale: 200.0}
connections:
  - {from: ground, to: numerical_substructure.a_g}
  - {from: force, to: numerical_substructure.F_m}
