# Robustness map: the tuned seed controller and paper_calibrated on the generic plant (30 Hz, zeta 0.7) with a
# pure delay, against the specimen stiffness x0.25-x4 (set in the plant, the numerical substructure and the
# reference structure alike). Default chirp, Intact w/o d, case 4.   rths map scenarios/maps/generic_delay_stiffness.yaml
# The x4 specimen needs up to about 9 kN, more than the benchmark actuator's 8900 N that a drop-in plant's
# default force interlock assumes: this virtual plant has no force limit, so that interlock is off here.
description: generic plant, delay x specimen stiffness
scenario:
  benchmark: {structure: intact_without_damper, case: 4, excitation: chirp_0.1_40, controller: adaptive_smc,
              command_coupling: y_gc_held, limits: {force: false}}
  fmus: {plant: {model: generic_plant, parameters: {frequency: 30.0, damping: 0.7}}}
x: {key: fmus.plant.parameters.delay, values: [0.0, 1.0e-3, 2.0e-3, 5.0e-3], label: pure delay (s)}
y: {key: [values.specimen.k_e, fmus.plant.parameters.k_e], values: [2.975e5, 1.19e6, 4.76e6],
    label: specimen stiffness (N/m)}
controllers:
  paper_calibrated: {benchmark: {configuration: paper_calibrated}}
  tuned: {benchmark: {configuration: paper}, identify: true}
