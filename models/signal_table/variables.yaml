name: signal_table
description: >-
  An excitation as an FMU: plays the table resources/signal.csv (time, value, slope), piecewise linear with
  the given slope, and provides its first derivative. Made by `rths export-ssp` for a record, a chirp or any
  excitation of a scenario.
max_output_derivative_order: 1
variables:
  - {name: y, causality: output, description: "the signal: value_k + slope_k (t - t_k) on [t_k, t_k+1)"}
  - {name: rows, type: Integer, causality: output, start: 0, description: rows of the table that was read}
