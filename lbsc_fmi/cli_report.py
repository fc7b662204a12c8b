"""``lbsc-fmi report``: the reproduction report of a problem's scenario, and ``report diff``."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from lbsc_fmi.cli_checks import binding_of as _binding
from lbsc_fmi.cli_checks import scenario_of as _scenario
from lbsc_fmi.cli_checks import settings_of

__all__ = ["add_report_parser"]


def _cmd_report(args: argparse.Namespace) -> int:
    from lbsc_fmi.experiments import format_phase_table, problem_report
    from lbsc_fmi.report.claims import claims_summary

    binding = _binding(args)
    result = problem_report(
        args.out,
        problem=binding,
        scenario=_scenario(args, binding),
        settings=settings_of(args, binding),
    )
    print(format_phase_table(result["summaries"]))
    print()
    for claim in result["claims"]:
        mark = {True: "reproduced", False: "NOT reproduced", None: "measured"}[claim["reproduced"]]
        print(f"[{mark}] {claim['claim']}: {claim['evidence']}")
        if claim.get("reason") and claim["reproduced"] is False:
            print(f"    why not: {claim['reason']}")
    print(f"\nwrote {result['files']['html']}")
    if result["claims"]:
        print(claims_summary(result["claims"]))
    return 0


def _cmd_report_diff(args: argparse.Namespace) -> int:
    from lbsc_fmi.report.diff import diff_campaigns, format_diff, write_diff

    diff = diff_campaigns(args.old, args.new)
    print(format_diff(diff))
    if args.out:
        files = write_diff(diff, args.out)
        print(f"\nwrote {files['html']} and {files['text']}")
    return 0


def add_report_parser(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    problem_arg: Callable[[argparse.ArgumentParser], None],
    coupling_arg: Callable[[argparse.ArgumentParser], None],
) -> None:
    p = sub.add_parser(
        "report",
        help="the reproduction report of a problem's scenario; "
        "`report diff OLD NEW`: what changed between two campaigns",
    )
    p.add_argument(
        "--paper",
        action="store_true",
        help="the problem's built-in scenario (the default; for ccc, the paper's)",
    )
    problem_arg(p)
    p.add_argument("--scenario", help="scenario TOML file (default: the problem's own)")
    coupling_arg(p)
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    p.add_argument("--out", help="output directory (required, but for `report diff`)")

    def report_paper(args: argparse.Namespace, parser: argparse.ArgumentParser = p) -> int:
        if not args.out:  # required here, not in `report diff`
            parser.error("the following arguments are required: --out")
        return _cmd_report(args)

    p.set_defaults(func=report_paper)
    d = p.add_subparsers(dest="report_command", metavar="diff").add_parser(
        "diff",
        help="what changed between two campaign outputs (their summary.json)",
        description="Verdict changes per requirement, new and vanished counterexamples, the "
        "shift of each worst margin and upper bound, provenance differences.",
    )
    d.add_argument("old", help="the earlier campaign's --out directory")
    d.add_argument("new", help="the later campaign's --out directory")
    d.add_argument("--out", help="also write DIR/diff.html and DIR/diff.txt")
    d.set_defaults(func=_cmd_report_diff)
