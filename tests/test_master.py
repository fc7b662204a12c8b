"""The co-simulation master: the record, sensors, and surviving a controller or FMU failure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fmpy.util import read_csv

from lbsc_fmi.binding.session import plant_session
from lbsc_fmi.control.base import Decision
from lbsc_fmi.engines.run import EngineObservation, _diagnostics_by_type, record_observation
from lbsc_fmi.export.controller import controller_interface
from lbsc_fmi.export.runtime import diagnostics
from lbsc_fmi.master.cosim import RunResult, run_episode
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.sensors import SensorModel
from lbsc_fmi.problems.ccc import V2V_SIGNALS, CccProblem, binding, paper_scenario
from lbsc_fmi.problems.ccc.plant import OUTPUTS
from lbsc_fmi.record import schema as record_schema
from lbsc_fmi.record.columns import ColumnGroup, ColumnKind
from lbsc_fmi.record.schema import TIMING_COLUMNS, RecordSchema
from lbsc_fmi.scenario import Fault, Sensors
from lbsc_fmi.settings import LIBCOSIM, RunSettings

CCC = binding()

SHORT = paper_scenario().replace(duration=4.0, phases=())


class Hold:
    """Applies a fixed force; raises at a chosen step; or returns a chosen input there."""

    name = "hold"

    def __init__(
        self, u: float = 400.0, raise_at: int | None = None, bad_at: int | None = None
    ) -> None:
        self.u, self.raise_at, self.bad_at = u, raise_at, bad_at

    def start(self, problem):
        self.k = 0
        self.seen = []
        return self

    def step(self, t, y):
        self.seen.append(y.copy())
        k, self.k = self.k, self.k + 1
        if k == self.raise_at:
            raise RuntimeError("controller blew up")
        u = float("nan") if k == self.bad_at else self.u
        return Decision(
            u=np.array([u]), barrier_values=np.zeros(2), clf_value=0.0, slack_safety=0.0, slack_stability=0.0,
            safety_residual=-1.0, mu=np.zeros(2), sigma=np.ones(2), qp_status=0, qp_time=1e-6,
            u_ref=np.zeros(1), stability_traded=False,
        )  # fmt: skip


@pytest.fixture(scope="module")
def slave():
    with plant_session(2) as s:
        yield s


def test_record_has_named_columns_and_true_error(slave):
    result = run_episode(SHORT, Hold(), slave=slave)
    assert result.completed and result.trajectory.n == SHORT.n_steps
    traj = result.trajectory
    assert (
        traj.columns[0] == "time"
        and "error_car4" in traj.columns
        and "safety_residual" in traj.columns
    )
    np.testing.assert_allclose(traj["time"], np.arange(SHORT.n_steps) * SHORT.control_period)
    assert np.all(traj["u4"] == 400.0)
    # car 4's true model error = true acceleration - believed one (f_roll 0.2, no drag, no grade)
    p, k = SHORT.plant, 50
    v4 = traj["v4"][k]
    true_a4 = (400.0 - (p.f0 + p.f1 * v4 + p.f2 * v4**2) - 0.015 * p.M * p.g) / p.M
    believed_a4 = 400.0 / p.M - 0.2 * p.g
    assert traj["error_car4"][k] == pytest.approx(true_a4 - believed_a4, rel=1e-9)


def test_controller_exception_ends_run_cleanly(slave, tmp_path):
    result = run_episode(SHORT, Hold(raise_at=37), slave=slave)
    assert result.status == "controller-error" and result.failed_step == 37
    assert "RuntimeError: controller blew up" in result.reason
    assert result.trajectory.n == 37  # every completed step kept
    path = result.trajectory.to_csv(tmp_path / "partial.csv")
    table = read_csv(path)
    assert len(table) == 37 and table.dtype.names[0] == "time"
    # the slave is reusable afterwards
    assert run_episode(SHORT, Hold(), slave=slave).completed


def test_non_finite_input_is_caught_before_the_fmu(slave):
    result = run_episode(SHORT, Hold(bad_at=5), slave=slave)
    assert result.status == "controller-error" and result.failed_step == 5
    assert "non-finite input" in result.reason and result.trajectory.n == 5


def _run_with_fault(slave, at: int, fault, core: str) -> RunResult:
    """An episode in which ``fault()`` runs just before the ``at``-th doStep (1-based), after
    the master has set that step's exogenous inputs: injected from the controller's step,
    which runs between the master's reading of the outputs and its setting u and stepping
    (on both cores: the compiled one makes those FMI calls from C)."""
    hold = Hold()
    calls = {"n": 0}

    class Faulty:
        name = "faulty"

        def start(self, problem):
            hold.start(problem)
            return self

        def step(self, t, y):
            calls["n"] += 1
            if calls["n"] == at:
                fault()
            return hold.step(t, y)

    return run_episode(SHORT, Faulty(), slave=slave, settings=RunSettings(core=core))


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_fmu_error_ends_run_cleanly(slave, core):
    """An FMU whose doStep fails mid-run (the wrong communication point, forced)."""

    def wrong_point():
        slave.time += 1.0  # the FMU refuses a doStep from a wrong point

    result = _run_with_fault(slave, 20, wrong_point, core)
    assert result.status == "fmu-error" and result.failed_step == 19
    assert "DoStep returned Error" in result.reason and result.trajectory.n == 20


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_fmu_discard_ends_run_cleanly(slave, core):
    """An FMU that discards a step mid-run (its state would overflow: a grade of 1e308 forced
    in after the master set the inputs): the run ends with the FMU's reason, partial record kept."""
    grade = slave.inputs(["g_dtheta"])

    def overflowing_grade():
        grade.values[0] = 1e308
        grade.write()

    result = _run_with_fault(slave, 30, overflowing_grade, core)
    assert result.status == "fmu-error" and result.failed_step == 29
    assert "DoStep returned Discard" in result.reason and "non-finite" in result.reason
    assert result.trajectory.n == 30 and np.isfinite(result.trajectory["p4"]).all()
    assert run_episode(SHORT, Hold(), slave=slave).completed  # the slave is reusable


def test_sensor_noise_and_faults():
    n = 200
    history = np.tile(np.arange(n, dtype=float)[:, None], (1, len(OUTPUTS)))
    faults = (
        Fault(kind="dropout", start=1.0, duration=0.5),
        Fault(kind="stuck", start=2.0, duration=0.4, signal="v4"),
        Fault(kind="delay", start=3.0, duration=0.5, delay=0.1),
    )
    model = SensorModel(Sensors(faults=faults), CCC.measurements, n, 0.02)
    v2v = [OUTPUTS.index(s) for s in V2V_SIGNALS]
    v4 = OUTPUTS.index("v4")
    y = model.measure(60, history)  # inside the dropout (steps 50..74): frozen at step 49
    assert np.all(y[v2v] == 49) and y[v4] == 60
    y = model.measure(110, history)  # v4 stuck since step 100
    assert y[v4] == 100 and np.all(y[v2v] == 110)
    y = model.measure(160, history)  # V2V 5 steps late
    assert np.all(y[v2v] == 155) and y[v4] == 160
    assert np.all(model.measure(199, history) == 199)
    noisy = SensorModel(Sensors(velocity_noise=0.5, seed=3), CCC.measurements, n, 0.02)
    samples = np.array([noisy.measure(k, np.zeros((n, len(OUTPUTS)))) for k in range(n)])
    assert samples[:, v4].std() == pytest.approx(0.5, rel=0.15)
    assert np.all(samples[:, OUTPUTS.index("p3")] == 0.0)  # positions carry no velocity noise
    assert np.all(samples[:, OUTPUTS.index("headway")] == 0.0)


def test_controller_sees_measurements_master_records_truth(slave):
    noisy = SHORT.replace(sensors=Sensors(position_noise=1.0, seed=1))
    hold = Hold()
    result = run_episode(noisy, hold, slave=slave)
    seen = np.array(hold.seen)
    truth = result.trajectory.data[:, 1 : 1 + len(OUTPUTS)]
    p3 = OUTPUTS.index("p3")
    assert np.std(seen[:, p3] - truth[:, p3]) == pytest.approx(1.0, rel=0.2)
    assert np.array_equal(seen[:, OUTPUTS.index("v3")], truth[:, OUTPUTS.index("v3")])


def test_trajectory_csv_round_trip(tmp_path):
    traj = Trajectory(RecordSchema.of(CCC, CccProblem(SHORT)).columns, 3)
    traj.data[:] = np.arange(3 * len(traj.columns)).reshape(3, -1) / 7.0
    traj.n = 3
    back = Trajectory.from_csv(traj.to_csv(tmp_path / "t.csv"))
    assert back.columns == traj.columns and np.array_equal(back.data, traj.data)


# -- the one column table: every consumer derives from it ---------------------------------------


class Varied(Hold):
    """Hold's input, with barrier values, GP means and QP codes that change every step."""

    def start(self, problem):
        self.decisions = []
        return super().start(problem)

    def step(self, t, y):
        d = super().step(t, y)
        k = self.k
        d = dataclasses.replace(
            d, barrier_values=[0.5 * k, -1.0 / k], mu=[k / 3, -k / 7], qp_status=k % 4
        )
        self.decisions.append(d)
        return d


def test_every_decision_field_has_its_columns_in_the_table():
    sources = {kind.source for group in record_schema.TABLE for kind in group.kinds}
    # u: the record holds the input the plant ran with, which the master decides (Jacobi)
    assert {f.name for f in dataclasses.fields(Decision)} - sources == {"u"}
    assert TIMING_COLUMNS == ("step_time_us", "step_cpu_us", "qp_time_us")
    schema = RecordSchema.of(CCC, CccProblem(SHORT))
    assert schema.record.timing == TIMING_COLUMNS
    assert schema.diagnostics.integer == ("stability_traded", "qp_status")


def _extended_table() -> tuple[ColumnGroup, ...]:
    """The table with a new group (per barrier, after the barriers), a new kind interleaved
    per channel (after sigma) and a new integer column (before qp_status)."""
    table = list(record_schema.TABLE)
    keys = [group.kinds[0].key for group in table]
    channels = keys.index("mu")
    mu, sigma, error = table[channels].kinds
    twice = ColumnKind("mu_twice", "mu2_{}", "mu", scale=2.0, exported=True)
    table[channels] = dataclasses.replace(table[channels], kinds=(mu, sigma, twice, error))
    again = ColumnKind("status_again", source="qp_status", exported=True, integer=True)
    table.insert(keys.index("qp_status"), ColumnGroup(lambda _: ("status_again",), (again,), True))
    margin = ColumnKind("margin", "margin_{}", "barrier_values", scale=-1.0, exported=True)
    table.insert(keys.index("barriers") + 1, ColumnGroup(lambda p: p.barriers, (margin,)))
    return tuple(table)


def test_a_new_table_row_reaches_every_consumer(slave, monkeypatch):
    """Edit a copy of the table, nothing else: the record's columns, the master's fill, the
    exported controller's diagnostics and the engines' recorder all follow."""
    old = RecordSchema.of(CCC, CCC.control_problem(SHORT))
    monkeypatch.setattr(record_schema, "TABLE", _extended_table())
    new = RecordSchema.of(CCC, CCC.control_problem(SHORT))
    cols = old.columns
    per_channel = [f"{k}_{ch}" for ch in ("car4", "car3") for k in ("mu", "sigma", "mu2", "error")]
    assert new.columns == (
        *cols[: old.barriers.stop],
        "margin_h1",
        "margin_h2",
        *cols[old.barriers.stop : old.mu.start],
        *per_channel,
        "status_again",
        *cols[old.qp_status :],
    )
    # the master fills the new columns from the decisions
    varied = Varied()
    result = run_episode(SHORT, varied, slave=slave)
    traj, decided = result.trajectory, varied.decisions
    assert result.completed and traj.columns == new.columns
    b = np.array([d.barrier_values for d in decided])
    mu = np.array([d.mu for d in decided])
    np.testing.assert_array_equal(traj.data[:, new.margin], -b)
    np.testing.assert_array_equal(traj.data[:, new.barriers], b)
    np.testing.assert_array_equal(traj.data[:, new.mu_twice], 2 * mu)
    np.testing.assert_array_equal(traj.data[:, new.mu], mu)
    np.testing.assert_array_equal(traj["status_again"], [d.qp_status for d in decided])
    np.testing.assert_array_equal(traj["status_again"], traj["qp_status"])
    np.testing.assert_array_equal(traj.data[:, old.outputs], traj.data[:, new.outputs])
    # the exported controller outputs them, with the values the record holds
    names = new.diagnostics.names
    assert controller_interface(CCC, SHORT) == names
    assert {"margin_h1", "mu2_car3", "status_again"} <= set(names)
    assert not any(n.startswith("error_") for n in names)
    timed = [j for j, n in enumerate(names) if n in TIMING_COLUMNS]
    for k in (0, 7, SHORT.n_steps - 1):
        row = traj.data[k]
        wall, cpu = row[traj.index["step_time_us"]] / 1e6, row[traj.index["step_cpu_us"]] / 1e6
        out = diagnostics(decided[k], wall, cpu, new.diagnostics)
        expected = np.array([row[traj.index[n]] for n in names])
        np.testing.assert_array_equal(np.delete(out, timed), np.delete(expected, timed))
    # an engine reads the new integer output as an Integer and records it
    real, integer = _diagnostics_by_type(CCC, SHORT)
    assert integer == ["stability_traded", "status_again", "qp_status"]
    assert sorted(real + integer) == sorted(names)
    data = traj.data
    seen = EngineObservation(
        outputs=data[:, new.outputs],
        inputs=data[:, new.inputs],
        exogenous=data[:, new.exogenous],
        decisions={n: traj[n] for n in names},
    )
    engine = record_observation(CCC, SHORT, "hold", seen, engine=LIBCOSIM, wall_time=0.0)
    assert engine.trajectory.columns == new.columns
    for n in names:
        np.testing.assert_array_equal(engine.trajectory[n], traj[n])
