# The Van der Pol example with the controller designed on reformed plant 2, x'' = -a2 x + b2 u.
extends: van_der_pol.yaml
description: Van der Pol example, control plant reformed 2
fmus:
  controller:
    parameters: {control_plant: 2, alpha_hat0: [1, 0], b_hat0: 1}
output:
  folder: runs/van_der_pol/reformed2
