"""``lbsc-fmi``: a thin command line over the library."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from lbsc_fmi.errors import LbscError

__all__ = ["main"]


def _scenario(path: str | None):  # type: ignore[no-untyped-def]
    from lbsc_fmi.scenario.model import paper_scenario
    from lbsc_fmi.scenario.model import load_scenario

    return paper_scenario() if path is None else load_scenario(path)


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    from lbsc_fmi.plant.build import build_fmus

    for version, path in sorted(build_fmus(force=args.force).items()):
        print(f"FMI {version}.0: {path}")
    return 0


def _cmd_fmu_path(args: argparse.Namespace) -> int:
    from lbsc_fmi.plant.build import fmu_path

    print(fmu_path(args.fmi_version))
    return 0


def _cmd_fmu_info(args: argparse.Namespace) -> int:
    from lbsc_fmi.plant.build import fmu_path, fmu_variables
    from lbsc_fmi.plant.fmu import open_fmu

    path = Path(args.path) if args.path else fmu_path(args.fmi_version)
    info = open_fmu(path)
    print(f"{path}\nFMI {info.fmi_version}, model {info.model_identifier}, token {info.token}")
    print(f"SHA-256 {info.sha256}\n")
    print(f"{'name':<14} {'causality':<10} {'variability':<11} {'unit':<8} {'start':>20}  description")
    for v in fmu_variables(path):
        start = "" if v.start is None else v.start
        print(f"{v.name:<14} {v.causality:<10} {v.variability:<11} {v.unit or '':<8} {start:>20}  {v.description or ''}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import simulate

    result, summary = simulate(_scenario(args.scenario), args.controller, args.out, fmi_version=args.fmi_version)
    print(json.dumps({k: summary[k] for k in ("controller", "status", "min_headway", "max_headway")}))
    print(f"wrote {Path(args.out) / 'trajectory.csv'} and {Path(args.out) / 'summary.json'}")
    if not result.completed:
        print(f"run ended early at step {result.failed_step}: {result.reason}", file=sys.stderr)
        return 1
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import compare, format_phase_table

    results = compare(_scenario(args.scenario), args.out, fmi_version=args.fmi_version)
    print(format_phase_table({name: summary for name, (_, summary) in results.items()}))
    print(f"\nwrote {Path(args.out) / 'summary.json'}")
    return 0 if all(r.completed for r, _ in results.values()) else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from lbsc_fmi import bench

    figures = bench.run(args.target, repeats=args.repeats)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:<36} {value:.6g}" if isinstance(value, float) else f"{key:<36} {value}")
    return 0


def _parser() -> argparse.ArgumentParser:
    from lbsc_fmi.control.base import CONTROLLERS

    parser = argparse.ArgumentParser(prog="lbsc-fmi", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    fmu = sub.add_parser("fmu", help="build and inspect the plant FMU").add_subparsers(dest="fmu_command", required=True)
    p = fmu.add_parser("build", help="build both FMUs (cached) and print their paths")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.set_defaults(func=_cmd_fmu_build)
    p = fmu.add_parser("path", help="print the path of the built FMU, nothing else")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.set_defaults(func=_cmd_fmu_path)
    p = fmu.add_parser("info", help="variables with causality, unit and start value")
    p.add_argument("path", nargs="?", help="an FMU file (default: the built plant FMU)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.set_defaults(func=_cmd_fmu_info)

    def scenario_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--scenario", help="scenario TOML file (default: the paper scenario)")
        p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
        p.add_argument("--out", required=True, help="output directory")

    p = sub.add_parser("simulate", help="one closed-loop episode")
    p.add_argument("--controller", choices=CONTROLLERS, required=True)
    scenario_args(p)
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("compare", help="all four controllers on the same scenario")
    scenario_args(p)
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("bench", help="speed figures (run on demand)")
    p.add_argument("target", choices=("plant", "controller", "campaign"))
    p.add_argument("--json", action="store_true", help="one JSON line")
    p.add_argument("--repeats", type=int, default=5)
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except LbscError as exc:
        print(f"lbsc-fmi: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lbsc-fmi: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
