"""``lbsc-fmi export ssp``'s scenario source: a scenario's exogenous signals as an FMU.

The signals are computed by the problem's binding from the scenario file at export time
(exactly the per-step values the native master sets) and stored in the FMU; the FMU holds
value k over [t_k, t_k+1): in initialization mode and after a step that ends at t_k its
outputs are the values of step k, so the plant runs step k with them in a Jacobi engine
(libcosim) as in a Gauss-Seidel one. After the last step it holds the last value.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.build import PythonFmu, VariableInfo, build_python_fmu
from lbsc_fmi.export.config import FORMAT, read_document
from lbsc_fmi.export.glue import Port
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["SourceRuntime", "SourceTable", "export_source"]

SOURCE_FILE = "lbsc_source.json"


@dataclass(frozen=True)
class SourceTable:
    """The exogenous inputs of every step of a scenario."""

    names: tuple[str, ...]
    units: tuple[str | None, ...]
    period: float
    values: tuple[tuple[float, ...], ...]  # (steps, signals)
    scenario: str
    format: int = FORMAT

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self))

    @classmethod
    def read(cls, path: Path) -> SourceTable:
        data = read_document(path, "source table")
        return cls(
            names=tuple(data["names"]),
            units=tuple(data["units"]),
            period=float(data["period"]),
            values=tuple(tuple(row) for row in data["values"]),
            scenario=str(data["scenario"]),
        )


class SourceRuntime:
    """Holds the table's row for the current time."""

    def __init__(self, resources: str | Path) -> None:
        self.table = SourceTable.read(Path(resources) / SOURCE_FILE)
        self.values = np.array(self.table.values, dtype=float).reshape(-1, len(self.table.names))
        self.start_time = 0.0
        self.row = 0

    def ports(self) -> list[Port]:
        return [
            Port(
                name,
                "output",
                "Real",
                get=functools.partial(self._value, j),
                description=f"exogenous input {name} of scenario {self.table.scenario!r}",
            )
            for j, name in enumerate(self.table.names)
        ]

    def _value(self, j: int) -> float:
        return float(self.values[self.row, j])

    def setup(self, start_time: float) -> None:
        self.start_time = float(start_time)

    def enter_initialization(self) -> None:
        self.row = 0

    def exit_initialization(self) -> None:
        self.row = 0

    def do_step(self, current_time: float, step_size: float) -> None:
        end = (current_time + step_size - self.start_time) / self.table.period
        # the row of the interval the new time starts; a time within 1e-6 periods of a
        # sample instant is that instant (the importer's float time)
        k = math.floor(end + 1e-6)
        self.row = min(max(k, 0), len(self.values) - 1)


def export_source(
    problem: ProblemBinding | str | None,
    out: str | Path,
    *,
    scenario: ScenarioBase | None = None,
    fmi_version: int = 2,
    runtime: str = "native",
) -> Path:
    """The scenario's exogenous signals as a co-simulation FMU at ``out``: ``runtime``
    ``native`` (a C binary that needs nothing but libm; the default) or ``python``
    (PythonFMU)."""
    if runtime not in ("native", "python"):
        raise ConfigError(f"runtime: {runtime!r} is not one of native, python")
    binding = load_problem(problem)
    if scenario is None:
        scenario = binding.load_scenario()
    if not binding.exogenous:
        raise ConfigError(f"problem {binding.name!r} has no exogenous inputs: no source to export")
    exo = binding.exogenous_inputs(scenario)
    table = SourceTable(
        names=tuple(exo.names),
        units=tuple(v.unit for v in binding.exogenous),
        period=float(scenario.control_period),
        values=tuple(tuple(float(v) for v in row) for row in exo.values),
        scenario=scenario.name,
    )
    description = (
        f"The exogenous inputs of scenario {scenario.name!r} of the lbsc-fmi problem "
        f"{binding.name!r}, one value per {scenario.control_period} s step."
    )
    variables = {n: VariableInfo(u) for n, u in zip(table.names, table.units, strict=True)}
    if runtime == "native":
        return _native_source(table, description, variables, fmi_version, Path(out))
    spec = PythonFmu(
        kind="source",
        runtime="lbsc_fmi.export.source:SourceRuntime",
        description=description,
        resources={SOURCE_FILE: table.to_json()},
        documentation={"index.html": _documentation(table)},
        variables=variables,
    )
    return build_python_fmu(spec, fmi_version, Path(out))


def _native_source(
    table: SourceTable,
    description: str,
    variables: dict[str, VariableInfo],
    fmi_version: int,
    out: Path,
) -> Path:
    """The source as a native FMU: the table in resources/lbsc_source.txt
    (fmus/LbscController/sources/source_runtime.c)."""
    from lbsc_fmi.export.interface import VariableSpec
    from lbsc_fmi.export.native_build import SOURCE_TABLE, NativeFmu, build_native
    from lbsc_fmi.export.native_docs import source_documentation
    from lbsc_fmi.plant.fmu_sources import check_version
    from lbsc_fmi.plant.toolchain import binary_platform

    rows = [" ".join(repr(float(v)) for v in row) for row in table.values]
    text = (
        f"format 1\nperiod {table.period!r}\nsignals {len(table.names)}\n"
        f"steps {len(table.values)}\nvalues\n" + "\n".join(rows) + "\n"
    )
    specs = [
        VariableSpec(
            name,
            "output",
            j,
            "output",
            "Real",
            None,
            f"exogenous input {name} of scenario {table.scenario!r}",
        )
        for j, name in enumerate(table.names)
    ]
    platform = binary_platform(check_version(fmi_version))
    spec = NativeFmu(
        kind="source",
        kernel_dir=None,
        specs=specs,
        variables=variables,
        description=description,
        step_size=table.period,
        resources={SOURCE_TABLE: text},
        documentation=source_documentation(
            table.scenario, table.names, table.period, len(table.values), platform, fmi_version
        ),
    )
    return build_native(spec, fmi_version, out)


def _documentation(table: SourceTable) -> str:
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<title>lbsc-fmi scenario source</title></head><body>"
        f"<h1>Scenario source: {table.scenario}</h1><p>Outputs {', '.join(table.names)}, "
        f"held constant over each {table.period} s step ({len(table.values)} steps). Built "
        "with PythonFMU: it runs in a Python environment with lbsc-fmi installed (see the "
        "controller FMU's documentation for C masters).</p></body></html>"
    )
