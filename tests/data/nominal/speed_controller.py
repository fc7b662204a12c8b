"""A driver's cruise control as a pythonfmu co-simulation FMU (FMI 2.0): the user's own
nominal controller that lbsc filters (tests/test_nominal_fmu.py).

``pythonfmu build -f speed_controller.py -d .`` makes ``SpeedController.fmu``. It holds the set
speed with a proportional law on top of the believed rolling resistance,
``F = f0 + f1 v + f2 v^2 + m kp (v_set - v)``, clipped to the force bounds; it knows nothing of
the car ahead. The output is a function of the input (direct feedthrough): read after the
input is set, it is the command for that input.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

IN, OUT, PAR = Fmi2Causality.input, Fmi2Causality.output, Fmi2Causality.parameter
CONT, FIXED = Fmi2Variability.continuous, Fmi2Variability.fixed


class SpeedController(Fmi2Slave):
    description = "Cruise control: F = F_r(v) + m kp (v_set - v), no knowledge of the lead car"
    author = "lbsc-fmi tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v_set, self.kp, self.mass = 24.0, 0.8, 1650.0
        self.f0, self.f1, self.f2, self.f_max = 0.1, 5.0, 0.25, 4855.95
        self.speed = 0.0
        for name in ("v_set", "kp", "mass", "f0", "f1", "f2", "f_max"):
            self.register_variable(Real(name, causality=PAR, variability=FIXED))
        self.register_variable(Real("speed", causality=IN, variability=CONT))
        self.register_variable(
            Real("force", causality=OUT, variability=CONT, getter=lambda: self.command())
        )

    def command(self):
        v = self.speed
        force = self.f0 + self.f1 * v + self.f2 * v * v + self.mass * self.kp * (self.v_set - v)
        return min(max(force, -self.f_max), self.f_max)

    def do_step(self, current_time, step_size):
        return True
