"""``lbsc-fmi export ssp``: the closed loop of a scenario as one SSP 1.0 archive.

FMI 2.0 co-simulation FMUs (libcosim and FMPy's SSP runner read FMI 2.0): the plant, with
the scenario's start values baked into it (FMPy ignores ParameterBindings; they are written
too, for every other tool), the exported controller, when the problem has exogenous inputs
the scenario source and, when the scenario's reference input is a nominal controller FMU
(``[reference_input] kind = "fmu"``), that FMU as it is (component ``nominal``, the
scenario's ``parameters`` as its ParameterBinding). Wiring: plant measurements ->
controller, controller inputs -> plant, source -> plant exogenous inputs; with a nominal
controller also plant measurements -> nominal inputs (per ``inputs``) and nominal outputs ->
the controller's ``reference_<input>`` (per ``outputs``). The controller's diagnostics are
declared as connectors too, so an engine that records connectors (FMPy) records them.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from lbsc_fmi.binding.model import BuiltinFmu, ProblemBinding
from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.bake import bake_start_values
from lbsc_fmi.export.controller import controller_interface, export_controller, reference_inputs
from lbsc_fmi.export.source import export_source
from lbsc_fmi.export.ssp import SspComponent, SspConnection, connectors_of, write_ssp
from lbsc_fmi.plant.fmu_file import read_fmu
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.reference import ReferenceInput

__all__ = ["LOOP_COMPONENTS", "NOMINAL", "LoopExport", "export_loop"]

#: The component names an exported loop uses (those it needs, in this order).
LOOP_COMPONENTS = ("source", "plant", "nominal", "controller")
#: The nominal controller's component.
NOMINAL = "nominal"


@dataclass(frozen=True)
class LoopExport:
    """What :func:`export_loop` wrote."""

    path: Path
    step_size: float
    stop_time: float
    components: tuple[str, ...]
    baked: bool  # the plant's start values are in the plant FMU itself


def export_loop(
    problem: ProblemBinding | str | None,
    controller: str,
    out: str | Path,
    *,
    scenario: ScenarioBase | None = None,
    runtime: str | None = None,
) -> LoopExport:
    """Write the closed loop of ``scenario`` (default: the problem's) under ``controller`` as
    an SSP archive ``out``. ``runtime``: the controller's (``native``, ``python``; None:
    native where it applies, :func:`~lbsc_fmi.export.controller.export_controller`); the
    scenario source is native unless ``runtime`` is ``python``."""
    binding = load_problem(problem)
    if scenario is None:
        scenario = binding.load_scenario()
    out = Path(out)
    if out.suffix != ".ssp":
        raise ConfigError(f"--out: an SSP archive's name ends in .ssp, got {str(out)!r}")
    start = {k: float(v) for k, v in binding.start_values(scenario).items()}
    # libcosim and FMPy's SSP runner are Jacobi: the controller learns against the input the
    # plant really ran with, the decision of the step before
    scenario = scenario.replace(coupling="jacobi")
    with tempfile.TemporaryDirectory(prefix="lbsc-loop-") as tmp:
        work = Path(tmp)
        plant = plant_fmu(binding, 2)
        baked = isinstance(binding.fmu, BuiltinFmu)
        if baked:  # a user's FMU cannot be assumed to read baked start values
            plant = bake_start_values(plant, start, work / "plant.fmu")
        control = export_controller(
            binding,
            controller,
            work / "controller.fmu",
            scenario=scenario,
            fmi_version=2,
            runtime=runtime,
        )
        measured, inputs = binding.measurement_names, binding.input_names
        exogenous = binding.exogenous_names
        components = []
        connections = []
        if exogenous:
            source = export_source(
                binding,
                work / "source.fmu",
                scenario=scenario,
                runtime="python" if runtime == "python" else "native",
            )
            components.append(SspComponent("source", source, connectors_of(source, exogenous)))
            connections += [SspConnection("source", e, "plant", e) for e in exogenous]
        plant_connectors = connectors_of(plant, (*measured, *inputs, *exogenous))
        components.append(SspComponent("plant", plant, plant_connectors, parameters=start))
        references = reference_inputs(binding, scenario)
        spec = scenario.reference_input
        if references:
            assert spec is not None
            component, wires = _nominal(spec, inputs, references)
            components.append(component)
            connections += wires
        diagnostics = controller_interface(binding, scenario)
        controller_connectors = (*measured, *references, *inputs, *diagnostics)
        components.append(
            SspComponent("controller", control, connectors_of(control, controller_connectors))
        )
        connections += [SspConnection("plant", m, "controller", m) for m in measured]
        connections += [SspConnection("controller", u, "plant", u) for u in inputs]
        write_ssp(
            out,
            name=f"lbsc_{binding.name}_{controller}".replace("-", "_"),
            components=components,
            connections=connections,
            step_size=float(scenario.control_period),
            stop_time=float(scenario.duration),
            description=(
                f"lbsc-fmi closed loop: problem {binding.name!r}, controller {controller!r}, "
                f"scenario {scenario.name!r}"
            ),
        )
    return LoopExport(
        path=out,
        step_size=float(scenario.control_period),
        stop_time=float(scenario.duration),
        components=tuple(c.name for c in components),
        baked=baked,
    )


def _nominal(
    spec: ReferenceInput, inputs: tuple[str, ...], references: tuple[str, ...]
) -> tuple[SspComponent, list[SspConnection]]:
    """The nominal controller FMU as a component, and its wires: plant measurements -> its
    inputs, its outputs -> the controller's reference inputs."""
    assert spec.path is not None
    path = Path(spec.path)
    version = read_fmu(path).fmi_version
    if version != "2.0":
        raise ConfigError(
            f"reference_input.path: {path} is an FMI {version} FMU; an exported loop holds FMI "
            "2.0 co-simulation FMUs only (libcosim and FMPy's SSP runner read no other)"
        )
    outputs = tuple(dict.fromkeys(spec.outputs[u] for u in inputs))  # one may feed several
    connectors = connectors_of(path, (*spec.inputs, *outputs))
    parameters = {name: float(value) for name, value in spec.parameters.items()}
    component = SspComponent(NOMINAL, path, connectors, parameters=parameters)
    wires = [SspConnection("plant", m, NOMINAL, name) for name, m in spec.inputs.items()]
    wires += [
        SspConnection(NOMINAL, spec.outputs[u], "controller", ref)
        for u, ref in zip(inputs, references, strict=True)
    ]
    return component, wires
