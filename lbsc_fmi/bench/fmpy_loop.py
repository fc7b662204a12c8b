"""An exported SSP loop stepped through FMPy's FMU classes (``FMU2Slave``): FMPy's FMI layer
with the loop an integrator writes around it, for ``bench engines``.

The step semantics are those of FMPy's SSP runner (``fmpy.ssp.simulation.simulate_ssp``):
every connector starts at 0; each step, every component in the SSD's order takes its inputs'
current values (an unconnected input: 0), steps, and its outputs are read; then every
connection copies its start's value to its end; the time advances by adding the step. What
differs is the bookkeeping: one ``setReal`` and one ``getReal`` per component and step over
the connected variables only, where the runner makes one ctypes call per connector
(connected or not) and step. So this loop's decisions are the runner's, bit for bit
(``bench engines`` prints the largest difference), and its cost is the FMUs' plus what FMPy's
FMI layer costs per call.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi.errors import ConfigError

__all__ = ["fmpy_fmu_loop"]


def _real(component: Any, name: str) -> int:
    variable = component.variables[name]
    if variable.type != "Real":
        raise ConfigError(
            f"{component.name}.{name}: the FMPy loop connects Real variables only, "
            f"got {variable.type}"
        )
    return int(variable.valueReference)


def fmpy_fmu_loop(ssp: Path, n: int, h: float, watch: tuple[str, str]) -> tuple[float, Any]:
    """(microseconds per step, the ``watch`` = (component, output) values after each step)
    of ``n`` steps of ``h`` seconds."""
    from fmpy import extract
    from fmpy.ssp.simulation import free_fmu, instantiate_fmu
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    ssd = read_ssd(str(ssp))
    components = find_components(ssd.system)
    connections = get_connections(ssd.system)
    unzipped = extract(str(ssp))
    made: list[Any] = []
    try:
        for component in components:
            instantiate_fmu(component, unzipped, 0.0, None, None)
            made.append(component)
        index = {id(c): i for i, c in enumerate(components)}
        # per component: the value references of its connected inputs and read outputs, and
        # where each sits in the value table (one slot per connection start)
        slots: dict[tuple[int, str], int] = {}
        for start, _ in connections:
            slots.setdefault((id(start.parent), start.name), len(slots))
        watched = (id(next(c for c in components if c.name == watch[0])), watch[1])
        slots.setdefault(watched, len(slots))
        inputs: list[list[tuple[int, int]]] = [[] for _ in components]
        outputs: list[list[tuple[int, int]]] = [[] for _ in components]
        zero = len(slots)  # the runner sets an unconnected input to 0 every step
        fed = {(id(end.parent), end.name): start for start, end in connections}
        for i, component in enumerate(components):
            for connector in component.connectors:
                if connector.kind != "input":
                    continue
                start = fed.get((id(component), connector.name))
                slot = zero if start is None else slots[(id(start.parent), start.name)]
                inputs[i].append((_real(component, connector.name), slot))
        for (owner, name), slot in slots.items():
            component = components[index[owner]]
            outputs[index[owner]].append((_real(component, name), slot))
        plan = [
            (
                c.fmu,
                [vr for vr, _ in inputs[i]],
                [s for _, s in inputs[i]],
                [vr for vr, _ in outputs[i]],
                [s for _, s in outputs[i]],
            )
            for i, c in enumerate(components)
        ]
        values = [0.0] * (len(slots) + 1)
        seen = np.empty(n)
        at = slots[watched]
        now = 0.0
        t0 = time.perf_counter()
        for k in range(n):
            current = list(values)  # what the connections carried at the step's start
            for fmu, in_vrs, in_slots, out_vrs, out_slots in plan:
                if in_vrs:
                    fmu.setReal(in_vrs, [current[s] for s in in_slots])
                fmu.doStep(currentCommunicationPoint=now, communicationStepSize=h)
                if out_vrs:
                    for s, v in zip(out_slots, fmu.getReal(out_vrs), strict=True):
                        values[s] = v
            seen[k] = values[at]
            now += h
        elapsed = time.perf_counter() - t0
    finally:
        for component in made:
            free_fmu(component)
        shutil.rmtree(unzipped, ignore_errors=True)
    return elapsed / n * 1e6, seen
