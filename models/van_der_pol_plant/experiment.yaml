# Reference experiment (reference.csv): the oscillator under a chirp input.
stop_time: 2.0
fmus:
  van_der_pol_plant: {model: van_der_pol_plant, parameters: {x0: 0.01}}
excitations:
  input: {type: chirp, f1: 0.5, f2: 5.0, T: 2.0, scale: 20.0}
connections:
  - {from: input, to: van_der_pol_plant.u}
