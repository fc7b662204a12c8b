"""``lbsc-fmi export controller``: any registered controller on any bound problem as an FMU.

The FMU's inputs are the binding's measurements (start values: the plant's initial outputs
for the scenario) and, when the scenario's reference input is a nominal controller FMU, one
``reference_<input>`` per controlled input; its outputs the controlled inputs and, as
diagnostics, the record columns the controller computes (each barrier value, V, the slacks,
the safety residual, u_ref and the intervention per input, the GP mean and sigma per learned
channel, the QP status, the step's compute times: exactly
:attr:`RecordSchema.diagnostics <lbsc_fmi.record.schema.RecordSchema>`); its parameters are
the scenario's controller design values. See :mod:`lbsc_fmi.export.runtime` for when it
decides and where u_ref comes from.
"""

from __future__ import annotations

import html
import sys
from pathlib import Path

from lbsc_fmi.binding.model import FmuFiles, ProblemBinding
from lbsc_fmi.binding.registry import BUILTIN_PROBLEMS, load_problem, plant_fmu
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.build import PythonFmu, VariableInfo, build_python_fmu, requirements
from lbsc_fmi.export.config import CONFIG_FILE, ControllerExport, design_parameters, unique
from lbsc_fmi.export.prepared import PreparedExport
from lbsc_fmi.export.runtime import reference_input_names
from lbsc_fmi.plant.fmu_file import read_fmu
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.files import scenario_to_dict

__all__ = [
    "RUNTIMES",
    "PreparedExport",
    "build_export",
    "controller_interface",
    "default_runtime",
    "export_controller",
    "prepare_export",
    "reference_inputs",
]

#: How an exported controller runs: a native C binary, or PythonFMU (embeds Python).
RUNTIMES = ("native", "python")

_PROBLEM_FILE = "lbsc_problem.py"


def controller_interface(binding: ProblemBinding, scenario: ScenarioBase) -> tuple[str, ...]:
    """The diagnostic outputs of the problem's controller FMU, in FMU order: the record's
    diagnostic columns (:class:`~lbsc_fmi.record.schema.RecordSchema`)."""
    return RecordSchema.of(binding, binding.control_problem(scenario)).diagnostics.names


def reference_inputs(binding: ProblemBinding, scenario: ScenarioBase) -> tuple[str, ...]:
    """The controller FMU's reference inputs: one per controlled input when the scenario's
    reference input is a nominal controller FMU, none otherwise."""
    spec = scenario.reference_input
    if spec is None or spec.kind != "fmu":
        return ()
    return reference_input_names(tuple(binding.input_names))


def export_controller(
    problem: ProblemBinding | str | None,
    controller: str,
    out: str | Path,
    *,
    scenario: ScenarioBase | None = None,
    fmi_version: int = 2,
    runtime: str | None = None,
) -> Path:
    """Build ``controller`` for ``problem`` (its default scenario unless given) as a
    co-simulation FMU at ``out``; returns the path. ``runtime``: ``native`` (a C binary, no
    Python at run time: :mod:`lbsc_fmi.export.native`), ``python`` (PythonFMU) or None:
    native where it applies (:func:`default_runtime`)."""
    if runtime is not None and runtime not in RUNTIMES:
        raise ConfigError(f"runtime: {runtime!r} is not one of {', '.join(RUNTIMES)}")
    prepared = prepare_export(problem, controller, out, scenario)
    return build_export(prepared, runtime or default_runtime(prepared), fmi_version, Path(out))


def build_export(prepared: PreparedExport, runtime: str, fmi_version: int, out: Path) -> Path:
    """The FMU of a :func:`prepare_export`, with ``runtime`` (``native`` or ``python``)."""
    if runtime not in RUNTIMES:
        raise ConfigError(f"runtime: {runtime!r} is not one of {', '.join(RUNTIMES)}")
    if runtime == "native":
        from lbsc_fmi.export.native import export_native

        return export_native(prepared, fmi_version, out)
    config = prepared.config
    resources = dict(prepared.resources)
    resources[CONFIG_FILE] = config.to_json()
    fmu = PythonFmu(
        kind="controller",
        runtime="lbsc_fmi.export.runtime:ControllerRuntime",
        description=prepared.description,
        resources=resources,
        documentation={"index.html": documentation(prepared.description, config)},
        variables=prepared.variables,
    )
    return build_python_fmu(fmu, fmi_version, out)


def default_runtime(prepared: PreparedExport, *, say: bool = False) -> str:
    """``native`` when the native FMU can take the export, else ``python`` (with ``say``:
    after printing why to stderr)."""
    from lbsc_fmi.export.native import native_config

    try:
        native_config(prepared, probe=True)
    except ConfigError as exc:
        if say:
            print(f"lbsc-fmi: exporting with PythonFMU: {exc}", file=sys.stderr)
        return "python"
    return "native"


def prepare_export(
    problem: ProblemBinding | str | None,
    controller: str,
    out: str | Path,
    scenario: ScenarioBase | None,
) -> PreparedExport:
    """The export's configuration, variables and description, checked (ConfigError naming
    the controller, the output file or a variable name that occurs twice)."""
    from lbsc_fmi.binding.session import initial_outputs

    binding = load_problem(problem)
    if controller not in CONTROLLERS:
        raise ConfigError(f"controller: {controller!r} is not one of {', '.join(CONTROLLERS)}")
    if scenario is None:
        scenario = binding.load_scenario()
    if Path(out).suffix != ".fmu":
        raise ConfigError(f"--out: an FMU file name ends in .fmu, got {str(out)!r}")
    control = binding.control_problem(scenario)
    diagnostics = controller_interface(binding, scenario)
    params = design_parameters(scenario.design)
    references = reference_inputs(binding, scenario)
    unique(
        (
            *binding.measurement_names,
            *references,
            *binding.input_names,
            *diagnostics,
            *(p.name for p in params),
        ),
        "controller FMU",
    )
    resources, problem_ref = _problem_resources(binding)
    spec = scenario.reference_input
    kind = "none" if spec is None else spec.kind
    nominal: dict[str, object] = {}
    baked = scenario
    if spec is not None and spec.kind == "fmu":
        # the nominal FMU is the importer's to run: the FMU neither needs nor opens its file
        assert spec.path is not None
        nominal = {
            "fmu": Path(spec.path).name,
            "inputs": dict(spec.inputs),
            "outputs": dict(spec.outputs),
            "parameters": dict(spec.parameters),
        }
        baked = scenario.replace(reference_input=None)
    config = ControllerExport(
        problem=problem_ref,
        controller=controller,
        scenario=scenario_to_dict(baked),
        measurements=binding.measurement_names,
        inputs=binding.input_names,
        diagnostics=diagnostics,
        initial_outputs=tuple(float(v) for v in initial_outputs(binding, scenario)),
        control_period=float(scenario.control_period),
        lbsc_fmi_version=requirements()["lbsc_fmi"],
        python_version=f"{sys.version_info.major}.{sys.version_info.minor}",
        state_outputs=state_outputs(binding),
        reference=kind,
        reference_inputs=references,
        nominal=nominal,
    )
    variables = {
        m.name: VariableInfo(m.unit, start=start)
        for m, start in zip(binding.measurements, config.initial_outputs, strict=True)
    }
    for j, u in enumerate(binding.inputs):
        variables[u.name] = VariableInfo(u.unit, float(control.u_min[j]), float(control.u_max[j]))
        variables[f"u_ref_{u.name}"] = variables[f"intervention_{u.name}"] = VariableInfo(u.unit)
    if references:
        for name, u in zip(references, binding.inputs, strict=True):
            variables[name] = VariableInfo(u.unit, start=0.0)
    for name in ("step_time_us", "step_cpu_us", "qp_time_us"):
        variables[name] = VariableInfo("us")
    for p in params:
        start = float(p.value) if p.kind == "Real" else None
        variables[p.name] = VariableInfo(p.unit, p.min, p.max, start)
    description = (
        f"{controller} safety controller for the lbsc-fmi problem {binding.name!r} "
        f"({binding.title}), scenario {scenario.name!r}, sampling period "
        f"{scenario.control_period} s."
    )
    if kind != "none":
        where = {
            "problem": "computed inside from the measurements",
            "signal": "the scenario's signals",
            "fmu": f"the inputs {', '.join(references)} (a nominal controller FMU's outputs)",
        }[kind]
        description += f" Reference input u_ref: {where}."
    return PreparedExport(binding, scenario, config, variables, description, resources)


def state_outputs(binding: ProblemBinding) -> tuple[str, ...]:
    """The measurements the plant computes from its state alone: per the plant FMU's
    ModelStructure, they depend on no input (none when it states no dependencies)."""
    fmu = binding.fmu
    version = 2 if not isinstance(fmu, FmuFiles) or 2 in fmu.paths else min(fmu.paths)
    description = read_fmu(plant_fmu(binding, version)).model_description
    inputs = {v.name for v in description.modelVariables if v.causality == "input"}
    measured = set(binding.measurement_names)
    out = []
    for unknown in description.outputs:
        name = unknown.variable.name
        dependencies = unknown.dependencies
        known = name in measured and dependencies is not None
        if known and not any(d.name in inputs for d in dependencies):
            out.append(name)
    return tuple(out)


def _problem_resources(binding: ProblemBinding) -> tuple[dict[str, str], str]:
    """The problem as the FMU finds it again: by name if installed, else its file inside."""
    ref = binding.ref or binding.name
    if ref in BUILTIN_PROBLEMS or not (ref.endswith(".py") or "/" in ref):
        return {}, ref
    path = Path(ref)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"problem: cannot read {path} to bundle it ({exc})") from None
    return {_PROBLEM_FILE: text}, f"file:{_PROBLEM_FILE}"


def documentation(description: str, config: ControllerExport) -> str:
    """documentation/index.html: what the FMU needs and how to run it."""
    needs = requirements()
    rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in needs.items()
    )
    ins = ", ".join((*config.measurements, *config.reference_inputs))
    outs = ", ".join((*config.inputs, *config.diagnostics))
    reference = _reference_item(config)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>lbsc-fmi controller FMU</title></head>
<body>
<h1>lbsc-fmi controller FMU</h1>
<p>{html.escape(description)}</p>
<h2>What it needs</h2>
<p>This FMU is built with PythonFMU: its binary embeds the Python interpreter of the process
or library that loads it and imports <code>lbsc_fmi</code> (and numpy, scipy, quadprog) from
that Python's environment. (<code>lbsc-fmi export controller --runtime native</code> builds a
C binary that needs nothing but libm instead, for LBSC, LBSC-paper, LBSC-N and the CBF-CLF-QP on
a problem with a C kernel: the built-in ones and any problem written symbolically.) The
environment it was exported from:</p>
<table>{rows}</table>
<h2>Running it</h2>
<ul>
<li><b>From Python</b> (FMPy, libcosimpy, PythonFMU's own tests): nothing to do; run the
tool in an environment where <code>pip install lbsc-fmi[export]</code> was done.</li>
<li><b>From a C/C++ master</b> (libcosim's <code>cosim</code> CLI, a commercial tool): load
libpython globally before the FMU, e.g. <code>LD_PRELOAD=&lt;LIBDIR&gt;/libpython{
        needs["python"]
    }.so.1.0</code> on Linux (otherwise the FMU's binary does not load:
undefined symbols), set <code>PYTHONHOME</code> to that Python's <code>sys.base_prefix</code>
and <code>PYTHONPATH</code> to the environment's site-packages. When the binary is unloaded at
the master's exit, the interpreter is finalized, which can crash in SciPy's extension modules
(a known limitation of embedded CPython); the results are complete by then, and a master that
ends with <code>_exit</code> after <code>fmi2FreeInstance</code> exits cleanly.</li>
<li><b>Step size.</b> The controller samples every {config.control_period} s (its
<code>control_period</code>); step it with that communication step or a divisor of it. A
larger step is an error.</li>
<li><b>Initialization.</b> The decision for the start time is made in initialization mode
from the measurements it was given (their start values are the exported scenario's initial
plant outputs), so the plant's first step does not run with zero input.</li>
{
        reference
    }<li><b>Coupling.</b> In a Gauss-Seidel master step the controller before the plant; a Jacobi
master (libcosim) applies each decision one step later. lbsc-fmi verifies either:
<code>lbsc-fmi verify --coupling jacobi</code>.</li>
</ul>
<h2>Interface</h2>
<p><b>Inputs</b> (measured plant outputs{
        ", then the reference input of each controlled input" if config.reference_inputs else ""
    }): {html.escape(ins)}</p>
<p><b>Outputs</b> (control inputs, then diagnostics): {html.escape(outs)}</p>
<p><b>Parameters</b>: the controller design values <code>design.*</code>, fixed after
initialization.</p>
</body></html>
"""


def _reference_item(config: ControllerExport) -> str:
    """The documentation's item on the reference input u_ref (empty without one)."""
    if config.reference == "none":
        return ""
    if config.reference != "fmu":
        return (
            f"<li><b>Reference input.</b> u_ref (kind {html.escape(config.reference)}) is "
            "computed inside from the exported scenario; the QP stays closest to it.</li>\n"
        )
    nominal = config.nominal
    wired = ", ".join(
        f"{html.escape(str(out))} &rarr; {html.escape(name)}"
        for out, name in zip(
            (nominal.get("outputs", {}).get(u, "?") for u in config.inputs),
            config.reference_inputs,
            strict=True,
        )
    )
    return (
        "<li><b>Reference input.</b> Each decision stays closest to the values of the inputs "
        f"{html.escape(', '.join(config.reference_inputs))} (start 0.0): connect them to a "
        f"nominal controller's outputs (exported with {html.escape(str(nominal.get('fmu')))}: "
        f"{wired}). In initialization mode a change of them takes the first decision again."
        "</li>\n"
    )
