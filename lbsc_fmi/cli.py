"""lbsc-fmi: a thin command line over the library."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from lbsc_fmi.cli_bench import add_bench_parser
from lbsc_fmi.cli_checks import (
    VersionAction,
    argument_problems,
    document,
    failing_worst_first,
    main_error,
    settings_of,
)
from lbsc_fmi.cli_checks import binding_of as _binding
from lbsc_fmi.cli_checks import controller_of as _controller
from lbsc_fmi.cli_checks import scenario_of as _scenario
from lbsc_fmi.cli_export import add_export_parser
from lbsc_fmi.cli_fmu import cmd_fmu_build as _cmd_fmu_build
from lbsc_fmi.cli_fmu import cmd_fmu_info as _cmd_fmu_info
from lbsc_fmi.cli_fmu import cmd_fmu_path as _cmd_fmu_path
from lbsc_fmi.cli_fmu import cmd_problems as _cmd_problems
from lbsc_fmi.cli_replay import cmd_replay as _cmd_replay
from lbsc_fmi.cli_report import add_report_parser
from lbsc_fmi.errors import LbscError

__all__ = ["main"]


def _cmd_simulate(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import simulate
    from lbsc_fmi.master.summary import range_items

    binding = _binding(args)
    result, summary = simulate(
        _scenario(args, binding),
        _controller(args),
        args.out,
        problem=binding,
        settings=settings_of(args, binding),
    )
    shown: dict[str, Any] = {
        "problem": summary.problem,
        "controller": summary.controller,
        "coupling": summary.coupling,
        "engine": summary.engine,
        "clock": summary.clock,
        "status": summary.status,
        "mae": summary.mae,
        "safety_violation_steps": summary.safety_violation_steps,
    }
    if summary.intervention is not None:  # the filter against the scenario's reference input
        shown["intervention"] = {
            name: {"active_fraction": i.active_fraction, "max_abs": i.max_abs}
            for name, i in summary.intervention.inputs.items()
        }
    print(json.dumps({**shown, **range_items(summary.ranges)}))
    print(f"wrote {Path(args.out) / 'trajectory.csv'} and {Path(args.out) / 'summary.json'}")
    if not result.completed:
        print(f"run ended early at step {result.failed_step}: {result.reason}", file=sys.stderr)
        return 1
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import compare, format_phase_table

    binding = _binding(args)
    results = compare(
        _scenario(args, binding),
        args.out,
        problem=binding,
        settings=settings_of(args, binding),
    )
    print(format_phase_table({name: summary for name, (_, summary) in results.items()}))
    print(f"\nwrote {Path(args.out) / 'summary.json'}")
    return 0 if all(r.completed for r, _ in results.values()) else 1


def _cmd_verify(args: argparse.Namespace) -> int:
    from lbsc_fmi.report import write_campaign_report
    from lbsc_fmi.report.summary import exit_code, overall_verdict, violations_text
    from lbsc_fmi.verification.campaign import CampaignOptions, run_campaign
    from lbsc_fmi.verification.results.outcomes import Gate, ScenarioVerdict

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
        settings=settings_of(args, _binding(args)),
        coupling=args.coupling,
        max_episodes=args.max_episodes,
    )
    gate = Gate(args.accept_inconclusive, args.fail_on_violation)
    report = dataclasses.replace(run_campaign(options), gate=gate)
    files = write_campaign_report(report, args.out)
    counts = report.counts()
    print(f"{report.title}")
    if report.engine != "native":
        print(f"episodes run in {report.engine}: the exported FMUs as an SSP loop, Jacobi coupling")
    if report.emulation:
        print(f"episodes run by the native master emulating {report.emulation} (Jacobi)")
    print(", ".join(f"{k} {v}" for k, v in counts.items()))
    print(
        f"{'requirement':<12} {'verdict':<17} {'violations':>10} {'n':>5} {'upper bound':>12} {'worst margin':>14}"
    )
    for r in report.requirements:
        upper = "n/a" if r.upper_bound is None else f"{r.upper_bound:.4f}"
        worst = "n/a" if r.worst_margin is None else f"{r.worst_margin:.4g} {r.margin_unit}"
        print(f"{r.id:<12} {r.verdict:<17} {r.violations:>10} {r.n:>5} {upper:>12} {worst:>14}")
    shrunk = [t for t in report.traced if t.reason.startswith("counterexample (shrunk")]
    for case in shrunk:
        o = case.outcome
        failing = ", ".join(
            f"{k} {v:.4g}"
            for k, v in o.margins.items()
            if o.verdicts.get(k) == ScenarioVerdict.FAIL and v is not None
        )
        print(f"\nshrunk counterexample {o.name} ({failing}):\n  {o.replay_command}")
    failed = failing_worst_first(report)  # the order of the report's traced cases
    if failed and not shrunk:
        print(
            f"\n{len(failed)} failing scenario(s); replay the first with:\n  {failed[0].replay_command}"
        )
    for note in report.notes:
        print(f"note: {note}")
    if report.in_envelope_violations:
        print(f"in-envelope violations: {violations_text(report)}")
    code = exit_code(report)
    print(f"\nwrote {files['html']}, {files['summary']}, {files['junit']}")
    print(f"overall verdict: {overall_verdict(report.requirements)}; exit {code}")
    return code


def _parser() -> argparse.ArgumentParser:
    from lbsc_fmi.control.base import CONTROLLERS
    from lbsc_fmi.control.core import CORES
    from lbsc_fmi.scenario.base import COUPLINGS
    from lbsc_fmi.settings import ENGINE_NAMES

    parser = argparse.ArgumentParser(prog="lbsc-fmi", description=__doc__)
    parser.add_argument("--version", action=VersionAction)
    sub = parser.add_subparsers(dest="command", required=True)

    def problem_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--problem",
            help="a problem name (see: lbsc-fmi problems) or a problem file; default: ccc",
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

    def coupling_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--coupling",
            choices=COUPLINGS,
            help="gauss-seidel: the plant runs step k with the decision from the outputs at "
            "t_k; jacobi: with the decision of step k-1, as libcosim (step 0: that of t_0); "
            "default: the scenario's (gauss-seidel unless it says otherwise)",
        )

    def core_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--core",
            choices=CORES,
            help="the controllers' per-step core: compiled (C extensions) or reference "
            "(NumPy, what the compiled one is tested against); default: compiled when built",
        )

    def emulation_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--engine-emulation",
            choices=ENGINE_NAMES[1:],
            help="run the native master as that engine runs the exported loop (Jacobi; "
            "libcosim: its integer-nanosecond clock; fmpy-ssp: every input 0 over the first "
            "step), to reproduce its results within 1e-9; default: none",
        )

    def scenario_args(p: argparse.ArgumentParser) -> None:
        problem_arg(p)
        core_arg(p)
        emulation_arg(p)
        p.add_argument(
            "--scenario",
            help="scenario TOML file, or a replay file (default: the problem's own)",
        )
        coupling_arg(p)
        p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
        p.add_argument("--out", required=True, help="output directory (created)")

    p = sub.add_parser("simulate", help="one closed-loop episode")
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="the controller to run (required; default with a replay file: the file's)",
    )
    scenario_args(p)
    p.add_argument(
        "--engine",
        choices=ENGINE_NAMES,
        default="native",
        help="native: lbsc-fmi's master (default); libcosim / fmpy-ssp: the exported FMUs "
        "(controller, plant, scenario source) as an SSP loop in that engine, Jacobi coupling",
    )
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("compare", help="all four controllers on the same scenario")
    scenario_args(p)
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser(
        "verify",
        help="a verification campaign with an HTML compliance report",
        epilog="exit codes follow the verdicts: 0 every applicable requirement PASSed; 1 a "
        "requirement FAILed (a zero-tolerance requirement fails on any in-envelope violation; "
        "with --fail-on-violation so does any requirement); 2 usage or configuration error; 3 "
        "none failed but some verdict is INCONCLUSIVE (statistical) or NO COUNTEREXAMPLE "
        "(search): 0 instead with --accept-inconclusive. N/A requirements (applying to no run "
        "of the controller) do not count. Violations within a target are listed either way.",
    )
    p.add_argument("--controller", choices=CONTROLLERS, required=True)
    p.add_argument("--mode", choices=("search", "statistical"), default="statistical")
    p.add_argument(
        "--examples",
        type=int,
        help="statistical: the i.i.d. scenarios; search: the scenarios hypothesis generates "
        "(its max_examples; replays, targeting and shrinking run more, see --max-episodes); "
        "default: the campaign file's",
    )
    p.add_argument(
        "--max-episodes",
        type=int,
        help="search: at most this many episodes in all (generation, replays, targeting, "
        "shrinking); default: 20 per example",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: one per CPU, here %(default)s)",
    )
    p.add_argument(
        "--scheduler", help="address of a Dask scheduler to run on (default: local workers)"
    )
    problem_arg(p)
    p.add_argument("--campaign", help="campaign file (default: the problem's)")
    p.add_argument("--catalogue", help="requirement catalogue (default: the problem's)")
    p.add_argument(
        "--seed", type=int, help="override the campaign's seed (default: the campaign file's)"
    )
    p.add_argument(
        "--duration",
        type=float,
        help="override the episode length [s] (quick runs; default: the campaign's)",
    )
    p.add_argument("--database", help="hypothesis example database (default: .lbsc-fmi/hypothesis)")
    p.add_argument("--no-compare", action="store_true", help="skip the four-controller comparison")
    p.add_argument("--fresh", action="store_true", help="discard stored results in --out first")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    coupling_arg(p)
    p.add_argument(
        "--engine",
        choices=ENGINE_NAMES,
        default="native",
        help="native: lbsc-fmi's master (default); libcosim / fmpy-ssp: the exported FMUs "
        "(controller, plant, scenario source) as an SSP loop in that engine, Jacobi coupling",
    )
    emulation_arg(p)
    core_arg(p)
    p.add_argument(
        "--accept-inconclusive",
        action="store_true",
        help="exit 0 (not 3) when nothing fails but some verdict is INCONCLUSIVE or "
        "NO COUNTEREXAMPLE; junit.xml then skips them with their message",
    )
    p.add_argument(
        "--fail-on-violation",
        action="store_true",
        help="exit 1 on any in-envelope violation, even one within its requirement's target "
        "(a stricter gate than the verdicts; junit.xml fails those requirements)",
    )
    p.add_argument("--out", required=True, help="output directory (created)")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("replay", help="re-run one counterexample and print its margins")
    p.add_argument("file", help="a replay file written by lbsc-fmi verify")
    p.add_argument(
        "--out",
        help="also write trajectory.csv and case.html (its plots, margins) there; default: none",
    )
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="override the file's controller (default: the file's)",
    )
    p.add_argument(
        "--problem",
        help="override the file's problem (a name or a problem file; default: the file's)",
    )
    p.add_argument("--catalogue", help="requirement catalogue (default: the problem's)")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.add_argument(
        "--core",
        choices=CORES,
        help="the controller's per-step core (default: the campaign's, as the file records it)",
    )
    p.set_defaults(func=_cmd_replay)

    add_report_parser(sub, problem_arg, coupling_arg)

    add_export_parser(sub, problem_arg, CONTROLLERS)

    add_bench_parser(sub, problem_arg)
    document(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    try:
        try:
            args = _parser().parse_args(argv)
        finally:
            sys.stdout.flush()  # --help or --version into a closed pipe
        func: Callable[[argparse.Namespace], int] = args.func
        problems = argument_problems(args)
        if problems:
            return main_error("; ".join(problems))
        code = func(args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:
        # the reader went away (| head): stop quietly, and let nothing flush at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a writer killed by it
    except LbscError as exc:
        return main_error(str(exc))
    except OSError as exc:  # a file the user named or a disk: no traceback, the reason
        return main_error(f"{exc.strerror or exc}" + (f": {exc.filename}" if exc.filename else ""))
    except KeyboardInterrupt:
        print("lbsc-fmi: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
