"""The commands that list problems and build and inspect the plant FMUs."""

from __future__ import annotations

import argparse
from pathlib import Path

from lbsc_fmi.cli_checks import binding_of as _binding

__all__ = ["cmd_fmu_build", "cmd_fmu_info", "cmd_fmu_path", "cmd_problems"]


def cmd_problems(args: argparse.Namespace) -> int:
    from lbsc_fmi.binding import available_problems

    for info in available_problems():
        print(f"{info.name:<8} {info.title}\n         {info.origin}; FMU: {info.fmu}")
    print("\nAny command takes --problem NAME or --problem path/to/problem.py")
    return 0


def cmd_fmu_build(args: argparse.Namespace) -> int:
    from lbsc_fmi.plant.build import BUILTIN_MODELS, build_fmus

    for model in BUILTIN_MODELS:
        for version, path in sorted(build_fmus(force=args.force, model=model).items()):
            print(f"{model} FMI {version}.0: {path}")
    return 0


def cmd_fmu_path(args: argparse.Namespace) -> int:
    from lbsc_fmi.binding import plant_fmu

    print(plant_fmu(_binding(args), args.fmi_version))
    return 0


def cmd_fmu_info(args: argparse.Namespace) -> int:
    from lbsc_fmi.binding import plant_fmu
    from lbsc_fmi.plant.build import fmu_variables
    from lbsc_fmi.plant.fmu import open_fmu

    path = Path(args.path) if args.path else plant_fmu(_binding(args), args.fmi_version)
    info = open_fmu(path)
    print(f"{path}\nFMI {info.fmi_version}, model {info.model_identifier}, token {info.token}")
    print(f"SHA-256 {info.sha256}\n")
    variables = fmu_variables(path)
    w = max([14, *(len(v.name) for v in variables)])
    print(
        f"{'name':<{w}} {'causality':<10} {'variability':<11} {'unit':<8} {'start':>20}  description"
    )
    for v in variables:
        start = "" if v.start is None else v.start
        print(
            f"{v.name:<{w}} {v.causality:<10} {v.variability:<11} {v.unit or '':<8} {start:>20}  {v.description or ''}"
        )
    return 0
