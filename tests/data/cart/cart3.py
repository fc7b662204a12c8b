"""The cart of ``cart.py`` as a pythonfmu3 co-simulation slave (FMI 3.0).

``python -m pythonfmu3 build -f cart3.py -d .`` makes ``Cart3.fmu``. The same dynamics,
variables and start values as ``Cart.fmu``; as FMI 3.0 tools write them, ``x`` and ``v`` are
also declared continuous states (``der(x)`` and ``der(v)``, locals, in the model structure).
"""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability, Unit

OUT, IN, PAR = Fmi3Causality.output, Fmi3Causality.input, Fmi3Causality.parameter
LOCAL, TIME = Fmi3Causality.local, Fmi3Causality.independent
FIXED, CONT, EXACT = Fmi3Variability.fixed, Fmi3Variability.continuous, Fmi3Initial.exact
SUBSTEPS = 4


class Cart3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = (
            "A cart on a track: force in; position and speed out, set as start values"
        )
        self.author = "lbsc-fmi tests"
        self.time, self.mass, self.drag = 0.0, 10.0, 2.0
        self.F, self.wind = 0.0, 0.0
        self.x, self.v = 0.0, 0.0  # the initial state: the outputs' start values
        self.register_units([Unit(u) for u in ("N", "N.s2/m2", "kg", "m", "m/s", "m/s2")])
        self.register_variable(Float64("time", causality=TIME, variability=CONT))
        for var in (
            Float64("mass", unit="kg", causality=PAR, variability=FIXED),
            Float64("drag", unit="N.s2/m2", causality=PAR, variability=FIXED),
            Float64("F", unit="N", causality=IN, variability=CONT),
            Float64("wind", unit="N", causality=IN, variability=CONT),
            Float64("x", unit="m", causality=OUT, variability=CONT, initial=EXACT),
            Float64("v", unit="m/s", causality=OUT, variability=CONT, initial=EXACT),
        ):  # fmt: skip
            self.register_variable(var, nested=False)
        x_ref, v_ref = 5, 6  # the value references of x and v (registered in this order)
        self.register_variable(
            Float64("der(x)", unit="m/s", causality=LOCAL, variability=CONT, derivative=x_ref,
                    getter=lambda: self.v),
            nested=False,
        )  # fmt: skip
        self.register_variable(
            Float64("der(v)", unit="m/s2", causality=LOCAL, variability=CONT, derivative=v_ref,
                    getter=lambda: self.accel(self.v)),
            nested=False,
        )  # fmt: skip

    def accel(self, v):
        return (self.F - self.drag * v * abs(v) + self.wind) / self.mass

    def do_step(self, current_time, step_size):
        h = step_size / SUBSTEPS
        x, v = self.x, self.v
        for _ in range(SUBSTEPS):
            a1 = self.accel(v)
            a2 = self.accel(v + 0.5 * h * a1)
            a3 = self.accel(v + 0.5 * h * a2)
            a4 = self.accel(v + h * a3)
            x += h / 6 * (v + 2 * (v + 0.5 * h * a1) + 2 * (v + 0.5 * h * a2) + (v + h * a3))
            v += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        self.x, self.v = x, v
        self.time = current_time + step_size
        return True
