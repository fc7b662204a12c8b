"""``lbsc-fmi export controller|source|ssp``: the controller, the scenario and the closed loop
as FMUs and an SSP archive for other co-simulation engines."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lbsc_fmi.cli_checks import binding_of, scenario_of

__all__ = ["add_export_parser"]


def _cmd_export_controller(args: argparse.Namespace) -> int:
    from lbsc_fmi.export.controller import (
        build_export,
        controller_interface,
        default_runtime,
        prepare_export,
        reference_inputs,
    )

    binding = binding_of(args)
    scenario = scenario_of(args, binding)
    prepared = prepare_export(binding, args.controller, args.out, scenario)
    runtime = args.runtime or default_runtime(prepared, say=True)
    path = build_export(prepared, runtime, args.fmi_version, Path(args.out))
    inputs = (*binding.measurement_names, *reference_inputs(binding, scenario))
    kind = "native (no Python at run time)" if runtime == "native" else "PythonFMU"
    print(
        f"wrote {path}: FMI {args.fmi_version}.0 co-simulation, {kind}, "
        f"controller {args.controller!r}, "
        f"problem {binding.name!r}, scenario {scenario.name!r}, sampling period "
        f"{scenario.control_period} s\n  inputs:  {', '.join(inputs)}\n"
        f"  outputs: {', '.join((*binding.input_names, *controller_interface(binding, scenario)))}"
    )
    return 0


def _cmd_export_source(args: argparse.Namespace) -> int:
    from lbsc_fmi.export.source import export_source

    binding = binding_of(args)
    scenario = scenario_of(args, binding)
    path = export_source(
        binding,
        args.out,
        scenario=scenario,
        fmi_version=args.fmi_version,
        runtime=args.runtime or "native",
    )
    print(f"wrote {path}: outputs {', '.join(binding.exogenous_names)} of {scenario.name!r}")
    return 0


def _cmd_export_ssp(args: argparse.Namespace) -> int:
    from lbsc_fmi.export.controller import reference_inputs
    from lbsc_fmi.export.loop import export_loop
    from lbsc_fmi.export.ssp import ssp_problems

    binding = binding_of(args)
    scenario = scenario_of(args, binding)
    loop = export_loop(binding, args.controller, args.out, scenario=scenario, runtime=args.runtime)
    problems = ssp_problems(loop.path)
    if problems:  # a writer bug: say so rather than hand out a broken archive
        for problem in problems:
            print(f"lbsc-fmi: {loop.path}: {problem}")
        return 1
    baked = "baked into the plant FMU" if loop.baked else "as ParameterBindings only"
    print(
        f"wrote {loop.path}: {', '.join(loop.components)}; step {loop.step_size} s, stop "
        f"{loop.stop_time} s; start values {baked}\n"
        f"  libcosim: CosimExecution.from_ssp_file({str(loop.path)!r})\n"
        f"  FMPy:     fmpy.ssp.simulation.simulate_ssp({str(loop.path)!r}, "
        f"stop_time={loop.stop_time}, step_size={loop.step_size})"
    )
    reference = scenario.reference_input
    if reference is not None and reference.kind == "fmu":
        wired = ", ".join(
            f"nominal.{out} -> controller.{ref}"
            for out, ref in zip(
                (reference.outputs[u] for u in binding.input_names),
                reference_inputs(binding, scenario),
                strict=True,
            )
        )
        print(f"  nominal controller: {reference.path} ({wired})")
        if reference.parameters:
            print(
                "  FMPy ignores ParameterBindings: pass the nominal's parameters "
                f"({', '.join(reference.parameters)}) as its parameter_set (lbsc-fmi simulate "
                "--engine fmpy-ssp does)"
            )
    return 0


def add_export_parser(
    sub: Any,
    problem_arg: Callable[[argparse.ArgumentParser], None],
    controllers: tuple[str, ...],
) -> None:
    """``export`` and its three subcommands on the main parser's subparsers ``sub``."""
    export = sub.add_parser(
        "export", help="the controller, the scenario and the loop as FMUs and SSP"
    ).add_subparsers(dest="export_command", required=True)

    def common(p: argparse.ArgumentParser, suffix: str) -> None:
        problem_arg(p)
        p.add_argument("--scenario", help="scenario TOML file (default: the problem's own)")
        p.add_argument("--out", required=True, help=f"the file to write ({suffix})")

    def runtime(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--runtime",
            choices=("native", "python"),
            help="native: a C binary that needs nothing but libm (lbsc, lbsc-paper, lbsc-n, "
            "cbf-clf-qp on a problem with a C kernel; the scenario source); python: "
            "PythonFMU, embeds the Python of this environment (every controller and "
            "problem). Default: native where it applies",
        )

    def controller(p: argparse.ArgumentParser) -> None:
        p.add_argument("--controller", choices=controllers, required=True)

    p = export.add_parser(
        "controller",
        help="a controller as a co-simulation FMU (inputs: the measurements; outputs: the "
        "controlled inputs and diagnostics; parameters: the design values)",
    )
    controller(p)
    common(p, "*.fmu")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    runtime(p)
    p.set_defaults(func=_cmd_export_controller)
    p = export.add_parser("source", help="the scenario's exogenous signals as an FMU")
    common(p, "*.fmu")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    runtime(p)
    p.set_defaults(func=_cmd_export_source)
    p = export.add_parser(
        "ssp",
        help="plant, controller, scenario source and the scenario's nominal controller FMU "
        "(reference_input kind fmu) wired as an SSP 1.0 archive (FMI 2.0 FMUs; runs in "
        "libcosim and FMPy)",
    )
    controller(p)
    common(p, "*.ssp")
    runtime(p)
    p.set_defaults(func=_cmd_export_ssp)
