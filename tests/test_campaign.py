"""Verification campaigns end to end: search with shrinking and replay, statistical mode with
resume after kill -9, the Dask path, errors that do not stop a campaign, report agreement."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import tomli_w

from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.scenario import scenario_to_dict
from lbsc_fmi.verification.campaign import CampaignOptions, load_replay, run_campaign
from lbsc_fmi.verification.campaign import load_campaign as _load_campaign
from lbsc_fmi.verification.campaign.evaluate import evaluate, evaluate_task
from lbsc_fmi.verification.campaign.executors import LocalExecutor, WorkerDied
from lbsc_fmi.verification.campaign.tasks import EvaluationTask
from lbsc_fmi.verification.requirements.catalogue import load_catalogue as _load_catalogue
from lbsc_fmi.verification.results.verdicts import requirement_results

QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
CLI = [sys.executable, "-m", "lbsc_fmi.cli"]
CCC = binding()


def load_catalogue(path=None):
    return _load_catalogue(path, CCC)


def load_campaign(path=None):
    return _load_campaign(path, CCC)


def _cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def _counts(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())["scenarios"]


def test_weakened_controller_fails_search_with_shrunk_replayable_counterexample(tmp_path):
    """CBF-CLF-QP on the nominal model: the search finds a headway violation, shrinks it,
    writes a replay file, and `lbsc-fmi replay` reproduces it."""
    out = tmp_path / "search"
    run = _cli(
        "verify",
        "--controller",
        "cbf-clf-qp",
        "--mode",
        "search",
        "--examples",
        "20",
        "--workers",
        "2",
        "--campaign",
        str(QUICK),
        "--database",
        str(tmp_path / "db"),
        "--no-compare",
        "--out",
        str(out),
    )
    assert run.returncode == 1, run.stdout + run.stderr
    assert "SAF-H1       FAIL" in run.stdout
    # its STL twin (always (true_h1 >= 0)) fails too, with a shrunk counterexample of its own
    assert "STL-H1       FAIL" in run.stdout
    assert any(
        ln.startswith("shrunk counterexample") and "STL-H1" in ln for ln in run.stdout.splitlines()
    )
    line = next(
        ln
        for ln in run.stdout.splitlines()
        if ln.startswith("shrunk counterexample") and "SAF-H1" in ln
    )
    command = run.stdout.splitlines()[run.stdout.splitlines().index(line) + 1].strip()
    assert command.startswith("lbsc-fmi replay ")
    replay_file = command.split(" ", 2)[2]
    replay = load_replay(replay_file)
    scenario, controller, failing = replay.scenario, replay.controller, replay.failing
    assert controller == "cbf-clf-qp" and "SAF-H1" in failing and "STL-H1" in failing
    assert replay.margins["STL-H1"] == replay.margins["SAF-H1"]
    assert replay.margins["SAF-H1"] < 0 and replay.platform["blas"]
    # shrunk: one lead segment at most, no faults, no noise
    assert len(scenario.lead) <= 1 and not scenario.sensors.faults
    again = _cli("replay", replay_file)
    assert (
        again.returncode == 1
        and "reproduced: " in again.stdout
        and "SAF-H1       fail" in again.stdout
        and "STL-H1       fail" in again.stdout
        and "no margin moved (bit for bit)" in again.stdout
    )
    # and as on other CPUs (OpenBLAS's oldest kernels, glibc without FMA): the same margins
    for variable, value in (
        ("OPENBLAS_CORETYPE", "Prescott"),
        ("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX2,-FMA"),
    ):
        elsewhere = subprocess.run(
            [*CLI, "replay", replay_file],
            capture_output=True,
            text=True,
            timeout=600,
            env={**os.environ, variable: value},
        )
        assert "reproduced: " in elsewhere.stdout, elsewhere.stdout + elsewhere.stderr
        assert "no margin moved (bit for bit)" in elsewhere.stdout, elsewhere.stdout
    # the example database now holds the counterexample: a new search replays it first
    assert any((tmp_path / "db").rglob("*"))
    summary = json.loads((out / "summary.json").read_text())
    verdicts = {r["id"]: r["verdict"] for r in summary["requirements"]}
    assert verdicts["SAF-H1"] == "FAIL"
    junit = ET.parse(out / "junit.xml").getroot()
    suite = junit if junit.tag == "testsuite" else junit.find("testsuite")
    failed = {
        tc.get("name").split(":")[0]: tc.find("failure").get("type")
        for tc in suite.iter("testcase")
        if tc.find("failure") is not None
    }
    # search is falsification: FAIL or NO COUNTEREXAMPLE (a <failure> unless accepted), N/A
    assert "PASS" not in verdicts.values()
    assert failed == {rid: v for rid, v in verdicts.items() if v != "N/A"}
    assert summary["verdict"] == "FAIL" and summary["exit_code"] == 1


def _deterministic_catalogue(tmp_path: Path) -> Path:
    """The default catalogue without its wall-clock requirement (RT-BUDGET): counts that
    depend on how loaded the machine is cannot be compared between two runs."""
    data = tomllib.loads(CCC.catalogue.read_text())
    data["requirement"] = [r for r in data["requirement"] if r.get("deterministic", True)]
    path = tmp_path / "requirements.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_statistical_campaign_resumes_after_kill_9(tmp_path):
    """Kill the campaign (and its workers) mid-run; the restart's final counts equal an
    uninterrupted run's, with every scenario stored exactly once."""
    args = [
        "verify",
        "--controller",
        "lbsc",
        "--examples",
        "30",  # enough work that the kill lands mid-campaign (the compiled core is fast)
        "--workers",
        "2",
        "--no-compare",
        "--campaign",
        str(QUICK),
        "--duration",
        "20",
        "--catalogue",
        str(_deterministic_catalogue(tmp_path)),
    ]
    reference = tmp_path / "reference"
    assert _cli(*args, "--out", str(reference)).returncode in (0, 1, 3)  # 3: INCONCLUSIVE
    interrupted = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [*CLI, *args, "--out", str(interrupted)],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    store = interrupted / "results.sqlite"
    deadline = time.monotonic() + 300
    stored = 0
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if store.exists():
            try:
                with sqlite3.connect(store, timeout=5) as db:
                    stored = db.execute("SELECT COUNT(*) FROM outcomes").fetchone()[0]
            except sqlite3.OperationalError:
                continue
            if stored >= 3:
                break
    assert proc.poll() is None, "the campaign finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 3 <= stored < 30
    assert _cli(*args, "--out", str(interrupted)).returncode in (0, 1, 3)  # 3: INCONCLUSIVE
    assert _counts(interrupted) == _counts(reference)
    with sqlite3.connect(store) as db:
        rows = db.execute("SELECT key, COUNT(*) FROM outcomes GROUP BY key").fetchall()
    assert len(rows) == 30 and all(n == 1 for _, n in rows)
    ref = {o["key"]: o["status"] for o in _outcomes(reference)}
    assert {o["key"]: o["status"] for o in _outcomes(interrupted)} == ref


def _outcomes(out: Path) -> list[dict]:
    with sqlite3.connect(out / "results.sqlite") as db:
        return [json.loads(t) for (t,) in db.execute("SELECT outcome FROM outcomes")]


def test_dask_local_cluster_gives_the_local_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    catalogue = _deterministic_catalogue(tmp_path)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask_out = tmp_path / "dask"
        report = run_campaign(
            CampaignOptions(
                controller="lbsc",
                out=dask_out,
                examples=4,
                scheduler=cluster.scheduler_address,
                campaign=QUICK,
                duration=3.0,
                compare=False,
                progress=False,
                catalogue=catalogue,
            )
        )
    local = run_campaign(
        CampaignOptions(
            controller="lbsc",
            out=tmp_path / "local",
            examples=4,
            workers=2,
            campaign=QUICK,
            duration=3.0,
            compare=False,
            progress=False,
            catalogue=catalogue,
        )
    )
    assert report.counts() == local.counts() and report.counts()["total"] == 4
    assert {o.key: o.margins.get("SAF-H1") for o in report.scenarios} == {
        o.key: o.margins.get("SAF-H1") for o in local.scenarios
    }


def test_an_error_is_recorded_and_the_campaign_goes_on(tmp_path, monkeypatch):
    catalogue = load_catalogue()
    _, _, base = load_campaign(QUICK)
    scenario = base.replace(duration=2.0, phases=())

    class Boom:
        name = "lbsc"

        def start(self, problem):
            return self

        def step(self, t, y):
            raise ZeroDivisionError("bad luck")

    import lbsc_fmi.verification.campaign.evaluate as ev

    monkeypatch.setattr(ev, "make_controller", lambda name, sc, core=None: Boom())
    outcome, result = evaluate(scenario, "lbsc", catalogue)
    assert outcome.status == "error" and "ZeroDivisionError: bad luck" in outcome.error
    assert result is not None and result.trajectory.n == 0
    # a task whose scenario is broken: an error outcome, not an exception
    broken = evaluate_task(
        EvaluationTask(
            key="k",
            index=3,
            controller="lbsc",
            scenario={"name": "x", "duration": -1},
            catalogue=catalogue.to_dict(),
        )
    )
    assert broken.status == "error" and broken.error and "duration" in broken.error
    assert (broken.key, broken.name, broken.index) == ("k", "x", 3)


def _die_or_echo(task: dict) -> dict:
    if task.get("die"):
        os._exit(3)
    return {"echo": task["n"]}


def test_a_dying_worker_is_an_error_not_a_crash():
    """Only the task that kills its worker is an error; the others that shared the pool run
    again and succeed."""
    executor = LocalExecutor(2)
    try:
        tasks = [{"n": i, "die": i in (2, 5)} for i in range(8)]
        results = {t["n"]: r for t, r in executor.imap(_die_or_echo, tasks)}
    finally:
        executor.close()
    assert sorted(results) == list(range(8))
    assert isinstance(results[2], WorkerDied) and isinstance(results[5], WorkerDied)
    assert all(results[i] == {"echo": i} for i in range(8) if i not in (2, 5))


def test_replay_file_of_a_statistical_failure(tmp_path):
    """Failing scenarios of a statistical campaign get replay files too (exact round trip)."""
    report = run_campaign(
        CampaignOptions(
            controller="cbf-clf-qp",
            out=tmp_path,
            examples=6,
            workers=2,
            campaign=QUICK,
            compare=False,
            progress=False,
        )
    )
    failed = [o for o in report.scenarios if o.status == "failed"]
    assert failed, "the nominal-model controller should fail some of these scenarios"
    replay = load_replay(tmp_path / failed[0].replay_file)
    assert scenario_to_dict(replay.scenario) == failed[0].scenario
    assert replay.controller == "cbf-clf-qp"
    assert list(replay.failing) == [rid for rid, v in failed[0].verdicts.items() if v == "fail"]
    assert replay.margins == {k: m for k, m in failed[0].margins.items() if m is not None}


def _spiking_runs(monkeypatch, spikes: list[float], perturb_call: int | None = None) -> list[int]:
    """Make the k-th episode of evaluate() report ``spikes[k]`` ms more CPU time at step 10
    (the machine's noise, emulated); ``perturb_call`` changes u4 in that run (not the same
    work). Returns the list the calls are counted in."""
    import lbsc_fmi.verification.campaign.evaluate as ev

    real, calls = ev.run_episode, []

    def run(scenario, controller, **kwargs):
        result = real(scenario, controller, **kwargs)
        k = len(calls)
        calls.append(k)
        result.trajectory["step_cpu_us"][10] += 1000.0 * spikes[min(k, len(spikes) - 1)]
        if k == perturb_call:
            result.trajectory["u4"][5] += 1.0
        return result

    monkeypatch.setattr(ev, "run_episode", run)
    return calls


def test_timing_failure_is_remeasured_and_noise_does_not_fail(monkeypatch):
    catalogue = load_catalogue()
    _, _, base = load_campaign(QUICK)
    scenario = base.replace(duration=2.0, phases=())
    calls = _spiking_runs(monkeypatch, [50.0, 0.0])  # one spike in the first run only
    outcome, result = evaluate(scenario, "lbsc", catalogue)
    assert len(calls) == 2 and outcome.verdicts["RT-BUDGET"] == "pass"
    again = outcome.metrics["remeasured"]
    assert again["runs"] == 1 and again["note"] == ""
    assert again["first_margins"]["RT-BUDGET"] < -29.0  # the spike was seen, and is on record
    assert outcome.margins["RT-BUDGET"] > 0.0
    assert result.trajectory["step_cpu_us"].max() < 20_000.0  # least per step over the runs
    rt = next(
        r for r in requirement_results(catalogue, [outcome], "statistical") if r.id == "RT-BUDGET"
    )
    assert "1 scenario(s) over budget in a first run were re-measured" in rt.evidence
    assert "1 of them were then within it" in rt.evidence


def test_a_step_over_budget_every_time_fails_after_the_remeasures(monkeypatch):
    catalogue = load_catalogue()
    _, _, base = load_campaign(QUICK)
    scenario = base.replace(duration=2.0, phases=())
    calls = _spiking_runs(monkeypatch, [50.0, 40.0, 30.0])
    outcome, _ = evaluate(scenario, "lbsc", catalogue)
    assert len(calls) == 3  # the first run and remeasure = 2 re-runs
    assert outcome.status == "failed" and outcome.verdicts["RT-BUDGET"] == "fail"
    assert outcome.metrics["remeasured"]["runs"] == 2
    assert -10.0 - 0.5 < outcome.margins["RT-BUDGET"] < -10.0 + 0.5  # the least: 30 ms + step


def test_a_remeasure_that_does_other_work_keeps_the_first_measurement(monkeypatch):
    catalogue = load_catalogue()
    _, _, base = load_campaign(QUICK)
    scenario = base.replace(duration=2.0, phases=())
    _spiking_runs(monkeypatch, [50.0, 0.0], perturb_call=1)
    outcome, _ = evaluate(scenario, "lbsc", catalogue)
    assert outcome.verdicts["RT-BUDGET"] == "fail"
    assert "did not repeat the same trajectory" in outcome.metrics["remeasured"]["note"]
    assert outcome.metrics["remeasured"]["runs"] == 0


def test_a_search_stays_within_its_episode_budget_and_counts_every_episode(tmp_path):
    """--max-episodes bounds everything a search runs (generation, replays, shrinking): a
    20-example search of the nominal controller, which fails and would shrink for hundreds of
    episodes, stops at 25 and says so; its progress lines count the episodes it ran, out of
    the budget, and the failing ones."""
    out, log = tmp_path / "search", tmp_path / "progress.log"
    args = [*CLI, "verify", "--controller", "cbf-clf-qp", "--mode", "search"]
    args += ["--examples", "20", "--max-episodes", "25", "--workers", "1", "--no-compare"]
    args += ["--campaign", str(QUICK), "--database", str(tmp_path / "db"), "--out", str(out)]
    with log.open("w") as stderr:
        run = subprocess.run(args, stdout=subprocess.PIPE, stderr=stderr, text=True, timeout=600)
    assert run.returncode == 1, run.stdout + log.read_text()
    with sqlite3.connect(out / "results.sqlite") as db:
        (stored,) = db.execute("SELECT COUNT(*) FROM outcomes").fetchone()
    assert 0 < stored <= 25
    summary = json.loads((out / "summary.json").read_text())
    assert any("budget of 25 episodes" in note for note in summary["notes"]), summary["notes"]
    lines = log.read_text().splitlines()
    assert lines[0].startswith("search cbf-clf-qp (20 examples, at most 25 episodes, 1 searches)")
    last = lines[-1]
    assert f"{stored}/25" in last and "0 failing" not in last, last
