"""``lbsc-fmi export ssp``: the closed loop of a scenario as one SSP 1.0 archive.

Three FMI 2.0 co-simulation FMUs (libcosim and FMPy's SSP runner read FMI 2.0): the plant,
with the scenario's start values baked into it (FMPy ignores ParameterBindings; they are
written too, for every other tool), the exported controller and, when the problem has
exogenous inputs, the scenario source. Wiring: plant measurements -> controller, controller
inputs -> plant, source -> plant exogenous inputs. The controller's diagnostics are declared
as connectors too, so an engine that records connectors (FMPy) records them.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from lbsc_fmi.binding.model import BuiltinFmu, ProblemBinding
from lbsc_fmi.binding.registry import load_problem, plant_fmu
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.bake import bake_start_values
from lbsc_fmi.export.controller import controller_interface, export_controller
from lbsc_fmi.export.source import export_source
from lbsc_fmi.export.ssp import SspComponent, SspConnection, connectors_of, write_ssp
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["LOOP_COMPONENTS", "LoopExport", "export_loop"]

#: The component names in every exported loop.
LOOP_COMPONENTS = ("source", "plant", "controller")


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
) -> LoopExport:
    """Write the closed loop of ``scenario`` (default: the problem's) under ``controller`` as
    an SSP archive ``out``."""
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
            binding, controller, work / "controller.fmu", scenario=scenario, fmi_version=2
        )
        measured, inputs = binding.measurement_names, binding.input_names
        exogenous = binding.exogenous_names
        components = []
        connections = []
        if exogenous:
            source = export_source(binding, work / "source.fmu", scenario=scenario)
            components.append(SspComponent("source", source, connectors_of(source, exogenous)))
            connections += [SspConnection("source", e, "plant", e) for e in exogenous]
        plant_connectors = connectors_of(plant, (*measured, *inputs, *exogenous))
        components.append(SspComponent("plant", plant, plant_connectors, parameters=start))
        diagnostics = controller_interface(binding, scenario)
        components.append(
            SspComponent(
                "controller", control, connectors_of(control, (*measured, *inputs, *diagnostics))
            )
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
