"""A cart on a straight track, as a pythonfmu co-simulation slave (FMI 2.0).

``pythonfmu build -f cart.py -d .`` makes ``Cart.fmu``. The true dynamics: ``x' = v``,
``m v' = F - k v |v| + W``, with the force F (the input ``F``), an exogenous force W (the
input ``wind``), the mass m (``mass``) and a quadratic drag k (``drag``); RK4 over each
communication step, inputs held, in 4 sub-steps.

The FMU follows another tool's conventions than the walkthrough's ``vessel.py``: its initial
state is not a parameter but the start values of its outputs ``x`` and ``v``
(``initial="exact"``: a master sets them before initialization), and it outputs only the
position and the speed, no acceleration.
"""

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability
from pythonfmu import Real as _Real

OUT, IN, PAR = Fmi2Causality.output, Fmi2Causality.input, Fmi2Causality.parameter
FIXED, CONT, EXACT = Fmi2Variability.fixed, Fmi2Variability.continuous, Fmi2Initial.exact
SUBSTEPS = 4


class Real(_Real):
    """pythonfmu's Real with a unit (pythonfmu 0.7 writes none)."""

    def __init__(self, name, unit, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


class Cart(Fmi2Slave):
    description = "A cart on a track: force in; position and speed out, set as start values"
    author = "lbsc-fmi tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass, self.drag = 10.0, 2.0
        self.F, self.wind = 0.0, 0.0
        self.x, self.v = 0.0, 0.0  # the initial state: the outputs' start values
        for var in (
            Real("mass", "kg", causality=PAR, variability=FIXED),
            Real("drag", "N.s2/m2", causality=PAR, variability=FIXED),
            Real("F", "N", causality=IN, variability=CONT),
            Real("wind", "N", causality=IN, variability=CONT),
            Real("x", "m", causality=OUT, variability=CONT, initial=EXACT),
            Real("v", "m/s", causality=OUT, variability=CONT, initial=EXACT),
        ):  # fmt: skip
            self.register_variable(var, nested=False)

    def to_xml(self, model_options=None):  # what pythonfmu 0.7 leaves out of the XML
        root = super().to_xml(model_options or {})
        units = Element("UnitDefinitions")  # every unit used is defined here
        for unit in sorted({getattr(v, "unit", None) for v in self.vars.values()} - {None}):
            SubElement(units, "Unit", name=unit)
        root.insert(1, units)  # right after <CoSimulation>, as the schema orders them
        return root  # no InitialUnknowns: both outputs are exact, none is calculated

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
        return True
