# Sudden damage of the first-story specimen (the seed paper's Damaged w/ d structure), shared by the plant and the reference structure.
- {name: damage, causality: parameter, type: Boolean, start: false, description: "specimen damaged at t_damage: k_e, c_e to damage_factor, damper off"}
- {name: t_damage, causality: parameter, unit: s, start: 14.0, description: time of the damage}
- {name: damage_factor, causality: parameter, start: 0.1, min: 0, max: 1, description: remaining fraction of specimen stiffness and damping}
- {name: damaged, causality: output, type: Boolean, variability: discrete, description: the damage has happened}
