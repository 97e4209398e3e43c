"""The one communication step constant of the package (a leaf module: fmus/ and orchestrator/ import it)."""

TAU = 1.0 / 4096.0  # s: the benchmark's step, the default of every scenario and of every built FMU
