"""``lbsc-fmi export controller --runtime native``: the controller as a C binary, no Python.

The FMU runs ``lbsc_fmi/native/controller.c`` over the problem's step kernel (the same C the
compiled core runs through its extension modules) behind the FMI wrappers of
``fmus/LbscController/sources``; its interface is the PythonFMU export's
(:mod:`lbsc_fmi.export.interface`) and its runtime follows the same rules
(:mod:`lbsc_fmi.export.runtime`). What it runs is fixed at export in
``resources/lbsc_native.txt`` (``fmus/LbscController/sources/config.h`` describes the
format): the kernel's constants, the QP's bounds and input cost, and per design parameter
its *roles*, what its value sets in the C controller:

* the controller's own values by name, as :func:`~lbsc_fmi.control.registry.make_controller`
  reads them (``K_eps``, ``rate_max``, ``gp.window``...; ``none`` where this controller does
  not read the value);
* a value the problem passes to its kernel unchanged (``constant:I``: found by changing the
  value and seeing which one constant takes it, e.g. ``design.cbf_alpha1``);
* ``fixed``: a value that changes the controller in another way (the C code cannot recompute
  it); the FMU refuses any other value than the exported one, with a message that says so.

What the native FMU cannot take (a ConfigError naming the way out, ``--runtime python``):
GPAS (sampling-based, NumPy's random generator), a problem without a compiled kernel (a
NumPy problem), a reference input computed by a Python function (kind ``problem``), more
than one controlled input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.config import DesignParameter, apply_design, design_parameters
from lbsc_fmi.export.interface import controller_variables
from lbsc_fmi.export.native_build import CONFIG_FILE, NativeFmu, build_native
from lbsc_fmi.export.native_docs import controller_documentation
from lbsc_fmi.export.prepared import PreparedExport
from lbsc_fmi.plant.fmu_sources import check_version
from lbsc_fmi.plant.toolchain import binary_platform
from lbsc_fmi.record.columns import Layout, ProblemNames
from lbsc_fmi.record.schema import diagnostics_layout

__all__ = [
    "CONFIG_FILE",
    "NATIVE_CONTROLLERS",
    "export_native",
    "native_config",
    "roles",
]

NATIVE_CONTROLLERS = ("lbsc", "lbsc-paper", "lbsc-n", "cbf-clf-qp")
_PYTHON = "export it with --runtime python (PythonFMU)"

_GP_FIELDS = (
    "window",
    "c_delta",
    "signal_variance",
    "length_scale_time",
    "length_scale_velocity",
    "noise_variance",
    "noise_variance_min",
    "length_scale_min",
    "surprise_refit",
    "refit_every",
    "refit_max_iter",
    "sensor_noise_aware",
    "refit_time_limit",
    "refits_per_step",
    "refit_max_evaluations",
    "refit_max_line_search",
)
_GP = {f"design.gp.{f}": f"gp.{f}" for f in _GP_FIELDS}
# the paper's GP (registry.py): sensor_noise_aware forced off
_PAPER_GP = {**_GP, "design.gp.sensor_noise_aware": "none"}
_QP = {"design.clf_row": "clf_row"}
#: What each controller reads by name (lbsc_fmi.control.registry.make_controller).
_BY_NAME: dict[str, dict[str, str]] = {
    "lbsc": {
        "design.K_eps": "K_eps",
        "design.K_eta": "K_eta",
        "design.input_rate_max": "rate_max",
        "design.accel_max": "accel_max",
        "design.decel_max": "decel_max",
        **_QP,
        **_GP,
    },
    "lbsc-paper": {"design.K_eps": "K_eps", "design.K_eta": "K_eta", **_QP, **_PAPER_GP},
    "lbsc-n": {"design.K_equal": "K_eps,K_eta", **_QP, **_PAPER_GP},
    "cbf-clf-qp": {"design.K_eps": "K_eps", "design.K_eta": "K_eta", **_QP},
}
_DIAG_KINDS = {
    "barriers": "barrier",
    "clf": "clf",
    "slack_safety": "slack_safety",
    "slack_stability": "slack_stability",
    "safety_residual": "safety_residual",
    "u_ref": "u_ref",
    "intervention": "intervention",
    "stability_traded": "stability_traded",
    "mu": "mu",
    "sigma": "sigma",
    "qp_status": "qp_status",
    "step_time": "step_time",
    "step_cpu": "step_cpu",
    "qp_time": "qp_time",
}


def export_native(prepared: PreparedExport, fmi_version: int, out: Path) -> Path:
    """The native controller FMU of ``prepared`` at ``out``."""
    text, kernel_dir = native_config(prepared)
    binding, scenario, config = prepared.binding, prepared.scenario, prepared.config
    layout = diagnostics_layout(ProblemNames.of(binding, binding.control_problem(scenario)))
    specs = controller_variables(
        config,
        set(layout.integer),
        design_parameters(scenario.design),
        scenario.coupling == "jacobi",
    )
    description = (
        f"{prepared.description} A native binary: needs nothing but the C library and libm "
        "(see documentation/index.html)."
    )
    platform = binary_platform(check_version(fmi_version))
    spec = NativeFmu(
        kind="controller",
        kernel_dir=kernel_dir,
        specs=specs,
        variables=prepared.variables,
        description=description,
        step_size=float(config.control_period),
        resources={CONFIG_FILE: text},
        documentation=controller_documentation(description, config, platform, fmi_version),
    )
    return build_native(spec, fmi_version, out)


def _started(name: str, scenario: Any, binding: Any) -> Any:
    controller = make_controller(name, scenario, core="compiled")
    controller.start(binding.control_problem(scenario))
    return controller


def _kernel_constants(name: str, scenario: Any, binding: Any) -> tuple[float, ...] | None:
    kernel = getattr(_started(name, scenario, binding), "kernel_", None)
    constants = getattr(kernel, "constants", None)
    return None if constants is None else tuple(float(v) for v in constants())


def _changed_value(p: DesignParameter) -> Any:
    """Another valid value of ``p`` (for finding what it sets)."""
    if p.kind == "Boolean":
        return not p.value
    if p.kind == "Integer":
        return int(p.value) + 1 if p.problem(int(p.value) + 1) is None else int(p.value) - 1
    for candidate in (float(p.value) * 1.25 + 0.125, float(p.value) * 0.8):
        if p.problem(candidate) is None:
            return candidate
    return float(p.value) * 0.999


def roles(prepared: PreparedExport, constants: tuple[float, ...]) -> dict[str, str]:
    """Per design parameter what its value sets in the native controller (module
    docstring): its role by name, a kernel constant that takes its value, ``none`` or
    ``fixed``."""
    scenario, binding, name = prepared.scenario, prepared.binding, prepared.config.controller
    by_name = _BY_NAME[name]
    out: dict[str, str] = {}
    for p in design_parameters(scenario.design):
        own = [] if by_name.get(p.name, "none") == "none" else [by_name[p.name]]
        value = _changed_value(p)
        changed = scenario.replace(design=apply_design(scenario.design, {p.name: value}))
        try:
            probed = (
                None
                if binding.validate_scenario(changed)
                else _kernel_constants(name, changed, binding)
            )
        except ConfigError:
            probed = None
        if probed is None:  # no valid scenario with another value: keep the exported one
            out[p.name] = "fixed"
            continue
        moved = [i for i, (a, b) in enumerate(zip(constants, probed, strict=True)) if a != b]
        if len(moved) > 1 or (moved and probed[moved[0]] != float(value)):
            out[p.name] = "fixed"
            continue
        found = [f"constant:{moved[0]}"] if moved else []
        out[p.name] = ",".join(own + found) or "none"
    return out


def _numbers(values: Any) -> str:
    return " ".join(repr(float(v)) if math.isfinite(float(v)) else "nan" for v in values)


def _reference_values(prepared: PreparedExport, measurements: tuple[str, ...]) -> list[float]:
    from lbsc_fmi.binding.reference import reference_source

    scenario, binding = prepared.scenario, prepared.binding
    problem = binding.control_problem(scenario)
    source = reference_source(scenario, problem, measurements)
    assert source is not None
    y0 = np.array(prepared.config.initial_outputs, dtype=np.float64)
    period = float(scenario.control_period)
    return [float(source.at(k, k * period, y0)[0]) for k in range(scenario.n_steps)]


def native_config(prepared: PreparedExport, *, probe: bool = False) -> tuple[str, Path]:
    """``resources/lbsc_native.txt`` for ``prepared`` and the folder of its problem's kernel
    (``kernel.c``, ``kernel.h``); ConfigError for what the native FMU cannot take (``probe``:
    only that, the text is then empty)."""
    config, binding, scenario = prepared.config, prepared.binding, prepared.scenario
    name = config.controller
    if name not in NATIVE_CONTROLLERS:
        raise ConfigError(
            f"controller {name!r}: the native FMU runs {', '.join(NATIVE_CONTROLLERS)}; {_PYTHON}"
        )
    if len(config.inputs) != 1:
        raise ConfigError(f"problem {binding.name!r}: the native FMU has one input; {_PYTHON}")
    if config.reference == "problem":
        raise ConfigError(
            "reference_input kind 'problem': a Python function of the problem, which the "
            f"native FMU cannot run; give it as a signal or a nominal controller FMU, or {_PYTHON}"
        )
    controller = _started(name, scenario, binding)
    kernel = getattr(controller, "kernel_", None)
    kernel_dir = _kernel_dir(kernel, controller.problem_)
    if kernel is None or kernel_dir is None or not hasattr(kernel, "constants"):
        raise ConfigError(
            f"problem {binding.name!r} has no C step kernel (its rows are NumPy callables): "
            'write it symbolically (lbsc_fmi.symbolic.SymbolicModel, README "Writing a '
            f'problem symbolically") for a native FMU, or {_PYTHON}'
        )
    if probe:
        return "", kernel_dir
    problem = controller.problem_
    constants = tuple(float(v) for v in kernel.constants())
    layout = diagnostics_layout(ProblemNames.of(binding, problem))
    lines = [
        "# lbsc-fmi native controller configuration (fmus/LbscController/sources/config.h)",
        "format 1",
        f"problem {kernel_dir.name}",
        f"controller {name}",
        f"period {float(scenario.control_period)!r}",
        f"measurements {len(config.measurements)}",
        f"reference_inputs {len(config.reference_inputs)}",
        f"initial_outputs {_numbers(config.initial_outputs)}",
        "watched "
        + " ".join(
            "1" if not config.state_outputs or m in config.state_outputs else "0"
            for m in config.measurements
        ),
        f"reference {config.reference}",
        f"error_map {_numbers(problem.error_map.reshape(-1))}",
        f"constants {_numbers(constants)}",
        f"u_min {float(problem.u_min[0])!r}",
        f"u_max {float(problem.u_max[0])!r}",
        f"H {float(controller.H_[0, 0])!r}",
        f"learn {int(controller.learn)}",
        f"jacobi {int(scenario.coupling == 'jacobi')}",
    ]
    noise = getattr(problem, "measurement_noise", None)
    if noise is not None:
        lines.append(f"noise {_numbers(noise)}")
    if config.reference == "signal":
        lines.append(
            f"reference_values {_numbers(_reference_values(prepared, config.measurements))}"
        )
    lines += _diagnostic_lines(layout)
    param_roles = roles(prepared, constants)
    for p in design_parameters(scenario.design):
        low = "nan" if p.min is None else repr(float(p.min))
        high = "nan" if p.max is None else repr(float(p.max))
        lines.append(
            f"param {p.name} {p.kind[0]} {float(p.value)!r} {low} {high} "
            f"{int(p.min_strict)} {int(p.max_strict)} {param_roles[p.name]}"
        )
    return "\n".join(lines) + "\n", kernel_dir


def _diagnostic_lines(layout: Layout) -> list[str]:
    """``diag KIND INDEX`` per diagnostic output, in output order."""
    at: dict[int, str] = {}
    for kind in layout.kinds:
        if kind.source is None:
            continue
        if kind.key not in _DIAG_KINDS:
            raise ConfigError(
                f"diagnostic {kind.key!r}: the native FMU does not compute it; {_PYTHON}"
            )
        where = layout.where[kind.key]
        positions = (
            range(*where.indices(len(layout.names))) if isinstance(where, slice) else [where]
        )
        for ordinal, position in enumerate(positions):
            at[position] = f"diag {_DIAG_KINDS[kind.key]} {ordinal}"
    if sorted(at) != list(range(len(layout.names))):
        raise ConfigError(f"diagnostics {list(layout.names)}: not all known to the native FMU")
    return [at[i] for i in range(len(layout.names))]


def _kernel_dir(kernel: Any, problem: Any) -> Path | None:
    """The folder of the kernel's plain C sources: a symbolic problem's generated kernel
    (``kernel_dir_``), or a built-in problem's (next to its extension module)."""
    if kernel is None:
        return None
    generated = getattr(problem, "kernel_dir_", None)
    if generated is not None:
        return Path(generated)
    module = __import__(type(kernel).__module__, fromlist=["__file__"])
    if module.__file__ is None:
        return None
    folder = Path(module.__file__).parent
    return folder if (folder / "kernel.c").is_file() and (folder / "kernel.h").is_file() else None
