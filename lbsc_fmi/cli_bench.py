"""``lbsc-fmi bench TARGET``: speed figures, run on demand (never timed tests)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

__all__ = ["TARGETS", "add_bench_parser"]

TARGETS = (
    *("plant", "controller", "campaign", "qp", "gp", "engines", "stl"),
    *("worst-step", "symbolic"),
)


def _cmd_bench(args: argparse.Namespace) -> int:
    from lbsc_fmi import bench

    figures = bench.run(args.target, repeats=args.repeats, problem=args.problem)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:<36} {value:.6g}" if isinstance(value, float) else f"{key:<36} {value}")
    return 0


def add_bench_parser(sub: Any, problem_arg: Callable[[argparse.ArgumentParser], None]) -> None:
    p = sub.add_parser("bench", help="speed figures (run on demand)")
    p.add_argument("target", choices=TARGETS)
    problem_arg(p)
    p.add_argument("--json", action="store_true", help="one JSON line")
    p.add_argument("--repeats", type=int, default=5)
    p.set_defaults(func=_cmd_bench)
