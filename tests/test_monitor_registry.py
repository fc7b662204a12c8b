"""The monitor registry: a monitor is one record (its parameter dataclass, its function), so a
new one is loadable from a catalogue as soon as it is registered, its keys flat in the
requirement's table, and judged; keys it does not take are refused, naming the requirement."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.problems.ccc import CccProblem, binding, paper_scenario
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements import monitors
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict, load_catalogue
from lbsc_fmi.verification.requirements.monitors import MonitorContext, MonitorKind

CCC = binding()
PAPER = paper_scenario()


@dataclass(frozen=True)
class SpeedCap:
    signal: str = spec(doc="the speed column judged")
    limit: float = spec(gt=0.0, unit="m/s")


def _speed_cap(p: SpeedCap, ctx: MonitorContext) -> float:
    return p.limit - float(np.max(ctx.trajectory[p.signal]))


def _speed_cap_time(p: SpeedCap, ctx: MonitorContext) -> float | None:
    return float(ctx.trajectory["time"][int(np.argmax(ctx.trajectory[p.signal]))])


@pytest.fixture
def speed_cap(monkeypatch):
    kind = MonitorKind("speed_cap", SpeedCap, _speed_cap, "the top speed", _speed_cap_time)
    monkeypatch.setitem(monitors.MONITORS, kind.name, kind)
    return kind


def _data(**fields) -> dict:
    data = load_catalogue(None, CCC).to_dict()
    entry = {
        "id": "SPD-CAP",
        "title": "Top speed",
        "statement": "car 4 stays below the limit",
        "monitor": "speed_cap",
        "unit": "m/s",
        "target": 0.05,
        "signal": "v4",
        "limit": "108 km/h",
    }
    data["requirement"].append({k: v for k, v in {**entry, **fields}.items() if v is not None})
    return data


def _trajectory(v4: np.ndarray) -> Trajectory:
    traj = Trajectory(RecordSchema.of(CCC, CccProblem(PAPER)).columns, v4.size)
    traj.n = v4.size
    traj.data[:] = 0.0
    traj.data[:, 0] = np.arange(v4.size) * PAPER.control_period
    traj.data[:, traj.index["v4"]] = v4
    return traj


def test_a_registered_monitor_is_loaded_from_a_catalogue_and_judged(speed_cap):
    data = _data()
    catalogue = catalogue_from_dict(data, CCC)
    req = catalogue.requirement[-1]
    assert req.monitor == "speed_cap" and req.params == SpeedCap(signal="v4", limit=30.0)
    traj = _trajectory(np.array([20.0, 24.0, 31.5, 22.0]))
    assert monitors.margin(req, traj, PAPER, CCC) == pytest.approx(-1.5)
    assert monitors.worst_time(req, traj, PAPER, CCC) == pytest.approx(2 * PAPER.control_period)
    # its keys stay flat in the catalogue's data, and load back to the same catalogue
    assert catalogue.to_dict()["requirement"][-1] == {
        **data["requirement"][-1],
        "limit": 30.0,
        "assumptions": [],
        "deterministic": True,
        "zero_tolerance": False,
    }
    assert catalogue_from_dict(catalogue.to_dict(), CCC) == catalogue


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"limt": 30.0}, r"\(SPD-CAP\)\.limt: unknown key \(did you mean 'limit'\?\)"),
        ({"barrier": "h1"}, r"\(SPD-CAP\): barrier does not apply to monitor 'speed_cap'"),
        ({"remeasure": 2}, r"\(SPD-CAP\): remeasure does not apply to monitor 'speed_cap'"),
        ({"limit": None}, r"\(SPD-CAP\): limit is required for monitor 'speed_cap'"),
        ({"limit": -1.0}, r"\(SPD-CAP\)\.limit: -1\.0 m/s must be greater than 0\.0"),
        ({"signal": 4}, r"\(SPD-CAP\)\.signal: expected a string, got 4"),
    ],
)
def test_keys_the_monitor_does_not_take_are_refused_naming_them(speed_cap, fields, message):
    with pytest.raises(ConfigError, match=r"requirement\[\d+\] " + message):
        catalogue_from_dict(_data(**fields), CCC)


def test_an_unregistered_monitor_is_refused():
    with pytest.raises(ConfigError, match=r"\(SPD-CAP\): monitor 'speed_cap' is not one of"):
        catalogue_from_dict(_data(), CCC)


def test_the_monitors_do_not_import_the_catalogue():
    code = (
        "import sys, lbsc_fmi.verification.requirements.monitors; "
        "sys.exit('lbsc_fmi.verification.requirements.catalogue' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_which_monitors_rank_controllers_and_keep_worst_cases() -> None:
    # the controller comparison ranks on the safe set; the report draws the worst barrier,
    # CLF and STL cases (results/comparison.py, results/kept.py and campaign/tracing.py ask these flags)
    assert [k.name for k in monitors.MONITORS.values() if k.safety] == ["barrier"]
    assert [k.name for k in monitors.MONITORS.values() if k.traced] == [
        "barrier",
        "clf_decay",
        "stl",
    ]
