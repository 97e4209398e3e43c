# The Van der Pol example with the controller designed on the original (true) structure, Eq. 53.
extends: van_der_pol.yaml
description: Van der Pol example, control plant original
fmus:
  controller:
    parameters: {control_plant: 0, alpha_hat0: [40, 2], b_hat0: 1}
output:
  folder: runs/van_der_pol/original
