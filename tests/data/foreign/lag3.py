from pythonfmu3 import Boolean, DefaultExperiment, Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Float64, \
    Int32, String


class lag3(Fmi3Slave):
    """The first-order lag of lag.py, exported by pythonfmu3 as an FMI 3.0 co-simulation FMU: direct
    feedthrough, Int32 and Boolean outputs, a String parameter, and an end by terminateSimulation once the
    time reaches stop_at (the step that asks is not done).
    x' = (u + bias - x) / T (explicit Euler over the communication step), y = x + d u; x starts at x0 + u(0)."""
    author = "rths tests"
    description = "first-order lag, direct feedthrough d, exported by pythonfmu3"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1 / 256)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.u, self.x, self.T, self.d, self.bias, self.x0, self.stop_at = 0.0, 0.0, 0.0, 0.1, 0.5, 0.0, \
            0.0, 1e9
        self.steps, self.label = 0, "none"
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        self.register_variable(Float64("u", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, getter=lambda: self.x + self.d * self.u))
        self.register_variable(Int32("steps", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        self.register_variable(Boolean("above", causality=Fmi3Causality.output, variability=Fmi3Variability.discrete,
                                       getter=lambda: self.x > self.x0))
        self.register_variable(Int32("label_length", causality=Fmi3Causality.output,
                                     variability=Fmi3Variability.discrete, getter=lambda: len(self.label)))
        for name in ("T", "d", "bias", "x0", "stop_at"):
            self.register_variable(Float64(name, causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                                           start=getattr(self, name)))
        self.register_variable(String("label", causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                                      start="none"))

    def exit_initialization_mode(self):
        self.x = self.x0 + self.u

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.stop_at + 1e-12:
            return Fmi3StepResult(terminateSimulation=True)
        self.x += step_size * (self.u + self.bias - self.x) / self.T
        self.steps += 1
        self.time = current_time + step_size
        return True
