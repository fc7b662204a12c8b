"""``lbsc-fmi verify --engine``: a campaign's episodes run through the exported FMUs in libcosim
(or FMPy's SSP runner), judged like native ones, recorded as such in every output, and equal
to the native master emulating the engine (Jacobi, libcosim's nanosecond clock)."""

from __future__ import annotations

import json
import math
import sqlite3
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import pytest

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.cli import main
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.report.diff import diff_summaries
from lbsc_fmi.settings import FMPY_SSP, LIBCOSIM, RunSettings
from lbsc_fmi.verification.campaign import CampaignOptions, resolve_plan
from lbsc_fmi.verification.campaign import evaluate as evaluate_module
from lbsc_fmi.verification.campaign.dispatch import statistical_tasks
from lbsc_fmi.verification.campaign.evaluate import evaluate
from lbsc_fmi.verification.campaign.tracing import trace
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict, load_catalogue
from lbsc_fmi.verification.requirements.monitors import margin
from lbsc_fmi.verification.results.replay import replay_engine
from lbsc_fmi.verification.results.store import ResultStore

pytest.importorskip("pythonfmu")
pytest.importorskip("libcosimpy")

ACC = load_problem("acc")
CATALOGUE = load_catalogue(None, ACC)
QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
TIMING = {r.id for r in CATALOGUE.requirement if r.monitor == "step_budget"}
ACC_LIBCOSIM = RunSettings(problem="acc", engine=LIBCOSIM)
EMULATE_LIBCOSIM = RunSettings(problem="acc", emulation=LIBCOSIM)


def _outcomes(out: Path) -> list[dict[str, Any]]:
    with sqlite3.connect(out / "results.sqlite") as db:
        return [json.loads(t) for (t,) in db.execute("SELECT outcome FROM outcomes")]


@pytest.fixture(scope="module")
def libcosim_campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, float]:
    out = tmp_path_factory.mktemp("libcosim") / "campaign"
    argv = [
        "verify", "--controller", "lbsc", "--problem", "acc", "--examples", "4",
        "--duration", "3", "--workers", "2", "--no-compare", "--no-progress",
        "--engine", "libcosim", "--out", str(out),
    ]  # fmt: skip
    start = time.perf_counter()
    code = main(argv)
    return out, code, time.perf_counter() - start


@pytest.fixture(scope="module")
def emulated_margins(libcosim_campaign: tuple[Path, int, float]) -> dict[str, dict[str, Any]]:
    """Each stored scenario run by the native master the way libcosim runs it, judged here."""
    out, _, _ = libcosim_campaign
    margins = {}
    for o in _outcomes(out):
        scenario = ACC.scenario_from_dict(o["scenario"])
        run = run_episode(
            scenario,
            make_controller(o["controller"], scenario),
            problem=ACC,
            settings=EMULATE_LIBCOSIM,
        )
        assert run.completed
        margins[o["key"]] = {
            r.id: margin(r, run.trajectory, scenario, ACC) for r in CATALOGUE.requirement
        }
    return margins


def test_a_libcosim_campaign_completes_and_says_so_everywhere(libcosim_campaign):
    out, code, seconds = libcosim_campaign
    print(f"libcosim campaign: {seconds:.1f} s")
    assert code in (0, 1, 3)  # a verdict, not a configuration error (2)
    outcomes = _outcomes(out)
    assert len(outcomes) == 4 and not [o for o in outcomes if o["status"] == "error"]
    assert {o["scenario"]["coupling"] for o in outcomes} == {"jacobi"}
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["engine"], summary["coupling"]) == ("libcosim", "jacobi")
    assert summary["provenance"]["engine"] == "libcosim"
    assert summary["provenance"]["coupling"] == "jacobi"
    assert (
        "&middot; coupling: jacobi &middot; engine: libcosim</p>"
        in (out / "report.html").read_text()
    )
    junit = (out / "junit.xml").read_text()
    assert '<property name="engine" value="libcosim" />' in junit
    assert '<property name="coupling" value="jacobi" />' in junit


@pytest.mark.parametrize(
    "rid",
    [r.id for r in CATALOGUE.requirement if r.id not in TIMING],
)
def test_the_margins_equal_the_native_master_emulating_libcosim(
    libcosim_campaign, emulated_margins, rid
):
    out, _, _ = libcosim_campaign
    for o in _outcomes(out):
        judged, expected = o["margins"][rid], emulated_margins[o["key"]][rid]
        assert (judged is None) == (expected is None), (o["name"], rid)
        if expected is not None:
            assert math.isclose(judged, expected, rel_tol=1e-9, abs_tol=1e-9), (
                o["name"],
                rid,
                judged,
                expected,
            )


def test_the_timing_margin_comes_from_the_controller_fmu(libcosim_campaign):
    out, _, _ = libcosim_campaign
    for o in _outcomes(out):
        for rid in TIMING:
            assert o["verdicts"][rid] in ("pass", "fail") and math.isfinite(o["margins"][rid])


def test_replay_names_the_campaign_engine_and_reproduces(libcosim_campaign, tmp_path, capsys):
    out, _, _ = libcosim_campaign
    replays = sorted((out / "counterexamples").glob("*.toml"))
    if not replays:
        pytest.skip("no scenario failed in this campaign")
    data = tomllib.loads(replays[0].read_text())
    assert data["replay"]["engine"] == "libcosim" and data["coupling"] == "jacobi"
    assert replay_engine(replays[0]) == "libcosim"
    capsys.readouterr()
    assert main(["replay", str(replays[0]), "--out", str(tmp_path / "case")]) == 1
    printed = capsys.readouterr().out
    assert "campaign engine: libcosim; this replay: native master (Jacobi) emulating" in printed
    assert "reproduced" in printed and "NOT reproduced" not in printed
    page = (tmp_path / "case" / "case.html").read_text()
    assert "campaign engine: libcosim (this replay: the native master emulating it)" in page


@pytest.mark.slow
def test_an_fmpy_campaign_equals_the_native_master_emulating_fmpy(tmp_path):
    out = tmp_path / "fmpy"
    argv = [
        "verify", "--controller", "lbsc", "--problem", "acc", "--examples", "2",
        "--duration", "2", "--workers", "1", "--no-compare", "--no-progress",
        "--engine", "fmpy-ssp", "--out", str(out),
    ]  # fmt: skip
    assert main(argv) in (0, 1, 3)
    assert json.loads((out / "summary.json").read_text())["engine"] == "fmpy-ssp"
    outcomes = _outcomes(out)
    assert len(outcomes) == 2 and not [o for o in outcomes if o["status"] == "error"]
    for o in outcomes:
        scenario = ACC.scenario_from_dict(o["scenario"])
        run = run_episode(
            scenario,
            make_controller("lbsc", scenario),
            problem=ACC,
            settings=RunSettings(emulation=FMPY_SSP),
        )
        for r in CATALOGUE.requirement:
            if r.id not in TIMING:
                expected = margin(r, run.trajectory, scenario, ACC)
                assert _same(o["margins"][r.id], expected), (r.id, o["margins"][r.id], expected)
    # the same campaign on the native master emulating FMPy (verify --engine-emulation)
    emulated = tmp_path / "emulated"
    argv[argv.index("--engine") : argv.index("--engine") + 2] = ["--engine-emulation", "fmpy-ssp"]
    argv[-1] = str(emulated)
    assert main(argv) in (0, 1, 3)
    summary = json.loads((emulated / "summary.json").read_text())
    assert summary["engine"] == "native" and summary["engine_emulation"] == "fmpy-ssp"
    by_key = {o["key"]: o for o in _outcomes(emulated)}
    for o in outcomes:
        for rid, m in o["margins"].items():
            if rid not in TIMING:
                assert _same(by_key[o["key"]]["margins"][rid], m), rid


def _same(a: float | None, b: float | None) -> bool:
    """Equal margins: both not applicable, or equal within 1e-9."""
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


# -- configuration errors: exit 2, a message, no traceback ---------------------------------------


def _verify(tmp_path: Path, *extra: str) -> list[str]:
    return [
        "verify", "--controller", "cbf-clf-qp", "--campaign", str(QUICK), "--examples", "2",
        "--workers", "1", "--no-compare", "--no-progress", "--out", str(tmp_path / "out"), *extra,
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("extra", "said"),
    [
        (("--coupling", "gauss-seidel"), ("coupling: 'gauss-seidel'", "engine 'libcosim'")),
        (("--fmi-version", "3"), ("fmi_version: 3", "engine 'libcosim'", "FMI 2.0")),
    ],
)
def test_an_engine_with_what_it_cannot_do_exits_2(tmp_path, capsys, extra, said):
    assert main(_verify(tmp_path, "--engine", "libcosim", *extra)) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in said) and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_an_unknown_engine_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:
        main(_verify(tmp_path, "--engine", "parallel"))
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert "--engine" in err and "'libcosim'" in err and "Traceback" not in err


def test_a_missing_engine_package_is_one_configuration_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "libcosimpy.CosimExecution", None)  # import fails
    assert main(_verify(tmp_path, "--engine", "libcosim")) == 2
    err = capsys.readouterr().err
    assert "engine: libcosim needs the package libcosimpy" in err and "pip install" in err
    assert err.count("lbsc-fmi: error") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # found before any scenario ran


def test_options_name_the_engine_problems(tmp_path):
    with pytest.raises(ConfigError, match="engine: 'x' is not one of native, libcosim, fmpy-ssp"):
        RunSettings.of(engine="x")
    with pytest.raises(ConfigError, match="engine emulation: 'y' is not one of"):
        RunSettings.of(emulation="y")
    libcosim = RunSettings.of(engine="libcosim")
    ok = CampaignOptions(controller="lbsc", out=tmp_path, settings=libcosim, coupling="jacobi")
    assert ok.problems() == []
    bad = CampaignOptions(
        controller="lbsc", out=tmp_path, settings=libcosim, coupling="gauss-seidel"
    )
    assert bad.problems() == [
        "coupling: 'gauss-seidel' cannot be used with engine 'libcosim': the engine steps all "
        "FMUs in parallel (Jacobi); use coupling 'jacobi' or leave it out"
    ]
    with pytest.raises(ConfigError, match="coupling: 'gauss-seidel' cannot be used"):
        resolve_plan(bad)
    both = RunSettings(engine=LIBCOSIM, emulation=FMPY_SSP, fmi_version=3)
    assert len(both.problems()) == 2


# -- the plan: identity, tasks, store ------------------------------------------------------------


def test_an_engine_campaign_is_another_campaign(tmp_path):
    def plan(**kw: Any) -> Any:
        return resolve_plan(CampaignOptions(controller="lbsc", out=tmp_path, campaign=QUICK, **kw))

    libcosim = RunSettings(engine=LIBCOSIM)
    native, jacobi, engine = plan(), plan(coupling="jacobi"), plan(settings=libcosim)
    assert engine.coupling == engine.base.coupling == "jacobi" and engine.engine == "libcosim"
    assert "engine" not in native.identity()  # native campaign ids are what they were
    ids = {native.campaign_id(), jacobi.campaign_id(), engine.campaign_id()}
    assert len(ids) == 3
    tasks = statistical_tasks(engine, set())
    assert tasks and {(t.settings.engine.name, t.scenario["coupling"]) for t in tasks} == {
        ("libcosim", "jacobi")
    }
    assert engine.search_task(0, 3, engine.store_path).settings.engine == LIBCOSIM
    ResultStore(tmp_path / "r.sqlite", jacobi.campaign_id(), jacobi.description()).close()
    with pytest.raises(ConfigError, match="engine: stored 'native', requested 'libcosim'"):
        ResultStore(tmp_path / "r.sqlite", engine.campaign_id(), engine.description())


def test_diff_shows_an_engine_change_as_evidence():
    old = {"provenance": {"code_version": "1", "coupling": "jacobi"}}  # before engines: native
    new = {"provenance": {"code_version": "1", "coupling": "jacobi", "engine": "libcosim"}}
    (change,) = diff_summaries(old, new).provenance
    assert (change.field, change.old, change.new, change.evidence) == (
        "engine",
        "native",
        "libcosim",
        True,
    )
    native = {"provenance": {"code_version": "1", "coupling": "jacobi", "engine": "native"}}
    assert diff_summaries(old, native).provenance == ()


# -- evaluate: the engine runs the episode, its re-runs and the traced case ----------------------


def test_the_engine_runs_every_episode_of_a_scenario(monkeypatch):
    calls: list[str] = []

    def engine_run(scenario: Any, controller: str, *, engine: Any, problem: Any) -> RunResult:
        calls.append(engine.name)
        return run_episode(
            scenario,
            make_controller(controller, scenario),
            problem=problem,
            settings=EMULATE_LIBCOSIM,
        )

    monkeypatch.setattr(evaluate_module, "run_in_engine", engine_run)
    scenario = ACC.load_scenario().replace(duration=1.0, phases=(), coupling="jacobi")
    data = CATALOGUE.to_dict()
    for r in data["requirement"]:
        if r["id"] in TIMING:
            r["budget"] = 1e-6  # every step over budget: re-measured
    catalogue = catalogue_from_dict(data, ACC)
    outcome, result = evaluate(
        scenario, "cbf-clf-qp", catalogue, settings=ACC_LIBCOSIM, binding=ACC
    )
    assert result is not None and outcome.status == "failed"
    remeasure = max(r.remeasure or 0 for r in catalogue.requirement if r.id in TIMING)
    assert outcome.metrics["remeasured"]["runs"] == remeasure
    assert calls == ["libcosim"] * (1 + remeasure)
    calls.clear()
    trace(outcome, CATALOGUE, "worst case", ACC, ACC_LIBCOSIM)
    assert calls == ["libcosim"]
    calls.clear()
    evaluate(scenario, "cbf-clf-qp", CATALOGUE, settings=EMULATE_LIBCOSIM, binding=ACC)
    assert calls == []  # the native master emulating it
    with pytest.raises(ConfigError, match="coupling: engine 'libcosim' steps all FMUs"):
        evaluate(
            scenario.replace(coupling="gauss-seidel"), "lbsc", CATALOGUE, settings=ACC_LIBCOSIM
        )


def test_settings_cross_a_process_boundary_whole():
    """A worker gets the settings the plan made: the registered engine itself (the run picks
    its engine by it), equal settings."""
    import pickle

    settings = RunSettings.of("acc", engine="libcosim", core="reference")
    again = pickle.loads(pickle.dumps(settings))
    assert again == settings and again.engine is LIBCOSIM
    emulated = pickle.loads(pickle.dumps(RunSettings(emulation=FMPY_SSP)))
    assert emulated.emulation is FMPY_SSP
