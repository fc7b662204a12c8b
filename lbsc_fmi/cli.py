"""``lbsc-fmi``: a thin command line over the library."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lbsc_fmi.errors import LbscError

if TYPE_CHECKING:
    from lbsc_fmi.binding import ProblemBinding

__all__ = ["main"]


def _binding(args: argparse.Namespace) -> ProblemBinding:
    from lbsc_fmi.binding import load_problem

    return load_problem(args.problem)


def _scenario(args: argparse.Namespace, binding: ProblemBinding) -> Any:
    """The ``--scenario`` file, or the problem's built-in scenario."""
    return binding.load_scenario(args.scenario)


def _cmd_problems(args: argparse.Namespace) -> int:
    from lbsc_fmi.binding import available_problems

    for info in available_problems():
        print(f"{info.name:<8} {info.title}\n         {info.origin}; FMU: {info.fmu}")
    print("\nAny command takes --problem NAME or --problem path/to/problem.py")
    return 0


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    from lbsc_fmi.plant.build import BUILTIN_MODELS, build_fmus

    for model in BUILTIN_MODELS:
        for version, path in sorted(build_fmus(force=args.force, model=model).items()):
            print(f"{model} FMI {version}.0: {path}")
    return 0


def _cmd_fmu_path(args: argparse.Namespace) -> int:
    from lbsc_fmi.binding import plant_fmu

    print(plant_fmu(_binding(args), args.fmi_version))
    return 0


def _cmd_fmu_info(args: argparse.Namespace) -> int:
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


def _cmd_simulate(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import simulate

    binding = _binding(args)
    result, summary = simulate(
        _scenario(args, binding),
        args.controller,
        args.out,
        problem=binding,
        fmi_version=args.fmi_version,
    )
    shown = ("problem", "controller", "status", "mae", "safety_violation_steps")
    ranges = [k for k in summary if k.startswith(("min_", "max_"))]
    print(json.dumps({k: summary[k] for k in (*shown, *ranges)}))
    print(f"wrote {Path(args.out) / 'trajectory.csv'} and {Path(args.out) / 'summary.json'}")
    if not result.completed:
        print(f"run ended early at step {result.failed_step}: {result.reason}", file=sys.stderr)
        return 1
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import compare, format_phase_table

    binding = _binding(args)
    results = compare(
        _scenario(args, binding), args.out, problem=binding, fmi_version=args.fmi_version
    )
    print(format_phase_table({name: summary for name, (_, summary) in results.items()}))
    print(f"\nwrote {Path(args.out) / 'summary.json'}")
    return 0 if all(r.completed for r, _ in results.values()) else 1


def _cmd_verify(args: argparse.Namespace) -> int:
    from lbsc_fmi.report import write_campaign_report
    from lbsc_fmi.verification.campaign import CampaignOptions, run_campaign

    options = CampaignOptions(
        controller=args.controller,
        out=Path(args.out),
        mode=args.mode,
        examples=args.examples,
        workers=args.workers,
        scheduler=args.scheduler,
        campaign=Path(args.campaign) if args.campaign else None,
        catalogue=Path(args.catalogue) if args.catalogue else None,
        seed=args.seed,
        duration=args.duration,
        database=Path(args.database) if args.database else None,
        compare=not args.no_compare,
        fresh=args.fresh,
        progress=False if args.no_progress else None,
        fmi_version=args.fmi_version,
        problem=args.problem,
    )
    report = run_campaign(options)
    files = write_campaign_report(report, args.out)
    counts = report.counts()
    print(f"{report.title}")
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    print(
        f"{'requirement':<12} {'verdict':<13} {'violations':>10} {'n':>5} {'upper bound':>12} {'worst margin':>14}"
    )
    for r in report.requirements:
        upper = "n/a" if r.upper_bound is None else f"{r.upper_bound:.4f}"
        worst = "n/a" if r.worst_margin is None else f"{r.worst_margin:.4g} {r.margin_unit}"
        print(f"{r.id:<12} {r.verdict:<13} {r.violations:>10} {r.n:>5} {upper:>12} {worst:>14}")
    shrunk = [t for t in report.traced if t.reason.startswith("counterexample (shrunk")]
    for case in shrunk:
        o = case.outcome
        failing = ", ".join(
            f"{k} {v:.4g}"
            for k, v in o.margins.items()
            if o.verdicts.get(k) == "fail" and v is not None
        )
        print(f"\nshrunk counterexample {o.name} ({failing}):\n  {o.replay_command}")
    failed = [o for o in report.scenarios if o.status == "failed" and o.replay_command]
    if failed and not shrunk:
        print(
            f"\n{len(failed)} failing scenario(s); replay the first with:\n  {failed[0].replay_command}"
        )
    for note in report.notes:
        print(f"note: {note}")
    print(f"\nwrote {files['html']}, {files['summary']}, {files['junit']}")
    return 1 if report.failed else 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from lbsc_fmi.verification.campaign import load_replay
    from lbsc_fmi.verification.catalogue import load_catalogue
    from lbsc_fmi.verification.evaluate import evaluate

    binding, scenario, controller, failing = load_replay(args.file, args.problem)
    catalogue = load_catalogue(args.catalogue, binding)
    outcome, _ = evaluate(
        scenario,
        args.controller or controller,
        catalogue,
        problem=binding,
        fmi_version=args.fmi_version,
    )
    print(f"{scenario.name}: controller {args.controller or controller}, status {outcome.status}")
    if outcome.error:
        print(f"error: {outcome.error}")
    for violated in outcome.envelope_violations:
        print(f"outside envelope: {violated}")
    units = {r.id: r.unit for r in catalogue.requirement}
    for rid, m in outcome.margins.items():
        value = "n/a" if m is None else f"{m:.6g} {units[rid]}"
        mark = " (failed in the campaign)" if rid in failing else ""
        print(f"  {rid:<12} {outcome.verdicts[rid]:<8} margin {value}{mark}")
    reproduced = all(outcome.verdicts.get(rid) == "fail" for rid in failing)
    if failing:
        print(
            "reproduced"
            if reproduced
            else "NOT reproduced: "
            + ", ".join(r for r in failing if outcome.verdicts.get(r) != "fail")
        )
    return 1 if outcome.status in ("failed", "error") else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import format_phase_table, problem_report

    binding = _binding(args)
    result = problem_report(
        args.out,
        problem=binding,
        scenario=_scenario(args, binding),
        fmi_version=args.fmi_version,
    )
    print(format_phase_table(result["summaries"]))
    print()
    for claim in result["claims"]:
        mark = {True: "reproduced", False: "NOT reproduced", None: "figures"}[claim["reproduced"]]
        print(f"[{mark}] {claim['claim']}: {claim['evidence']}")
    print(f"\nwrote {result['files']['html']}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from lbsc_fmi import bench

    figures = bench.run(args.target, repeats=args.repeats, problem=args.problem)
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

    def problem_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--problem",
            help="a problem name (`lbsc-fmi problems`) or a problem file; default: ccc",
        )

    fmu = sub.add_parser("fmu", help="build and inspect the plant FMU").add_subparsers(
        dest="fmu_command", required=True
    )
    p = fmu.add_parser("build", help="build both FMUs (cached) and print their paths")
    p.add_argument("--force", action="store_true", help="rebuild even if cached")
    p.set_defaults(func=_cmd_fmu_build)
    p = fmu.add_parser("path", help="print the path of the problem's plant FMU, nothing else")
    problem_arg(p)
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.set_defaults(func=_cmd_fmu_path)
    p = fmu.add_parser("info", help="variables with causality, unit and start value")
    p.add_argument("path", nargs="?", help="an FMU file (default: the problem's plant FMU)")
    problem_arg(p)
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.set_defaults(func=_cmd_fmu_info)

    p = sub.add_parser("problems", help="list the available problems")
    p.set_defaults(func=_cmd_problems)

    def scenario_args(p: argparse.ArgumentParser) -> None:
        problem_arg(p)
        p.add_argument("--scenario", help="scenario TOML file (default: the problem's own)")
        p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
        p.add_argument("--out", required=True, help="output directory")

    p = sub.add_parser("simulate", help="one closed-loop episode")
    p.add_argument("--controller", choices=CONTROLLERS, required=True)
    scenario_args(p)
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("compare", help="all four controllers on the same scenario")
    scenario_args(p)
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("verify", help="a verification campaign with an HTML compliance report")
    p.add_argument("--controller", choices=CONTROLLERS, required=True)
    p.add_argument("--mode", choices=("search", "statistical"), default="statistical")
    p.add_argument(
        "--examples",
        type=int,
        help="scenarios (statistical) or examples (search); default: campaign file",
    )
    p.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local worker processes"
    )
    p.add_argument("--scheduler", help="address of a Dask scheduler to run on instead")
    problem_arg(p)
    p.add_argument("--campaign", help="campaign file (default: the problem's)")
    p.add_argument("--catalogue", help="requirement catalogue (default: the problem's)")
    p.add_argument("--seed", type=int, help="override the campaign's seed")
    p.add_argument("--duration", type=float, help="override the episode length [s] (quick runs)")
    p.add_argument("--database", help="hypothesis example database (default: .lbsc-fmi/hypothesis)")
    p.add_argument("--no-compare", action="store_true", help="skip the four-controller comparison")
    p.add_argument("--fresh", action="store_true", help="discard stored results in --out first")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("replay", help="re-run one counterexample and print its margins")
    p.add_argument("file", help="a replay file written by `lbsc-fmi verify`")
    p.add_argument("--controller", choices=CONTROLLERS, help="override the file's controller")
    p.add_argument("--problem", help="override the file's problem (a name or a problem file)")
    p.add_argument("--catalogue", help="requirement catalogue (default: the problem's)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("report", help="the reproduction report of a problem's scenario")
    p.add_argument(
        "--paper",
        action="store_true",
        help="the problem's built-in scenario (the default; for ccc, the paper's)",
    )
    scenario_args(p)
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("bench", help="speed figures (run on demand)")
    p.add_argument("target", choices=("plant", "controller", "campaign", "qp", "gp"))
    problem_arg(p)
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
