from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class lag(Fmi2Slave):
    """First-order lag with direct feedthrough, as other tools export it: outputs declared without
    dependencies, no input interpolation, no state get/set, a DefaultExperiment tolerance.
    x' = (u + bias - x) / T (explicit Euler over the communication step), y = x + d u; the state starts at
    x0 + u(0), so the t = 0 input must be set in initialisation mode."""
    author = "rths tests"
    description = "first-order lag, direct feedthrough d, exported by pythonfmu"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1 / 256, tolerance=1e-7)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.x, self.T, self.d, self.bias, self.x0 = 0.0, 0.0, 0.1, 0.5, 0.0, 0.0
        self.tolerance_seen, self.steps, self.label = -1.0, 0, "none"
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.x + self.d * self.u))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output,
                                                variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("above", causality=Fmi2Causality.output,
                                                variability=Fmi2Variability.discrete, getter=lambda: self.x > self.x0))
        self.register_variable(Real("tolerance_seen", causality=Fmi2Causality.output))
        for name in ("T", "d", "bias", "x0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(String("label", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.tolerance_seen = -1.0 if tolerance is None else tolerance

    def exit_initialization_mode(self):
        self.x = self.x0 + self.u

    def do_step(self, current_time, step_size):
        self.x += step_size * (self.u + self.bias - self.x) / self.T
        self.steps += 1
        return True
