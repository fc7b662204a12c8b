"""Lean campaigns: the report draws its traced cases from the trajectories kept from the
evaluation (no episode run twice), equal to what re-running them gives; the controllers'
per-step core chosen, passed to every controller and recorded."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import lbsc_fmi.verification.campaign.evaluate as evaluate_module
import lbsc_fmi.verification.campaign.run as campaign_module
from lbsc_fmi.control.core import compiled_available
from lbsc_fmi.problems.ccc import binding
from lbsc_fmi.report import write_campaign_report
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign import CampaignOptions, resolve_plan, run_campaign, trace
from lbsc_fmi.verification.campaign.executors import InlineExecutor
from lbsc_fmi.verification.requirements.catalogue import load_catalogue
from lbsc_fmi.verification.results.kept import Keeper, kept_path, read_kept, write_kept
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome

QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
CCC = binding()


@pytest.fixture
def inline(monkeypatch):
    """Campaigns in this process (so the patched functions below are seen), counting the
    episodes run and the core each controller was made with."""
    seen: dict[str, list] = {"episodes": [], "cores": []}
    run_episode, make_controller = evaluate_module.run_episode, evaluate_module.make_controller

    def counting_run(scenario, controller, **kw):
        seen["episodes"].append(scenario.name)
        return run_episode(scenario, controller, **kw)

    def recording_make(name, scenario, *, core=None):
        seen["cores"].append(core)
        return make_controller(name, scenario, core=core)

    monkeypatch.setattr(campaign_module, "make_executor", lambda *_: InlineExecutor())
    monkeypatch.setattr(evaluate_module, "run_episode", counting_run)
    monkeypatch.setattr(evaluate_module, "make_controller", recording_make)
    return seen


def _same(a: dict[str, list[float]], b: dict[str, list[float]]) -> bool:
    """The same columns, value for value (NaN where NaN: a learned column before learning)."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def _options(out: Path, **kw) -> CampaignOptions:
    defaults = dict(
        controller="cbf-clf-qp", out=out, campaign=QUICK, examples=4, duration=4.0,
        compare=False, progress=False, workers=1,
    )  # fmt: skip
    if "core" in kw:
        kw["settings"] = RunSettings(core=kw.pop("core"))
    return CampaignOptions(**{**defaults, **kw})


def test_the_report_draws_kept_trajectories_equal_to_re_running_them(tmp_path, inline):
    options = _options(tmp_path / "c")
    report = run_campaign(options)
    assert len(inline["episodes"]) == 4  # one episode per scenario: none re-run to be drawn
    assert report.traced and any(t.reason.startswith("counterexample") for t in report.traced)
    kept = tmp_path / "c" / "traces"
    assert sorted(p.stem for p in kept.glob("*.npz")) == sorted(
        t.outcome.key for t in report.traced
    )
    plan = resolve_plan(options)
    for case in report.traced:
        again = trace(
            case.outcome, plan.catalogue, case.reason, CCC, plan.settings, kept=None
        )  # re-run
        assert len(case.columns) > 5 and _same(case.columns, again.columns)
    assert len(inline["episodes"]) == 4 + len(report.traced)
    # a resumed campaign runs nothing and draws the same cases from the same kept files
    inline["episodes"].clear()
    resumed = run_campaign(options)
    assert inline["episodes"] == []
    assert [t.outcome.key for t in resumed.traced] == [t.outcome.key for t in report.traced]
    assert all(
        _same(a.columns, b.columns) for a, b in zip(resumed.traced, report.traced, strict=True)
    )


def test_a_case_without_a_kept_file_is_re_run(tmp_path, inline):
    options = _options(tmp_path / "c", examples=2)
    first = run_campaign(options)
    for path in (tmp_path / "c" / "traces").glob("*.npz"):
        path.unlink()
    inline["episodes"].clear()
    again = run_campaign(options)
    assert len(inline["episodes"]) == len(again.traced) > 0
    assert [t.outcome.key for t in again.traced] == [t.outcome.key for t in first.traced]
    assert all(_same(a.columns, b.columns) for a, b in zip(again.traced, first.traced, strict=True))


@pytest.mark.slow
def test_search_mode_draws_its_shrunk_counterexample_without_re_running_it(tmp_path, inline):
    options = _options(tmp_path / "s", mode="search", examples=12, database=tmp_path / "db")
    report = run_campaign(options)
    shrunk = [t for t in report.traced if t.reason.startswith("counterexample (shrunk")]
    assert shrunk and all(len(t.columns) > 5 for t in shrunk)
    evaluated = len(inline["episodes"])
    assert evaluated == len(report.scenarios)  # each searched scenario run once, none again
    kept = sorted(p.stem for p in (tmp_path / "s" / "traces").glob("*.npz"))
    assert kept == sorted(t.outcome.key for t in report.traced)
    plan = resolve_plan(options)
    again = trace(
        shrunk[0].outcome, plan.catalogue, shrunk[0].reason, CCC, plan.settings, kept=None
    )
    assert _same(shrunk[0].columns, again.columns)


def _outcome(key: str, margin: float) -> ScenarioOutcome:
    verdict = "fail" if margin < 0 else "pass"
    return ScenarioOutcome(
        key=key, name=key, controller="lbsc", status="failed" if margin < 0 else "passed",
        scenario={}, margins={"SAF-H1": margin}, verdicts={"SAF-H1": verdict},
    )  # fmt: skip


def test_the_keeper_keeps_only_what_may_still_be_drawn(tmp_path):
    keeper = Keeper(tmp_path, load_catalogue(None, CCC))
    arrays = {"time": np.array([0.0, 0.02, 1 / 3])}
    assert keeper.offer(_outcome("a", 0.5), arrays)
    assert not keeper.offer(_outcome("b", 0.9), arrays)  # beaten in every role: not written
    assert keeper.offer(_outcome("c", 0.5), arrays)  # a tie is kept
    assert keeper.offer(_outcome("d", 0.1), arrays)  # the new worst: a and c are dropped
    assert sorted(p.stem for p in tmp_path.glob("*.npz")) == ["d"]
    assert keeper.offer(_outcome("e", -0.2), arrays)  # failing, and the smallest margin
    assert sorted(p.stem for p in tmp_path.glob("*.npz")) == ["e"]
    assert read_kept(tmp_path, "e") == {"time": [0.0, 0.02, 1 / 3]}  # float64, exact
    assert read_kept(tmp_path, "a") is None and read_kept(None, "e") is None


def test_the_keeper_keeps_the_worst_violation_of_an_untraced_requirement(tmp_path):
    # COMF-CHATTER's monitor draws no trajectory of its own, but a violated requirement's
    # worst case is drawn (tracing.traced_cases): its run is kept, a holding one's is not
    keeper = Keeper(tmp_path, load_catalogue(None, CCC))
    arrays = {"time": np.zeros(2)}

    def chatter(key: str, margin: float, safety: float) -> ScenarioOutcome:
        margins = {"COMF-CHATTER": margin, "SAF-H1": safety}
        verdicts = {rid: "fail" if m < 0 else "pass" for rid, m in margins.items()}
        failed = min(margins.values()) < 0
        return ScenarioOutcome(
            key=key, name=key, controller="lbsc", status="failed" if failed else "passed",
            scenario={}, margins=margins, verdicts=verdicts,
        )  # fmt: skip

    # the worst failing run (SAF-H1 comes first in the catalogue) and SAF-H1's smallest margin
    assert keeper.offer(chatter("unsafe", 10.0, -0.1), arrays)
    assert not keeper.offer(chatter("calm", 50.0, 0.5), arrays)  # holds: nothing to draw
    assert keeper.offer(chatter("worst", -3000.0, 0.5), arrays)  # COMF-CHATTER's worst
    assert not keeper.offer(chatter("milder", -100.0, 0.5), arrays)
    assert sorted(p.stem for p in tmp_path.glob("*.npz")) == ["unsafe", "worst"]


def test_a_search_keeps_every_failure_until_it_knows_its_counterexamples(tmp_path):
    keeper = Keeper(tmp_path, load_catalogue(None, CCC), every_failure=True)
    arrays = {"time": np.zeros(2)}
    for key, margin in (("f1", -0.5), ("f2", -0.1), ("f3", -0.3), ("p", 0.2)):
        keeper.offer(_outcome(key, margin), arrays)
    assert sorted(p.stem for p in tmp_path.glob("*.npz")) == ["f1", "f2", "f3"]
    keeper.settle(["f2"])  # the shrunk counterexample; f1 stays: the smallest margin
    assert sorted(p.stem for p in tmp_path.glob("*.npz")) == ["f1", "f2"]


def test_a_kept_file_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    write_kept(tmp_path, "k", {"x": np.arange(3.0)})

    def broken(*_a, **_k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError):
        write_kept(tmp_path, "k", {"x": np.arange(5.0)})
    assert read_kept(tmp_path, "k") == {"x": [0.0, 1.0, 2.0]}  # the old file, intact
    assert [p.name for p in tmp_path.iterdir()] == [kept_path(tmp_path, "k").name]


def test_the_core_is_passed_to_every_controller_and_recorded(tmp_path, inline):
    out = tmp_path / "c"
    report = run_campaign(_options(out, examples=2, core="reference"))
    assert inline["cores"] and set(inline["cores"]) == {"reference"}
    assert report.provenance["core"] == "reference"
    files = write_campaign_report(report, out)
    summary = json.loads(Path(files["summary"]).read_text())
    assert summary["provenance"]["core"] == "reference"
    assert "core" in Path(files["html"]).read_text()


def test_the_core_enters_the_plan_identity_only_when_compiled(tmp_path):
    reference = resolve_plan(_options(tmp_path, core="reference"))
    assert reference.core == "reference" and "core" not in reference.identity()
    task = reference.evaluation_task(reference.base, "cbf-clf-qp", 0)
    assert task.settings.core == "reference" and task.trace and task.built is reference.base
    assert not reference.evaluation_task(reference.base, "lbsc", 0).trace  # not verified
    default = resolve_plan(_options(tmp_path))
    assert default.core == ("compiled" if compiled_available() else "reference")
    if compiled_available():
        compiled = resolve_plan(_options(tmp_path, core="compiled"))
        assert compiled.identity()["core"] == "compiled"
        assert compiled.campaign_id() != reference.campaign_id()
        assert compiled.description()["core"] == "compiled"


def test_an_unknown_core_is_refused_naming_the_option(tmp_path):
    from lbsc_fmi.errors import ConfigError

    with pytest.raises(ConfigError, match=r"core: 'fast' is not one of compiled, reference"):
        resolve_plan(_options(tmp_path, core="fast"))


def test_verify_core_on_the_command_line(tmp_path, capsys):
    from lbsc_fmi.cli import main

    out = tmp_path / "v"
    argv = ["verify", "--controller", "lbsc", "--campaign", str(QUICK), "--examples", "1"]
    argv += ["--duration", "2", "--workers", "1", "--no-compare", "--no-progress"]
    assert main([*argv, "--core", "reference", "--out", str(out)]) in (0, 3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["core"] == "reference"
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--core", "fast", "--out", str(tmp_path / "w")])
    assert exit_.value.code == 2 and "--core: invalid choice: 'fast'" in capsys.readouterr().err


def test_a_violated_untraced_requirement_is_traced_before_holding_ones(monkeypatch):
    # A fails SAF-H1 (the worst failing run), B only COMF-CHATTER (its monitor draws no
    # trajectory of its own); C0..C5 hold the smallest margins of six traced requirements.
    # With at most MAX_TRACED cases, B is drawn before the holding ones' worst cases.
    import lbsc_fmi.verification.campaign.tracing as tracing

    catalogue = load_catalogue(None, CCC)
    traced_ids = [r.id for r in catalogue.requirement if tracing.MONITORS[r.monitor].traced]
    assert len(traced_ids) >= tracing.MAX_TRACED

    def outcome(key: str, margins: dict[str, float]) -> ScenarioOutcome:
        full = {rid: margins.get(rid, 100.0) for rid in [*traced_ids, "COMF-CHATTER"]}
        verdicts = {rid: "fail" if m < 0 else "pass" for rid, m in full.items()}
        failed = min(full.values()) < 0
        return ScenarioOutcome(
            key=key, name=key, controller="lbsc", status="failed" if failed else "passed",
            scenario={}, margins=full, verdicts=verdicts,
        )  # fmt: skip

    outcomes = [outcome("A", {"SAF-H1": -1.0}), outcome("B", {"COMF-CHATTER": -3000.0})]
    outcomes += [outcome(f"C{i}", {rid: 0.5}) for i, rid in enumerate(traced_ids[1:7])]
    monkeypatch.setattr(tracing, "trace", lambda o, _c, reason, *_a, **_k: (o.key, reason))
    cases = tracing.traced_cases(catalogue, outcomes, [], CCC, RunSettings())
    keys = [key for key, _reason in cases]  # type: ignore[misc]
    assert keys[:2] == ["A", "B"] and len(keys) == tracing.MAX_TRACED
    assert dict(cases)["B"] == "counterexample: smallest margin of COMF-CHATTER"  # type: ignore[arg-type]
