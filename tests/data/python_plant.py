import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class python_plant(Fmi2Slave):
    """The benchmark's servo-hydraulic plant, Intact w/o d, noise-free, written in Python."""
    author = "rths tests"
    description = "servo-valve, CSI, actuator with force clip, specimen; command cmd_m"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.cmd_m = 0.0
        self.lvdt = 0.0
        self.loadcell = 0.0
        self.register_variable(Real("cmd_m", causality=Fmi2Causality.input))
        self.register_variable(Real("lvdt", causality=Fmi2Causality.output))
        self.register_variable(Real("loadcell", causality=Fmi2Causality.output))
        self.z = [0.0] * 5  # x, v, s_v, s_v', f

    def rates(self, z, y):
        x, v, sv, svd, f = z
        a1b0, a2, a3, b1, b2, me, ke, ze = 2.1283e13, 4.2297e6, 3.3, 425.0, 9.9976e4, 29.13, 1.19e6, 0.0097
        ce = 2 * ze * math.sqrt(ke * me)
        fa = max(-8900.0, min(8900.0, f))
        return [v, (fa - ce * v - ke * x) / me, svd, a1b0 * (y - x) - b1 * svd - b2 * sv, sv - a2 * v - a3 * f]

    def do_step(self, t, h):
        z, y = self.z, self.cmd_m
        k1 = self.rates(z, y)
        k2 = self.rates([a + 0.5 * h * b for a, b in zip(z, k1)], y)
        k3 = self.rates([a + 0.5 * h * b for a, b in zip(z, k2)], y)
        k4 = self.rates([a + h * b for a, b in zip(z, k3)], y)
        self.z = [a + h / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(z, k1, k2, k3, k4)]
        self.lvdt = self.z[0]
        self.loadcell = max(-8900.0, min(8900.0, self.z[4]))
        return True
