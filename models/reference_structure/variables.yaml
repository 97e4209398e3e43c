name: reference_structure
description: >-
  Reference structure of the vRTHS benchmark: the full 3-DOF shear frame, optionally with the first-floor MR
  damper and the sudden specimen damage, for the evaluation criteria J4-J9.
max_output_derivative_order: 0
variables:
  # building case (default: case 4) and the specimen part of the first story (changed by the damage)
  - name: M
    shape: [3, 3]
    causality: parameter
    unit: kg
    description: mass matrix of the full structure
    start: [[1000.0, 0.0, 0.0], [0.0, 1000.0, 0.0], [0.0, 0.0, 1000.0]]
  - name: K
    shape: [3, 3]
    causality: parameter
    unit: N/m
    description: stiffness matrix of the full structure
    start: [[26054883.879603837, -23133938.877108198, 5937035.463339146], [-23133938.877108198, 32560774.186380334, -14419970.777236981], [5937035.463339146, -14419970.777236985, 9267275.506224312]]
  - name: C
    shape: [3, 3]
    causality: parameter
    unit: N.s/m
    description: damping matrix of the full structure
    start: [[8450.565447179924, -4723.818876547891, 264.27089930557526], [-4723.818876547892, 8966.173762737399, -3809.203257783199], [264.27089930557594, -3809.203257783199, 4333.8607900826755]]
  - {name: m_e, causality: parameter, unit: kg, start: 29.13, min: 0, description: specimen mass (inside M)}
  - {name: k_e, causality: parameter, unit: N/m, start: 1.19e6, min: 0, description: specimen stiffness (inside K; the damage scales it)}
  - {name: zeta_e, causality: parameter, start: 0.0097, min: 0, description: specimen damping ratio}
  - {name: c_e, causality: calculatedParameter, unit: N.s/m, description: "specimen damping 2 zeta_e sqrt(k_e m_e) (inside C)"}
  - include: mr_damper
  - include: damage
  - {name: a_g, causality: input, unit: m/s2, start: 0, description: ground acceleration}
  - {name: x, shape: [3], causality: output, unit: m, start: 0, description: floor displacements relative to the ground}
  - {name: v, shape: [3], causality: output, unit: m/s, start: 0, der: x, description: floor velocities relative to the ground}
  - {name: a, shape: [3], causality: output, unit: m/s2, der: v, depends: [a_g], description: floor accelerations relative to the ground}
  - {name: F_MR, causality: output, unit: N, description: MR damper force on the first floor}
