"""A boat on a straight channel, as a pythonfmu co-simulation slave (FMI 2.0).

``pythonfmu build -f vessel.py -d .`` makes ``Vessel.fmu`` (named after the class). The true
dynamics: ``m v' = T - k (v - c) |v - c| + W``, ``x' = v``, with the thrust T (the input
``cmd.thrust_N``), the water current c (``env.current_mps``), a wind force W (``env.wind_N``)
and the quadratic hull drag k (``hull.drag_Nspm2``); RK4 over each communication step, inputs
held, in ``Vessel.substeps`` steps. Variable names are pythonfmu's structured names.
"""

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer
from pythonfmu import Real as _Real

OUT, IN, PAR = Fmi2Causality.output, Fmi2Causality.input, Fmi2Causality.parameter
FIXED, CONT = Fmi2Variability.fixed, Fmi2Variability.continuous


class Real(_Real):
    """pythonfmu's Real with a unit (pythonfmu 0.7 writes none)."""

    def __init__(self, name, unit, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


class Vessel(Fmi2Slave):
    description = "A boat on a channel: thrust in; position, speed, acceleration out"
    author = "lbsc-fmi walkthrough"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass_kg, self.drag_Nspm2 = 400.0, 60.0  # the true boat: a fouled hull
        self.pos0_m, self.spd0_mps, self.substeps = 0.0, 0.0, 4
        self.thrust_N, self.current_mps, self.wind_N = 0.0, 0.0, 0.0
        self.pos_m, self.spd_mps = 0.0, 0.0
        for var in (
            Real("hull.mass_kg", "kg", causality=PAR, variability=FIXED),
            Real("hull.drag_Nspm2", "N.s2/m2", causality=PAR, variability=FIXED),
            Real("Vessel.pos0_m", "m", causality=PAR, variability=FIXED),
            Real("Vessel.spd0_mps", "m/s", causality=PAR, variability=FIXED),
            Integer("Vessel.substeps", causality=PAR, variability=FIXED),
            Real("cmd.thrust_N", "N", causality=IN, variability=CONT),
            Real("env.current_mps", "m/s", causality=IN, variability=CONT),
            Real("env.wind_N", "N", causality=IN, variability=CONT),
            Real("Vessel.pos_m", "m", causality=OUT, variability=CONT),
            Real("Vessel.spd_mps", "m/s", causality=OUT, variability=CONT),
            Real("Vessel.acc_mps2", "m/s2", causality=OUT, variability=CONT,
                 getter=lambda: self.accel(self.spd_mps)),
            Real("Vessel.drag_N", "N", causality=OUT, variability=CONT,
                 getter=lambda: self.drag(self.spd_mps)),
        ):  # fmt: skip
            self.register_variable(var, nested=False)  # attributes by the names' last part

    def to_xml(self, model_options=None):  # what pythonfmu 0.7 leaves out of the XML
        root = super().to_xml(model_options or {})
        units = Element("UnitDefinitions")  # every unit used is defined here
        for unit in sorted({getattr(v, "unit", None) for v in self.vars.values()} - {None}):
            SubElement(units, "Unit", name=unit)
        root.insert(1, units)  # right after <CoSimulation>, as the schema orders them
        initial = SubElement(root.find("ModelStructure"), "InitialUnknowns")
        for unknown in root.find("ModelStructure/Outputs"):  # outputs are calculated
            SubElement(initial, "Unknown", index=unknown.get("index"))
        return root

    def drag(self, v):
        rel = v - self.current_mps
        return self.drag_Nspm2 * rel * abs(rel)

    def accel(self, v):
        return (self.thrust_N - self.drag(v) + self.wind_N) / self.mass_kg

    def exit_initialization_mode(self):
        self.pos_m, self.spd_mps = self.pos0_m, self.spd0_mps

    def do_step(self, current_time, step_size):
        h = step_size / self.substeps
        x, v = self.pos_m, self.spd_mps
        for _ in range(self.substeps):
            a1 = self.accel(v)
            a2 = self.accel(v + 0.5 * h * a1)
            a3 = self.accel(v + 0.5 * h * a2)
            a4 = self.accel(v + h * a3)
            x += h / 6 * (v + 2 * (v + 0.5 * h * a1) + 2 * (v + 0.5 * h * a2) + (v + h * a3))
            v += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        self.pos_m, self.spd_mps = x, v
        return True
