name: faulty
description: A test model that fails on purpose at t_fault, in the way `fault` says.
variables:
  - {name: fault, type: Integer, causality: parameter, start: 0, min: 0, max: 8, description: "0 none, 1 NaN output, 2 crash the process, 3 fmi2Error, 4 fmi2Fatal, 5 SIGTERM once, 6 refuse the parameters at initialisation, 7 exit(3), 8 SIGTERM and hang in fmi2DoStep"}
  - {name: t_fault, causality: parameter, unit: s, start: 0.5, description: when}
  - {name: u, causality: input, start: 0, optional: true, description: an input}
  - {name: y, causality: output, description: "the time, or NaN"}
  - {name: signalled, causality: local, start: 0, description: "1 once fault 5 raised its signal"}
