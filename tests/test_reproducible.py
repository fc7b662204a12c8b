"""Outcomes that depend on neither the order of the scenarios, nor what ran before on the same
FMU instance, nor the load of the machine (README, "Reproducibility")."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.verification.campaign import evaluate as evaluate_module
from lbsc_fmi.verification.campaign.evaluate import evaluate
from lbsc_fmi.verification.campaign.options import load_campaign
from lbsc_fmi.verification.requirements.catalogue import load_catalogue

HERE = Path(__file__).parent
QUICK = HERE / "data" / "quick_campaign.toml"
CLI = [sys.executable, "-m", "lbsc_fmi.cli"]
CCC = load_problem("ccc")


def _scenarios(n: int) -> list[Any]:
    definition, space, base = load_campaign(QUICK, CCC)
    space = dataclasses.replace(space, duration=6.0)
    return [sample_scenario(CCC.generator, space, base, definition.seed, i) for i in range(n)]


def _outcomes(scenarios: list[Any]) -> list[tuple[str, dict, dict, str | None]]:
    """Each scenario's outcome, evaluated one after the other on one plant FMU instance (a
    campaign worker's: one per thread), in a thread of its own so the instance is new."""
    catalogue = load_catalogue(None, CCC)
    out: list[tuple[str, dict, dict, str | None]] = []

    def work() -> None:
        for scenario in scenarios:
            outcome, _ = evaluate(scenario, "cbf-clf-qp", catalogue, binding=CCC)
            margins = {k: v for k, v in outcome.margins.items() if k != "RT-BUDGET"}
            out.append((outcome.status, margins, outcome.verdicts, outcome.error))

    thread = threading.Thread(target=work)
    thread.start()
    thread.join()
    return out


@pytest.mark.numerics
def test_a_failed_initialization_changes_no_other_scenarios_outcome():
    """v0_5 = -1e308 loads, then the plant's exitInitializationMode returns Error (its initial
    derivatives overflow); the same worker's instance then runs the next scenarios. Each of
    them gets, bit for bit, the outcome it gets on a fresh instance without the failure, and
    the failure's message holds its own episode's FMU log only."""
    scenarios = _scenarios(4)
    bad = scenarios[1].replace(
        name="overflowing", plant=dataclasses.replace(scenarios[1].plant, v0_5=-1e308)
    )
    alone = _outcomes(scenarios)
    mixed = _outcomes([scenarios[0], bad, *scenarios[1:], bad, scenarios[0]])
    status, _, _, error = mixed[1]
    assert status == "error" and "ExitInitializationMode returned Error" in error
    assert "the initial" in error and error.count("FMU log:") == 1
    assert mixed[0] == mixed[-1] == alone[0]  # before the failure, and after two of them
    assert mixed[2:5] == alone[1:]
    assert mixed[5][0] == "error" and mixed[5][3] == error  # the same message, not a longer one
    assert all(s != "error" for s, *_ in alone)


def test_the_worker_instance_survives_a_failed_initialization(monkeypatch):
    """The FMU instance of a worker thread is reused after the failure, not leaked: one
    instance per thread, renewed in place."""
    made: list[Any] = []
    original = evaluate_module.FmuSlave

    def counting(*args: Any, **kw: Any) -> Any:
        made.append(1)
        return original(*args, **kw)

    monkeypatch.setattr(evaluate_module, "FmuSlave", counting)
    scenarios = _scenarios(2)
    bad = scenarios[0].replace(plant=dataclasses.replace(scenarios[0].plant, v0_5=-1e308))
    outcomes = _outcomes([bad, scenarios[0], bad, scenarios[1]])
    assert [o[0] for o in outcomes][0::2] == ["error", "error"] and len(made) == 1


# ------------------------------------------------------------------------------ machine load


def _verify(out: Path) -> tuple[int, dict[str, str]]:
    args = [*CLI, "verify", "--controller", "lbsc", "--examples", "6", "--duration", "20"]
    args += ["--workers", "2", "--campaign", str(QUICK), "--no-compare", "--out", str(out)]
    run = subprocess.run(args, capture_output=True, text=True, timeout=900)
    assert run.returncode in (0, 1, 3), run.stdout + run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == run.returncode
    return run.returncode, {r["id"]: r["verdict"] for r in summary["requirements"]}


@pytest.mark.slow
def test_the_verdicts_and_exit_code_do_not_change_with_machine_load(tmp_path):
    """The same campaign (6 scenarios of 20 s, LBSC, two workers) on an idle machine and with
    two CPU-bound processes beside it (on two cores: every worker shares its core): the same
    verdicts, RT-BUDGET's included, and the same exit code. RT-BUDGET judges thread CPU time
    (no time spent waiting for a core counts), each step by the least of up to three
    measurements, and LBSC's worst step is far under the 20 ms budget (README)."""
    idle = _verify(tmp_path / "idle")
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        busy = _verify(tmp_path / "busy")
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert busy == idle
