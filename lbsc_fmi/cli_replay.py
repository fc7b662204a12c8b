"""``lbsc-fmi replay FILE [--out DIR]``: re-run one counterexample, print each requirement's
worst margin with its time, and write its trajectory and a one-case page."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lbsc_fmi.binding import ProblemBinding
    from lbsc_fmi.master.cosim import RunResult
    from lbsc_fmi.scenario.base import ScenarioBase
    from lbsc_fmi.verification.requirements.catalogue import Catalogue
    from lbsc_fmi.verification.results.outcomes import ScenarioOutcome

__all__ = ["cmd_replay"]

# what replays an engine campaign's counterexample (lbsc_fmi.settings: the native master emulating it)
_EMULATED = {
    "libcosim": "native master (Jacobi) emulating libcosim's integer-nanosecond clock",
    "fmpy-ssp": "native master (Jacobi) emulating FMPy's inputs at 0 over the first step",
}


def cmd_replay(args: argparse.Namespace) -> int:
    from lbsc_fmi.settings import RunSettings
    from lbsc_fmi.verification.campaign import load_replay
    from lbsc_fmi.verification.campaign.evaluate import evaluate
    from lbsc_fmi.verification.requirements.catalogue import load_catalogue
    from lbsc_fmi.verification.requirements.monitors import worst_time
    from lbsc_fmi.verification.results.outcomes import ScenarioStatus

    replay = load_replay(args.file, args.problem)
    binding, scenario, engine, failing = (
        replay.binding,
        replay.scenario,
        replay.engine,
        replay.failing,
    )
    catalogue = load_catalogue(args.catalogue, binding)
    controller = args.controller or replay.controller
    settings = RunSettings.of(  # the native master, as the campaign's engine ran it
        binding.ref or binding.name,
        fmi_version=args.fmi_version,
        emulation=None if engine == "native" else engine,
        core=args.core or replay.core,
    )
    outcome, result = evaluate(
        scenario, controller, catalogue, settings=settings.resolved(), binding=binding
    )
    print(f"{scenario.name}: controller {controller}, status {outcome.status}")
    if engine != "native":
        print(f"campaign engine: {engine}; this replay: {_EMULATED[engine]}")
    if outcome.error:
        print(f"error: {outcome.error}")
    for violated in outcome.envelope_violations:
        print(f"outside envelope: {violated}")
    units = {r.id: r.unit for r in catalogue.requirement}
    times: dict[str, float | None] = {}
    for req in catalogue.requirement:
        if req.id in outcome.margins and result is not None:
            times[req.id] = worst_time(req, result.trajectory, scenario, binding)
    for rid, m in outcome.margins.items():
        value = "n/a" if m is None else f"{m:.6g} {units[rid]}"
        t = times.get(rid)
        at = f" at t = {t:.6g} s" if m is not None and t is not None else ""
        mark = " (failed in the campaign)" if rid in failing else ""
        found = replay.margins.get(rid)
        moved = (
            f"; the campaign found {found:.6g}, moved by {m - found:+.3g}"
            if m is not None and found is not None
            else ""
        )
        print(f"  {rid:<12} {outcome.verdicts[rid]:<8} margin {value}{at}{mark}{moved}")
    if failing:
        timing = {r.id for r in catalogue.requirement if r.monitor == "step_budget"}
        print(_reproduction(replay, outcome.verdicts, outcome.margins, timing))
    if replay.platform:
        print(_platforms(replay.platform))
    if args.out:
        _write_replay(
            args, binding, scenario, catalogue, outcome, result, times, list(failing), engine
        )
    return 1 if outcome.status in (ScenarioStatus.FAILED, ScenarioStatus.ERROR) else 0


def _reproduction(
    replay: Any, verdicts: Mapping[str, str], margins: dict[str, float | None], timing: set[str]
) -> str:
    """Whether each violation the campaign found is violated again (its margin's sign), and
    how far the margins moved; ``timing``: the requirements whose margins are measured compute
    times (they move with the machine, whatever the numerics)."""
    from lbsc_fmi.verification.results.outcomes import ScenarioVerdict

    lost = [r for r in replay.failing if verdicts.get(r) != ScenarioVerdict.FAIL]
    shifts = {
        rid: abs(m - replay.margins[rid])
        for rid, m in margins.items()
        if m is not None and rid in replay.margins
    }
    numeric = [d for rid, d in shifts.items() if rid not in timing]
    if not numeric:
        moved = "no margins recorded"
    elif max(numeric) == 0.0:
        moved = "no margin moved (bit for bit)"
    else:
        moved = f"margins moved by at most {max(numeric):.3g}"
    measured = [f"{rid} {shifts[rid]:.3g}" for rid in sorted(timing & set(shifts))]
    if measured:
        moved += f" (timing margins are measurements: {', '.join(measured)} ms)"
    if lost:
        return f"NOT reproduced: {', '.join(lost)} no longer violated; {moved}"
    return f"reproduced: {', '.join(replay.failing)} violated again; {moved}"


def _platforms(found: dict[str, Any]) -> str:
    """Where the campaign ran, beside here, when the numerics platforms differ."""
    from lbsc_fmi.verification.results.provenance import numerics_platform

    here = numerics_platform()

    def brief(p: dict[str, Any]) -> str:
        blas = ", ".join(sorted({str(b.get("architecture")) for b in p.get("blas", [])}))
        simd = ", ".join(p.get("numpy_simd", [])) or "baseline"
        env = " ".join(f"{k}={v}" for k, v in sorted(p.get("env", {}).items()))
        return f"{p.get('cpu')} (OpenBLAS {blas}; NumPy SIMD {simd}{'; ' + env if env else ''})"

    if brief(found) == brief(here):
        return f"platform: as in the campaign, {brief(here)}"
    return f"platform: the campaign ran on {brief(found)}; this replay on {brief(here)}"


def _write_replay(
    args: argparse.Namespace,
    binding: ProblemBinding,
    scenario: ScenarioBase,
    catalogue: Catalogue,
    outcome: ScenarioOutcome,
    result: RunResult | None,
    times: dict[str, float | None],
    failing: list[str],
    engine: str,
) -> None:
    """``replay --out``: the trajectory (as simulate writes it) and the one-case page."""
    from lbsc_fmi.report.case import write_case
    from lbsc_fmi.report.layout import report_layout
    from lbsc_fmi.verification.campaign.tracing import traced_case

    out = Path(args.out)
    written = []
    if result is not None:
        written.append(result.trajectory.to_csv(out / "trajectory.csv"))
    reason = "replay of " + (f"a counterexample of {', '.join(failing)}" if failing else args.file)
    case = traced_case(outcome, result, scenario, reason, binding, catalogue)
    layout = report_layout(binding, scenario)
    written.append(
        write_case(
            case,
            catalogue,
            times,
            out,
            failing=failing,
            source=args.file,
            layout=layout,
            engine=engine,
            binding=binding,
        )
    )
    print(f"wrote {', '.join(str(p) for p in written)}")
