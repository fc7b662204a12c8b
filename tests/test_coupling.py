"""The master's coupling of plant and controller: Gauss-Seidel (the plant runs step k with the
decision of t_k) or Jacobi (with the decision of step k-1, as libcosim steps our exported
controller FMU), FMPy's SSP start (every input 0 over the first step), and the coupling
recorded in scenario and replay files, campaigns and reports."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi.binding.registry import plant_fmu
from lbsc_fmi.binding.session import plant_session
from lbsc_fmi.cli import main
from lbsc_fmi.control.base import Decision
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.master.summary import summarize
from lbsc_fmi.plant.fmu import FmuSlave
from lbsc_fmi.problems.ccc import binding, paper_scenario
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.report.diff import diff_summaries
from lbsc_fmi.scenario import Phase, save_scenario, scenario_to_dict
from lbsc_fmi.settings import FMPY_SSP, LIBCOSIM, RunSettings
from lbsc_fmi.verification.campaign import CampaignOptions, load_replay, resolve_plan
from lbsc_fmi.verification.campaign.dispatch import statistical_tasks
from lbsc_fmi.verification.results.outcomes import ScenarioOutcome
from lbsc_fmi.verification.results.replay import with_replay

CCC = binding()
SHORT = paper_scenario().replace(duration=4.0, phases=())
JACOBI = SHORT.replace(coupling="jacobi")
QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"


class Recording:
    """A controller that records each decision it makes (its input, barrier values, V)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name
        self.decisions: list[Decision] = []

    def start(self, problem):
        self.inner.start(problem)
        return self

    def step(self, t: float, y: np.ndarray) -> Decision:
        d = self.inner.step(t, y)
        self.decisions.append(d)
        return d


@pytest.fixture(scope="module")
def slave():
    with plant_session(2) as s:
        yield s


def _columns(result: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The run's recorded (outputs, exogenous inputs, inputs), one row per step."""
    schema = RecordSchema.of(CCC, CCC.control_problem(result.scenario))
    data = result.trajectory.data[: result.trajectory.n]
    return data[:, schema.outputs], data[:, schema.exogenous], data[:, schema.inputs]


def _drive(
    scenario,
    exogenous: np.ndarray,
    inputs: np.ndarray,
    jacobi: bool = False,
    step0_exogenous: np.ndarray | None = None,
) -> np.ndarray:
    """The plant FMU driven by hand, without the master: per step set the exogenous inputs,
    read the outputs, set the input, step (Jacobi, after step 0: read the outputs first, as
    an engine hands them over between steps). The outputs read at each step."""
    outputs = []
    with FmuSlave(plant_fmu(CCC, 2)) as plant:
        plant.initialize(CCC.start_values(scenario))
        exo = plant.inputs(CCC.exogenous_names)
        u = plant.inputs(CCC.input_names)
        y = plant.outputs(CCC.measurement_names)
        for k in range(len(inputs)):
            if jacobi and k:
                outputs.append(y.read().copy())
            exo.values[:] = exogenous[k]
            exo.write()
            if not (jacobi and k):
                outputs.append(y.read().copy())
            if k == 0 and step0_exogenous is not None:  # measured, then the plant runs with it
                exo.values[:] = step0_exogenous
                exo.write()
            u.values[:] = inputs[k]
            u.write()
            plant.step(scenario.control_period)
    return np.array(outputs)


# -- Jacobi: the plant runs step k with the decision of step k-1 --------------------------------


@pytest.mark.parametrize("controller", ["cbf-clf-qp", "lbsc"])
def test_jacobi_applies_the_decision_of_the_step_before(slave, controller):
    recording = Recording(make_controller(controller, SHORT))
    result = run_episode(JACOBI, recording, slave=slave)
    assert result.completed and result.coupling == "jacobi"
    assert summarize(result, CCC).coupling == "jacobi"
    outputs, exogenous, inputs = _columns(result)
    decided = np.array([d.u for d in recording.decisions])
    assert len(decided) == SHORT.n_steps == len(inputs)
    np.testing.assert_array_equal(inputs[0], decided[0])  # step 0: the decision of t_0
    np.testing.assert_array_equal(inputs[1:], decided[:-1])  # then the one of step k-1
    assert not np.array_equal(inputs, decided)  # so the record does not hold the decisions
    # the barrier, CLF and GP columns stay those of each step's own decision
    schema = RecordSchema.of(CCC, CCC.control_problem(SHORT))
    data = result.trajectory.data
    np.testing.assert_array_equal(
        data[:, schema.barriers], [d.barrier_values for d in recording.decisions]
    )
    np.testing.assert_array_equal(data[:, schema.clf], [d.clf_value for d in recording.decisions])
    np.testing.assert_array_equal(data[:, schema.mu], [d.mu for d in recording.decisions])
    # an independent replay: the plant driven by hand with the recorded inputs gives exactly
    # the recorded outputs, so the plant really ran with what the record says
    np.testing.assert_array_equal(_drive(SHORT, exogenous, inputs, jacobi=True), outputs)


def test_gauss_seidel_records_the_decision_of_each_step(slave):
    recording = Recording(make_controller("cbf-clf-qp", SHORT))
    result = run_episode(SHORT, recording, slave=slave)
    assert result.coupling == "gauss-seidel" and not result.zero_first_inputs
    outputs, exogenous, inputs = _columns(result)
    np.testing.assert_array_equal(inputs, [d.u for d in recording.decisions])
    np.testing.assert_array_equal(_drive(SHORT, exogenous, inputs), outputs)


def test_jacobi_differs_from_gauss_seidel_by_a_little(slave):
    scenario = paper_scenario().replace(duration=8.0, phases=())
    runs = {}
    for c in ("gauss-seidel", "jacobi"):
        coupled = scenario.replace(coupling=c)
        runs[c] = run_episode(coupled, make_controller("cbf-clf-qp", coupled), slave=slave)
    gs, ja = (runs[c].trajectory for c in ("gauss-seidel", "jacobi"))
    assert gs.n == ja.n == scenario.n_steps
    headway = np.abs(gs["headway"] - ja["headway"])
    speed = np.abs(gs["v4"] - ja["v4"])
    assert headway.max() > 0.0 and speed.max() > 0.0  # not the same trajectory
    assert headway.max() < 0.5 and speed.max() < 0.25  # but one 20 ms delay apart


def test_the_scenario_says_the_coupling_and_an_engine_needs_jacobi(slave):
    """The coupling is the scenario's; settings that run or emulate an engine (Jacobi) refuse
    a Gauss-Seidel scenario (``settings.for_scenario`` gives the one the engine runs)."""
    result = run_episode(JACOBI, make_controller("cbf-clf-qp", JACOBI), slave=slave)
    assert result.coupling == "jacobi"
    libcosim = RunSettings(emulation=LIBCOSIM)
    with pytest.raises(ConfigError, match=r"engine 'libcosim' is Jacobi, the scenario says"):
        run_episode(SHORT, make_controller("cbf-clf-qp", SHORT), slave=slave, settings=libcosim)
    assert libcosim.for_scenario(SHORT) == JACOBI
    with pytest.raises(ConfigError, match=r"coupling: 'parallel' is not one of"):
        bad = SHORT.replace(coupling="parallel")
        run_episode(bad, make_controller("cbf-clf-qp", SHORT), slave=slave)


def test_a_controller_error_still_ends_a_jacobi_run_at_its_step(slave):
    class Failing(Recording):
        def step(self, t, y):
            if len(self.decisions) == 17:
                raise RuntimeError("boom")
            return super().step(t, y)

    result = run_episode(JACOBI, Failing(make_controller("cbf-clf-qp", JACOBI)), slave=slave)
    assert result.status == "controller-error" and result.failed_step == 17
    assert result.trajectory.n == 17


# -- FMPy's SSP start: every plant input 0 over step 0 ------------------------------------------


def test_zero_first_inputs_runs_step_zero_with_zero_inputs(slave):
    """FMPy's emulation (RunSettings(emulation=FMPY_SSP)): every plant input 0 over step 0."""
    coupling = "jacobi"
    recording = Recording(make_controller("cbf-clf-qp", JACOBI))
    fmpy = RunSettings(emulation=FMPY_SSP)
    result = run_episode(JACOBI, recording, slave=slave, settings=fmpy)
    assert result.completed and result.zero_first_inputs
    outputs, exogenous, inputs = _columns(result)
    scheduled = CCC.exogenous_inputs(SHORT).values
    assert np.any(scheduled[0] != 0.0)  # f_roll: so zeros are a change
    np.testing.assert_array_equal(exogenous[0], 0.0)
    np.testing.assert_array_equal(inputs[0], 0.0)
    np.testing.assert_array_equal(exogenous[1:], scheduled[1 : len(exogenous)])
    decided = np.array([d.u for d in recording.decisions])
    later = decided[:-1] if coupling == "jacobi" else decided[1:]
    np.testing.assert_array_equal(inputs[1:], later)
    # by hand: the controller measures t_0 under the scheduled exogenous inputs (the exported
    # controller's start values), the plant runs step 0 with zeros, then the schedule and the
    # recorded u
    hand_u = np.vstack([np.zeros_like(decided[:1]), later])
    driven = _drive(
        SHORT,
        scheduled[: len(inputs)],
        hand_u,
        jacobi=coupling == "jacobi",
        step0_exogenous=np.zeros_like(scheduled[0]),
    )
    np.testing.assert_array_equal(driven, outputs)
    normal = run_episode(JACOBI, make_controller("cbf-clf-qp", JACOBI), slave=slave)
    assert not np.array_equal(_columns(normal)[0][1], outputs[1])  # step 0 really ran otherwise


# -- scenario files, replay files, the command line ----------------------------------------------


def test_coupling_round_trips_through_a_scenario_file(tmp_path):
    assert scenario_to_dict(SHORT)["coupling"] == "gauss-seidel"
    path = save_scenario(SHORT.replace(coupling="jacobi"), tmp_path / "jacobi.toml")
    assert tomllib.loads(path.read_text())["coupling"] == "jacobi"
    loaded = CCC.load_scenario(path)
    assert loaded.coupling == "jacobi" and loaded == SHORT.replace(coupling="jacobi")
    text = path.read_text().replace('coupling = "jacobi"', 'coupling = "parallel"')
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ConfigError) as err:
        CCC.load_scenario(tmp_path / "bad.toml")
    message = str(err.value)
    assert "coupling: 'parallel' is not one of ['gauss-seidel', 'jacobi']" in message
    assert "bad.toml" in message


def test_coupling_round_trips_through_a_replay_file(tmp_path):
    scenario = SHORT.replace(coupling="jacobi")
    outcome = ScenarioOutcome(
        key="k",
        name=scenario.name,
        controller="cbf-clf-qp",
        status="failed",
        scenario=scenario_to_dict(scenario),
        margins={"SAF-H1": -1.0},
        verdicts={"SAF-H1": "fail"},
    )
    written = with_replay(outcome, tmp_path, "ccc")
    assert written.replay_file is not None
    replay = load_replay(tmp_path / written.replay_file)
    assert replay.scenario == scenario and replay.scenario.coupling == "jacobi"
    assert (replay.controller, replay.failing) == ("cbf-clf-qp", ("SAF-H1",))


def test_an_invalid_coupling_on_the_command_line_exits_2_without_a_traceback(tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["simulate", "--controller", "lbsc", "--coupling", "parallel", "--out", str(tmp_path)])
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert "--coupling" in err and "'gauss-seidel'" in err and "Traceback" not in err
    text = save_scenario(SHORT, tmp_path / "s.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('coupling = "gauss-seidel"', 'coupling = "parallel"'))
    argv = ["simulate", "--controller", "lbsc", "--scenario", str(bad)]
    code = main([*argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "coupling: 'parallel' is not one of" in err and "Traceback" not in err


def test_simulate_with_coupling_overrides_the_scenario_and_says_so(tmp_path, capsys):
    scenario = save_scenario(SHORT.replace(duration=1.0), tmp_path / "s.toml")
    out = tmp_path / "sim"
    argv = ["simulate", "--controller", "cbf-clf-qp", "--scenario", str(scenario)]
    assert main([*argv, "--coupling", "jacobi", "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[0])["coupling"] == "jacobi"
    assert json.loads((out / "summary.json").read_text())["coupling"] == "jacobi"
    assert main([*argv, "--out", str(out)]) == 0  # the scenario's: gauss-seidel
    assert json.loads((out / "summary.json").read_text())["coupling"] == "gauss-seidel"


def test_compare_and_report_with_coupling_say_it(tmp_path, capsys):
    phases = tuple(Phase(name=f"phase {i}", start=i - 1.0, end=float(i)) for i in (1, 2, 3))
    scenario = save_scenario(SHORT.replace(duration=3.0, phases=phases), tmp_path / "s.toml")
    out = tmp_path / "compare"
    argv = ["--scenario", str(scenario), "--coupling", "jacobi"]
    assert main(["compare", *argv, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coupling"] == "jacobi"
    assert {s["coupling"] for s in summary["controllers"].values()} == {"jacobi"}
    out = tmp_path / "report"
    assert main(["report", *argv, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["coupling"] == "jacobi"
    assert {s["coupling"] for s in summary["controllers"].values()} == {"jacobi"}
    html = (out / "report.html").read_text()
    assert "&middot; coupling: jacobi</p>" in html


def test_help_states_the_coupling_semantics(capsys):
    for command in ("simulate", "compare", "report", "verify"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "--coupling {gauss-seidel,jacobi}" in text, command
        assert "step k-1" in text and "default: the scenario's" in text, command


# -- campaigns and reports ------------------------------------------------------------------------


def test_a_campaign_coupling_reaches_the_base_and_every_drawn_scenario(tmp_path):
    plan = resolve_plan(
        CampaignOptions(controller="lbsc", out=tmp_path, campaign=QUICK, coupling="jacobi")
    )
    gauss = resolve_plan(CampaignOptions(controller="lbsc", out=tmp_path, campaign=QUICK))
    assert plan.coupling == plan.base.coupling == "jacobi" and gauss.coupling == "gauss-seidel"
    assert plan.campaign_id() != gauss.campaign_id()  # stored results are not shared
    tasks = statistical_tasks(plan, set())
    assert tasks and all(t.scenario["coupling"] == "jacobi" for t in tasks)
    with pytest.raises(ConfigError, match="coupling: 'x' is not one of"):
        resolve_plan(CampaignOptions(controller="lbsc", out=tmp_path, campaign=QUICK, coupling="x"))


def test_diff_shows_a_coupling_change_as_evidence():
    old = {"provenance": {"code_version": "1", "coupling": "gauss-seidel"}}
    new = {"provenance": {"code_version": "1", "coupling": "jacobi"}}
    (change,) = diff_summaries(old, new).provenance
    assert (change.field, change.old, change.new, change.evidence) == (
        "coupling",
        "gauss-seidel",
        "jacobi",
        True,
    )
    # a campaign from before the coupling was recorded ran under gauss-seidel
    assert diff_summaries({"provenance": {"code_version": "1"}}, old).provenance == ()
    (change,) = diff_summaries({"provenance": {"code_version": "1"}}, new).provenance
    assert change.old == "gauss-seidel" and change.new == "jacobi"


def test_a_jacobi_verify_campaign_records_its_coupling_and_replay_reproduces_it(tmp_path, capsys):
    out = tmp_path / "campaign"
    argv = [
        "verify", "--controller", "cbf-clf-qp", "--campaign", str(QUICK), "--examples", "6",
        "--workers", "1", "--no-compare", "--no-progress", "--coupling", "jacobi",
        "--out", str(out),
    ]  # fmt: skip
    assert main(argv) == 1  # the nominal-model controller fails some of these
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coupling"] == "jacobi" and summary["provenance"]["coupling"] == "jacobi"
    assert "coupling: jacobi" in (out / "report.html").read_text()
    replays = sorted((out / "counterexamples").glob("*.toml"))
    assert replays
    for path in replays:
        assert tomllib.loads(path.read_text())["coupling"] == "jacobi"
        assert load_replay(path).scenario.coupling == "jacobi"
    capsys.readouterr()
    assert main(["replay", str(replays[0]), "--out", str(tmp_path / "case")]) == 1
    printed = capsys.readouterr().out
    assert "reproduced" in printed and "NOT reproduced" not in printed
    assert "coupling: jacobi" in (tmp_path / "case" / "case.html").read_text()
