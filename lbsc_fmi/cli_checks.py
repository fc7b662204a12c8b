"""What the command line checks before any work, and how its help reads.

Each check names the flag (``--examples: must be >= 1, got 0``); the library's own messages
stay as they are, for callers that are not the command line.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import sys
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lbsc_fmi.errors import LbscError

if TYPE_CHECKING:
    from lbsc_fmi.binding import ProblemBinding
    from lbsc_fmi.settings import RunSettings

__all__ = [
    "HelpFormatter",
    "UsageError",
    "VersionAction",
    "argument_problems",
    "binding_of",
    "controller_of",
    "document",
    "failing_worst_first",
    "main_error",
    "out_problem",
    "replay_table",
    "scenario_of",
    "version_text",
]


def out_problem(out: str) -> str | None:
    """Why the output directory ``out`` cannot be created or written (None: it can). Leaves
    nothing behind: directories made to find out are removed again."""
    path = Path(out).expanduser()
    if path.exists() and not path.is_dir():
        return f"--out {out}: exists and is not a directory"
    made: list[Path] = []
    try:
        missing = [p for p in (path, *path.parents) if not p.exists()]
        for parent in reversed(missing):
            parent.mkdir()
            made.append(parent)
        probe = path / f".lbsc-fmi-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        return f"--out {out}: cannot create or write it: {_reason(exc)}"
    finally:
        for p in reversed(made):
            with contextlib.suppress(OSError):
                p.rmdir()
    return None


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENOTDIR:
        return f"{exc.filename}: a parent is a regular file, not a directory"
    where = f" ({exc.filename})" if exc.filename else ""
    return f"{exc.strerror or exc}{where}"


def _at_least(low: float) -> Callable[[Any], str | None]:
    def check(value: Any) -> str | None:
        return None if value >= low else f"must be >= {low:g}, got {value}"

    return check


def _positive_seconds(value: float) -> str | None:
    ok = value > 0 and math.isfinite(value)
    return None if ok else f"must be a positive number of seconds, got {value}"


# dest -> (flag, check); applied to every command that has the option (None: not given)
_CHECKS: dict[str, tuple[str, Callable[[Any], str | None]]] = {
    "examples": ("--examples", _at_least(1)),
    "max_episodes": ("--max-episodes", _at_least(1)),
    "workers": ("--workers", _at_least(1)),
    "seed": ("--seed", _at_least(0)),
    "duration": ("--duration", _positive_seconds),
    "repeats": ("--repeats", _at_least(1)),
}
# dest -> flag: files the command reads (checked to exist, by the flag's name)
_FILES = {
    "scenario": "--scenario",
    "campaign": "--campaign",
    "catalogue": "--catalogue",
    "file": "FILE",
}


def argument_problems(args: argparse.Namespace) -> list[str]:
    """Every invalid argument, each with its flag; then ``--out`` (created and written?)."""
    found = []
    for dest, (flag, check) in _CHECKS.items():
        value = getattr(args, dest, None)
        if value is not None and not isinstance(value, bool):
            problem = check(value)
            if problem:
                found.append(f"{flag}: {problem}")
    for dest, flag in _FILES.items():
        value = getattr(args, dest, None)
        if isinstance(value, str) and not Path(value).is_file():
            what = "is a directory" if Path(value).is_dir() else "no such file"
            found.append(f"{flag}: {what}: {value}")
    fmu = getattr(args, "path", None) if getattr(args, "command", None) == "fmu" else None
    if fmu and not Path(fmu).is_file():
        found.append(f"PATH: no such FMU file: {fmu}")
    problem = getattr(args, "problem", None)
    if isinstance(problem, str) and not found:
        from lbsc_fmi.binding import load_problem

        try:
            load_problem(problem)
        except LbscError as exc:  # about the flag's value: named so; about the problem: as is
            text = str(exc)
            found.append(f"--{text}" if text.startswith("problem: ") else text)
    out = getattr(args, "out", None)
    if not found and isinstance(out, str):
        # export writes a file (an existing one is replaced): its folder must be writable
        folder = str(Path(out).expanduser().parent) if args.command == "export" else out
        if args.command == "export" and Path(out).is_dir():
            found.append(f"--out {out}: is a directory (export writes a file)")
        elif problem := out_problem(folder):
            found.append(problem if folder == out else f"--out {out}: {problem.split(': ', 1)[1]}")
    return found


def replay_table(path: str | None) -> dict[str, Any] | None:
    """The ``[replay]`` table of a scenario file, if it is a replay file."""
    if not path:
        return None
    try:
        table = tomllib.loads(Path(path).read_text(encoding="utf-8")).get("replay")
    except (OSError, ValueError):
        return None  # the scenario loader reports it, naming the file
    return table if isinstance(table, dict) else None


def version_text() -> str:
    """``lbsc-fmi <version>``, with the git commit when the source checkout has one."""
    import lbsc_fmi

    text = f"lbsc-fmi {lbsc_fmi.__version__}"
    try:
        from lbsc_fmi.verification.results.provenance import code_version

        described = code_version()
    except Exception:  # provenance is extra: the version alone must always print
        return text
    extra = described.removeprefix(lbsc_fmi.__version__).strip()
    return f"{text} {extra}" if extra else text


class VersionAction(argparse.Action):
    """``--version``: computed only when asked (it may call git)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS, **kw: Any):
        kw.setdefault("help", "print the version (and git commit) and exit")
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> None:
        print(version_text())
        parser.exit()


class HelpFormatter(argparse.HelpFormatter):
    """Each option's help ends with its default, unless it states one (or is a flag, or
    required)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default in (False, argparse.SUPPRESS)
            or action.required
            or not action.option_strings
        ):
            return text
        return f"{text} (default: {'none' if default is None else '%(default)s'})"


# help for options registered without one (by dest)
_HELP = {
    "fmi_version": "FMI version of the plant FMU",
    "target": "what to time",
    "controller": "the controller to run",
    "mode": "statistical: i.i.d. scenarios, confidence bounds; search: hunt counterexamples",
    "no_progress": "no progress bar (default: shown on a terminal)",
    "repeats": "timed repetitions per figure (a count)",
    "force": "rebuild even if cached",
}


def document(parser: argparse.ArgumentParser) -> None:
    """Fill in what the help must show everywhere: every option's help (with its default,
    by :class:`HelpFormatter`) and each subcommand's one-line description."""
    parser.formatter_class = HelpFormatter
    parser.description = _plain(parser.description)
    for action in parser._actions:
        if action.help is None and action.dest in _HELP:
            action.help = _HELP[action.dest]
        action.help = _plain(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _plain(choice.help)
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                if sub.description is None and helps.get(name):
                    sub.description = helps[name]
                document(sub)


def _plain(text: str | None) -> str | None:
    """Help is read in a terminal: no reST or Markdown code markup."""
    return text.replace("``", "").replace("`", "") if text else text


def main_error(message: str) -> int:
    print(f"lbsc-fmi: error: {message}", file=sys.stderr)
    return 2


def binding_of(args: argparse.Namespace) -> ProblemBinding:
    """The ``--problem``; by default, the one a replay file given as ``--scenario`` names."""
    from lbsc_fmi.binding import load_problem

    replay = replay_table(getattr(args, "scenario", None))
    if args.problem is None and replay is not None:
        return load_problem(replay.get("problem"))
    return load_problem(args.problem)


def scenario_of(args: argparse.Namespace, binding: ProblemBinding) -> Any:
    """The ``--scenario`` file (a replay file: its scenario), or the problem's built-in one;
    with ``--coupling``, that coupling instead of the scenario's."""
    scenario = _scenario_file(args, binding)
    coupling = getattr(args, "coupling", None)
    return scenario if coupling is None else scenario.replace(coupling=coupling)


def _scenario_file(args: argparse.Namespace, binding: ProblemBinding) -> Any:
    if replay_table(args.scenario) is None:
        return binding.load_scenario(args.scenario)
    from lbsc_fmi.verification.results.replay import load_replay

    replay = load_replay(args.scenario, binding)
    print(
        f"note: {args.scenario} is a replay file (controller {replay.controller}, failed "
        f"{', '.join(replay.failing) or 'nothing'}); running its scenario. "
        f"'lbsc-fmi replay {args.scenario}' also re-checks the requirements.",
        file=sys.stderr,
    )
    return replay.scenario


def settings_of(args: argparse.Namespace, binding: ProblemBinding) -> RunSettings:
    """The run settings of a command line, built once: the problem, ``--fmi-version``,
    ``--engine``, ``--engine-emulation``, ``--core`` (those it has); ConfigError names every
    wrong one, and a ``--coupling`` that the engine contradicts."""
    from lbsc_fmi.settings import RunSettings

    settings = RunSettings.of(
        binding.ref or binding.name,
        fmi_version=getattr(args, "fmi_version", 2),
        engine=getattr(args, "engine", None) or "native",
        emulation=getattr(args, "engine_emulation", None),
        core=getattr(args, "core", None),
    )
    wrong = settings.coupling_problem(getattr(args, "coupling", None))
    if wrong:
        raise UsageError(wrong)
    return settings


def controller_of(args: argparse.Namespace) -> str:
    """``--controller``; by default, the one a replay file given as ``--scenario`` names."""
    if args.controller:
        return str(args.controller)
    replay = replay_table(args.scenario)
    if replay is not None and isinstance(replay.get("controller"), str):
        return str(replay["controller"])
    raise UsageError("--controller: required (unless --scenario is a replay file)")


class UsageError(LbscError):
    """A wrong use of the command line (exit 2, no traceback)."""


def failing_worst_first(report: Any) -> list[Any]:
    """The failing scenarios of a campaign report that have a replay file, the worst first
    (the order of the report's traced cases: :func:`.tracing.worst_first`)."""
    from lbsc_fmi.verification.campaign.tracing import worst_first

    failed = [o for o in report.scenarios if o.status == "failed" and o.replay_command]
    return worst_first(failed, [r.id for r in report.requirements])
