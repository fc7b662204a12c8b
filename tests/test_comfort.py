"""Comfort requirements (COMF-JERK, COMF-ACCEL, COMF-CHATTER): each monitor against a closed
form on synthetic trajectories, the speed-dependent bound, the catalogue entries of both
problems, the road-smoothness assumptions, and the paper scenario's controllers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.base import CONTROLLERS
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.problems.ccc.scenario import GradeSegment
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.verification.requirements import monitors
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict, load_catalogue
from lbsc_fmi.verification.requirements.comfort import SpeedBound, phase_comfort, window_mean
from lbsc_fmi.verification.requirements.envelope import EnvelopeContext, check_kinds

CCC = load_problem("ccc")
ACC = load_problem("acc")
PAPER = CCC.load_scenario()
H = PAPER.control_period
REQ = {r.id: r for r in load_catalogue(None, CCC).requirement}
ENV = {a.id: a for a in load_catalogue(None, CCC).assumption}
COMFORT = ("COMF-JERK", "COMF-ACCEL", "COMF-CHATTER")
#: the paper's LBSC as published (``lbsc`` is the smooth one when the registry has both)
PAPER_LBSC = "lbsc-paper" if "lbsc-paper" in CONTROLLERS else "lbsc"


def _trajectory(n: int, binding=CCC, scenario=PAPER, **columns) -> Trajectory:
    traj = Trajectory(RecordSchema.of(binding, binding.control_problem(scenario)).columns, n)
    traj.n = n
    traj.data[:] = 0.0
    traj.data[:, 0] = np.arange(n) * scenario.control_period
    traj.data[:, traj.index["safety_residual"]] = -1.0  # no barrier row binds, unless given
    # COMF-JERK judges the commanded acceleration (the input over the believed 1650 kg): give
    # the command the acceleration the test states, unless it states the input itself
    for accel, force in (("a4", "u4"), ("a", "F_w")):
        if accel in columns and force not in columns and force in traj.index:
            columns = {**columns, force: np.asarray(columns[accel]) * 1650.0}
    for name, values in columns.items():
        traj.data[:, traj.index[name]] = values
    return traj


def _margin(rid: str, traj: Trajectory) -> float | None:
    return monitors.margin(REQ[rid], traj, PAPER, CCC)


def _worst(rid: str, traj: Trajectory) -> float | None:
    return monitors.worst_time(REQ[rid], traj, PAPER, CCC)


T = np.arange(500) * H  # 10 s


# -- the speed-dependent bound ------------------------------------------------------------------


def test_speed_bound_is_flat_outside_and_linear_between():
    b = SpeedBound(high=2.5, low=5.0, speed_high=20.0, speed_low=5.0)
    speeds = np.array([0.0, 5.0, 8.0, 12.5, 20.0, 35.0])
    expected = [5.0, 5.0, 5.0 - 2.5 * 3 / 15, 3.75, 2.5, 2.5]
    np.testing.assert_allclose(b.at(speeds), expected, rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match="speed_low"):
        SpeedBound(high=2.5, low=5.0, speed_high=5.0, speed_low=5.0)


def test_window_mean_is_the_trapezoidal_mean():
    x = np.arange(10.0) ** 2
    k = 3
    expected = [np.trapezoid(x[i : i + k + 1]) / k for i in range(len(x) - k)]
    np.testing.assert_allclose(window_mean(x, k), expected)
    assert window_mean(x, 10).size == 0


# -- jerk ----------------------------------------------------------------------------------


def test_jerk_of_a_ramp_is_its_slope():
    for slope in (0.8, -0.8):
        traj = _trajectory(T.size, a4=slope * T, v4=30.0)  # above speed_high: bound 2.5
        assert _margin("COMF-JERK", traj) == pytest.approx(2.5 - 0.8, abs=1e-9)
    steep = _trajectory(T.size, a4=3.0 * T, v4=30.0)
    assert _margin("COMF-JERK", steep) == pytest.approx(-0.5, abs=1e-9)


def test_comfort_yields_to_an_active_barrier_row():
    """Windows (jumps) touching a step whose barrier row binds are not judged."""
    a = np.where(T >= 3.0, 1.5, 0.0)  # a step: 1.5 m/s3 over every 1-s window across 3 s
    residual = np.full(T.size, -1.0)
    base = _trajectory(T.size, a4=a, v4=30.0, safety_residual=residual)
    assert _margin("COMF-JERK", base) == pytest.approx(2.5 - 1.5, abs=1e-9)
    steep = _trajectory(T.size, a4=3.0 * a, v4=30.0, safety_residual=residual)
    assert _margin("COMF-JERK", steep) == pytest.approx(2.5 - 4.5, abs=1e-9)
    active = residual.copy()
    active[round(3.0 / H)] = 0.0  # the barrier binds at the step itself
    excused = _trajectory(T.size, a4=3.0 * a, v4=30.0, safety_residual=active)
    assert _margin("COMF-JERK", excused) == pytest.approx(2.5, abs=1e-9)
    u = np.where(T >= 3.0, 1000.0, 0.0)
    jumps = _trajectory(T.size, u4=u, safety_residual=residual)
    assert _margin("COMF-CHATTER", jumps) == pytest.approx(250.0 - 1000.0)
    assert _margin("COMF-CHATTER", _trajectory(T.size, u4=u, safety_residual=active)) == 250.0
    # a record without QP rows (GPAS: NaN) is judged everywhere
    nan = _trajectory(T.size, u4=u, safety_residual=np.full(T.size, np.nan))
    assert _margin("COMF-CHATTER", nan) == pytest.approx(250.0 - 1000.0)


def test_jerk_of_a_step_and_its_worst_time():
    """A step of 1.5 m/s2 at t = 3 s: every 1-s window across it sees 1.5 m/s3; the first
    such window starts at 2 s. At 12.5 m/s the bound is 3.75 m/s3."""
    a = np.where(T >= 3.0 - 1e-9, 1.5, 0.0)
    traj = _trajectory(T.size, a4=a, v4=12.5)
    assert _margin("COMF-JERK", traj) == pytest.approx(3.75 - 1.5)
    assert _worst("COMF-JERK", traj) == pytest.approx(2.0)
    slow = _trajectory(T.size, a4=6.0 * a, v4=2.0)  # 9 m/s3 against 5 at low speed
    assert _margin("COMF-JERK", slow) == pytest.approx(5.0 - 9.0)


def test_a_run_shorter_than_the_window_is_one_window():
    """40 samples (0.78 s) against a 1-s window: the jerk over the whole run."""
    short = _trajectory(40, a4=np.arange(40) * H * 1.0, v4=20.0)
    assert _margin("COMF-JERK", short) == pytest.approx(2.5 - 1.0)
    assert _margin("COMF-ACCEL", _trajectory(80, a4=1.5, v4=20.0)) == pytest.approx(0.5)
    assert _margin("COMF-JERK", _trajectory(1, v4=20.0)) is None


# -- acceleration ---------------------------------------------------------------------------


def test_acceleration_margin_is_the_distance_to_the_nearer_bound():
    assert _margin("COMF-ACCEL", _trajectory(T.size, a4=1.2, v4=30.0)) == pytest.approx(0.8)
    # braking at 4 m/s2: 0.5 beyond 3.5 at speed, 1 inside 5 when slow
    assert _margin("COMF-ACCEL", _trajectory(T.size, a4=-4.0, v4=30.0)) == pytest.approx(-0.5)
    assert _margin("COMF-ACCEL", _trajectory(T.size, a4=-4.0, v4=5.0)) == pytest.approx(1.0)
    assert _margin("COMF-ACCEL", _trajectory(T.size, a4=-4.0, v4=12.5)) == pytest.approx(0.25)


def test_acceleration_is_averaged_over_the_window():
    """A 3 m/s2 step at 3 s: the 2-s mean reaches 3 in the first window inside it (3 s);
    a 0.2-s pulse of 5 m/s2 averages to about 0.5 and passes."""
    step = _trajectory(T.size, a4=np.where(T >= 3.0 - 1e-9, 3.0, 0.0), v4=25.0)
    assert _margin("COMF-ACCEL", step) == pytest.approx(2.0 - 3.0)
    assert _worst("COMF-ACCEL", step) == pytest.approx(3.0)
    pulse = np.where((T >= 4.0 - 1e-9) & (T < 4.2 - 1e-9), 5.0, 0.0)
    assert _margin("COMF-ACCEL", _trajectory(T.size, a4=pulse, v4=25.0)) == pytest.approx(
        2.0 - 5.0 * 10 / 100, abs=1e-9
    )


# -- chatter -------------------------------------------------------------------------------


def _sawtooth(n: int, rise: float, teeth: int) -> np.ndarray:
    """Rises by ``rise`` per step for ``teeth`` steps, then falls back at once."""
    return rise * (np.arange(n) % (teeth + 1))


def test_input_jumps_of_a_sawtooth():
    u = _sawtooth(110, 10.0, 10)  # falls by 100 N every 11th step, first after step 10
    traj = _trajectory(110, u4=u)
    assert _margin("COMF-CHATTER", traj) == pytest.approx(250.0 - 100.0)
    assert _worst("COMF-CHATTER", traj) == pytest.approx(10 * H)
    big = _trajectory(110, u4=_sawtooth(110, 40.0, 10))  # falls by 400 N
    assert _margin("COMF-CHATTER", big) == pytest.approx(250.0 - 400.0)
    assert _margin("COMF-CHATTER", _trajectory(1, u4=0.0)) is None


def test_phase_figures_of_a_sawtooth_and_a_ramp():
    n, rise, teeth = 110, 40.0, 10
    t = np.arange(n) * H
    u = _sawtooth(n, rise, teeth)
    a = 0.5 * t  # per-step jerk 0.5 m/s3 everywhere
    falls = sum(1 for k in range(n - 1) if k % (teeth + 1) == teeth)
    rows = phase_comfort(t, u, a, [("all", 0.0, math.inf), ("none", 50.0, 60.0)], jump_max=250.0)
    whole = rows[0]
    assert whole.total_variation == pytest.approx((n - 1 - falls) * rise + falls * rise * teeth)
    assert whole.max_jump == pytest.approx(rise * teeth) and whole.jumps_above == falls
    assert whole.rms_step_jerk == pytest.approx(0.5)
    assert whole.worst_jerk == pytest.approx(0.5)
    assert whole.accel_min == pytest.approx(0.5)  # mean of 0.5 t over [0, 2 s]
    assert whole.accel_max == pytest.approx(0.5 * (t[-101] + 1.0))
    assert rows[1].total_variation is None and rows[1].worst_jerk is None


# -- catalogue and envelope ---------------------------------------------------------------------


@pytest.mark.parametrize("problem", ["ccc", "acc"])
def test_both_catalogues_have_the_comfort_requirements(problem):
    binding = load_problem(problem)
    catalogue = load_catalogue(None, binding)
    by_id = {r.id: r for r in catalogue.requirement}
    assert set(COMFORT) <= set(by_id)
    assert [by_id[r].monitor for r in COMFORT] == ["jerk", "acceleration", "input_jumps"]
    for rid in COMFORT:
        r = by_id[rid]
        assert r.rationale and "ISO 15622" in r.rationale and 0 < r.target < 1
    jerk = by_id["COMF-JERK"].params
    assert (jerk.jerk_max_high, jerk.jerk_max_low, jerk.window) == (2.5, 5.0, 1.0)
    accel = by_id["COMF-ACCEL"].params
    assert (accel.accel_max, accel.decel_max_high, accel.decel_max_low, accel.window) == (
        2.0,
        3.5,
        5.0,
        2.0,
    )
    assert by_id["COMF-CHATTER"].params.input == binding.inputs[0].name


def _edited(rid: str, **fields):
    data = load_catalogue(None, CCC).to_dict()
    for r in data["requirement"]:
        if r["id"] == rid:
            r.update(fields)
    return data


@pytest.mark.parametrize(
    ("rid", "fields", "message"),
    [
        ("COMF-JERK", {"speed_low": 25.0}, r"COMF-JERK.*speed_low \(25 m/s\) must be below"),
        ("COMF-CHATTER", {"window": 1.0}, r"COMF-CHATTER.*window does not apply"),
        ("SAF-H1", {"jump_max": 1.0}, r"SAF-H1.*jump_max does not apply to monitor 'barrier'"),
        ("COMF-ACCEL", {"accel_max": None}, r"COMF-ACCEL.*accel_max is required"),
    ],
)
def test_malformed_comfort_entries_are_named(rid, fields, message):
    data = _edited(rid, **fields)
    for r in data["requirement"]:
        for k in [k for k, v in r.items() if v is None]:
            del r[k]
    with pytest.raises(ConfigError, match=message):
        catalogue_from_dict(data, CCC)


def _with(req, **params):
    return dataclasses.replace(req, params=dataclasses.replace(req.params, **params))


def test_a_signal_the_problem_does_not_have_is_named():
    req = _with(REQ["COMF-JERK"], signal="a9")
    with pytest.raises(ConfigError, match=r"COMF-JERK\.signal: 'a9' is not a plant output or"):
        monitors.margin(req, _trajectory(T.size, v4=20.0), PAPER, CCC)
    req = _with(REQ["COMF-CHATTER"], input="a4")
    with pytest.raises(ConfigError, match=r"COMF-CHATTER\.input: 'a4' is not a control input"):
        monitors.margin(req, _trajectory(T.size), PAPER, CCC)


def test_acc_monitors_read_the_acc_signals():
    sc = ACC.load_scenario()
    req = {r.id: r for r in load_catalogue(None, ACC).requirement}
    traj = _trajectory(T.size, ACC, sc, a=0.8 * T, v=30.0)
    assert monitors.margin(req["COMF-JERK"], traj, sc, ACC) == pytest.approx(1.7, abs=1e-9)
    saw = _trajectory(T.size, ACC, sc, a=0.8 * T, v=30.0, F_w=_sawtooth(T.size, 10.0, 10))
    assert monitors.margin(req["COMF-CHATTER"], saw, sc, ACC) == pytest.approx(150.0)


def _violation(assumption_id: str, scenario) -> str | None:
    a = ENV[assumption_id]
    return check_kinds(CCC)[a.check].check(a.params, EnvelopeContext(CCC, scenario))


def test_road_smoothness_is_judged_over_the_window():
    """The paper's grade starts with a step of -1.07 m/s2 and moves 2.02 m/s2 within 1 s:
    inside. A 3 m/s2 step of the grade is outside, named with its time."""
    assert _violation("ENV-GRADE-SMOOTH", PAPER) is None
    assert _violation("ENV-ROLL-SMOOTH", PAPER) is None
    road = dataclasses.replace(PAPER.road, grade=(GradeSegment(start=30.0, end=50.0, offset=-3.0),))
    found = _violation("ENV-GRADE-SMOOTH", PAPER.replace(road=road))
    assert found is not None
    assert "g_dtheta falls at 3/s over 1 s at t=29.0" in found and "rises at 3/s" in found


# -- the paper scenario -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_runs():
    return {
        name: run_episode(PAPER, make_controller(name, PAPER), problem=CCC).trajectory
        for name in (PAPER_LBSC, "cbf-clf-qp", "gpas")
    }


def test_the_paper_lbsc_chatters_and_every_margin_is_computed(paper_runs):
    chatter = _margin("COMF-CHATTER", paper_runs[PAPER_LBSC])
    assert chatter is not None and chatter < -1000.0  # switches between +-4856 N
    assert 70.0 <= _worst("COMF-CHATTER", paper_runs[PAPER_LBSC]) < 100.0  # in phase 3
    for name, traj in paper_runs.items():
        for rid in COMFORT:
            value = _margin(rid, traj)
            assert value is not None and math.isfinite(value), (name, rid)
            assert _worst(rid, traj) is not None
