# The seed paper's illustrative example: the forced Van der Pol oscillator with
# time-varying coefficients, tracked by the BLS + SMC controller designed on reformed plant 1
# (x'' = -a11 x - a12 x' + b1 u). Embedded: needs nothing from outside the repository.
description: Van der Pol example, control plant reformed 1
fmus:
  plant: {model: van_der_pol_plant}
  controller:
    model: bls_smc
    parameters: {control_plant: 1, alpha_hat0: [1, 1], b_hat0: 1}
excitations:
  # designated trajectory: white noise (PSD 400 mm^2) at 1024 Hz, elliptic low-pass 3/6 Hz, cubic spline
  trajectory: {type: trajectory, power: 4.0e-4, seed: 1, duration: 8.0}
connections:
  - {from: trajectory.x_d, to: controller.x_d}
  - {from: trajectory.v_d, to: controller.v_d}
  - {from: trajectory.a_d, to: controller.a_d}
  - {from: plant.x, to: controller.x}
  - {from: plant.v, to: controller.v}
  - {from: plant.a, to: controller.a}
  - {from: controller.u, to: plant.u, coupling: extrapolate}
log:
  signals: [plant.x, plant.v, plant.a, trajectory.x_d, trajectory.v_d, controller.u, controller.E, controller.Phi,
            controller.k, controller.alpha_hat1, controller.alpha_hat2, controller.b_hat, plant.alpha_v1,
            plant.alpha_v2, plant.b_v]
evaluation:
  tracking:
    displacement: [plant.x, trajectory.x_d]
    velocity: [plant.v, trajectory.v_d]
output:
  folder: runs/van_der_pol/reformed1
