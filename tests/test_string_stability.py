"""The platoon's operating points, the string stability of the human-driven chain and the
platoon's eigenvalues, from the FMU's linearization, against closed forms derived here.

Car i's driver law (fmus/README.md), on the OV ramp (V' = kappa) and unsaturated:
``M v_i' = -F_r(v_i) - f_roll M g + M g_dtheta + k_b (V(B_i) - v_i) + k_p (v_{i-1} - v_i)``
with ``B_i' = v_{i-1} - v_i``. Linearized: ``M s V_i = -(F_r' + k_b + k_p) V_i
+ k_b kappa (V_{i-1} - V_i)/s + k_p V_{i-1}``; times s and solved for V_i/V_{i-1}:
``G(s) = (k_p s + k_b kappa) / (M s^2 + c s + k_b kappa)``, ``c = k_b + k_p + F_r'(v*)``.
``|G(jw)|^2 = (k_p^2 w^2 + a^2) / ((a - M w^2)^2 + c^2 w^2)``, a = k_b kappa; with x = w^2,
d|G|^2/dx = 0 gives ``k_p^2 M^2 x^2 + 2 a^2 M^2 x - a^2 (k_p^2 - c^2 + 2 a M) = 0``: an
interior peak (above 1) iff ``k_p^2 - c^2 + 2 a M > 0``, else the supremum is |G(0)| = 1.
The eigenvalues of A: per human car the roots of ``M s^2 + c s + a``, car 4's -F_r'/M, 0 x 3.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from lbsc_fmi.binding import load_problem
from lbsc_fmi.binding.linear import OperatingPointError, nonlinear_system, operating_point
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.problems.ccc.analysis import eigenvalue_text, linear_analysis
from lbsc_fmi.problems.ccc.equilibrium import HeldSpeed, held_speeds, holding_force, platoon_point
from lbsc_fmi.problems.ccc.string_stability import OMEGA, analyse, analyse_point
from lbsc_fmi.report.analysis import inline_svg_problem


@pytest.fixture(scope="module")
def ccc() -> Any:
    return load_problem("ccc")


@pytest.fixture(scope="module")
def scenario(ccc: Any) -> Any:
    return ccc.load_scenario()


@pytest.fixture(scope="module")
def paper(ccc: Any, scenario: Any) -> Any:
    return analyse(scenario, binding=ccc)


@pytest.fixture(scope="module")
def ccc_systems(ccc: Any, scenario: Any) -> Iterator[dict[int, Any]]:
    systems = {version: nonlinear_system(ccc, scenario, version) for version in (2, 3)}
    yield systems
    for system in systems.values():
        system.updfcn.__self__.close()


CCC_STATES = [*(f"p{i}" for i in range(1, 6)), *(f"v{i}" for i in range(1, 6))]
CCC_INPUTS = ["u4", "a1_cmd", "f_roll", "g_dtheta"]


def closed_form(p: Any, v: float, w: np.ndarray) -> np.ndarray:
    c = p.k_b + p.k_p + p.f1 + 2.0 * p.f2 * v
    a = p.k_b * p.ov_slope
    s = 1j * w
    return (p.k_p * s + a) / (p.M * s * s + c * s + a)


def closed_form_peak(p: Any, v: float) -> tuple[float, float]:
    """(sup |G|, where): (1, 0) when the supremum is the steady-state gain."""
    c = p.k_b + p.k_p + p.f1 + 2.0 * p.f2 * v
    a = p.k_b * p.ov_slope
    m, kp = p.M, p.k_p
    excess = kp * kp - c * c + 2.0 * a * m
    if excess <= 0.0:
        return 1.0, 0.0
    x = -2 * a * a * m * m + math.sqrt(4 * a**4 * m**4 + 4 * kp * kp * m * m * a * a * excess)
    w = math.sqrt(x / (2.0 * kp * kp * m * m))
    return float(abs(closed_form(p, v, np.array([w]))[0])), w


def closed_form_eigenvalues(p: Any, v: float) -> np.ndarray:
    c = p.k_b + p.k_p + p.f1 + 2.0 * p.f2 * v
    human = np.roots([p.M, c, p.k_b * p.ov_slope])
    car4 = -(p.f1 + 2.0 * p.f2 * v) / p.M
    return np.sort_complex(np.array([*human, *human, *human, car4, 0.0, 0.0, 0.0], complex))


def test_the_paper_scenario_speeds(scenario: Any) -> None:
    speeds = [h.speed for h in held_speeds(scenario)]
    centre = 20.0 - math.sin(0.5 * 70.0 - math.pi / 2)  # phase 3: v1 = 20 + sin - sin(35-pi/2)
    assert speeds == pytest.approx([18.0, centre, 20.0, 30.0], abs=1e-9)
    labels = [h.label for h in held_speeds(scenario)]
    assert "phase 1" in labels[2] and "phase 2" in labels[2] and "phase 2" in labels[3]


@pytest.mark.parametrize("speed", [18.0, 20.0])
def test_ccc_platoon_equilibrium(ccc: Any, ccc_systems: dict[int, Any],
                                 speed: float) -> None:  # fmt: skip
    """The closed-form equilibrium: every der(v_i) is 0 in the FMU, the generic Newton finds
    it from elsewhere, and the gap is the OV law's inverse of v* + R(v*)/k_b."""
    scenario = ccc.load_scenario()
    p = ccc.start_values(scenario)
    point = platoon_point(p, speed, f_roll=0.015, g_dtheta=0.1, headway=50.0)
    assert point.equilibrium
    force = p["f0"] + p["f1"] * speed + p["f2"] * speed**2 + p["M"] * (0.015 * p["g"] - 0.1)
    assert point.inputs == {"u4": pytest.approx(force, rel=1e-14), "a1_cmd": 0.0,
                            "f_roll": 0.015, "g_dtheta": 0.1}  # fmt: skip
    expected_gap = p["B_st"] + (speed + force / p["k_b"]) / p["ov_slope"]
    assert point.gap == pytest.approx(expected_gap, rel=1e-14)
    x = [point.states[n] for n in CCC_STATES]
    u = [point.inputs[n] for n in CCC_INPUTS]
    dx = ccc_systems[3].dynamics(0.0, x, u)
    assert np.max(np.abs(dx[5:])) <= 1e-12 and np.allclose(dx[:5], speed)
    assert x[2] - x[3] == pytest.approx(50.0)
    start = dict(point.states, p1=point.states["p1"] + 7.0, p2=point.states["p2"] - 3.0,
                 p5=point.states["p5"] + 2.0)  # fmt: skip
    found_x, found_u = operating_point(
        ccc, scenario, start, point.inputs | {"u4": 0.0, "a1_cmd": 0.4},
        free=("p1", "p2", "p5", "u4", "a1_cmd"), steady=[f"v{i}" for i in range(1, 6)],
        system=ccc_systems[2],
    )  # fmt: skip
    assert found_u["u4"] == pytest.approx(force, rel=1e-10)
    assert abs(found_u["a1_cmd"]) <= 1e-12
    for i, j in ((1, 2), (2, 3), (4, 5)):
        gap = found_x[f"p{i}"] - found_x[f"p{j}"]
        assert gap == pytest.approx(expected_gap, rel=1e-9)


def test_ccc_no_equilibrium_beyond_the_ramp(ccc: Any, ccc_systems: dict[int, Any]) -> None:
    """At 30 m/s the drivers would need V(B) = v* + R/k_b > v_max: no equilibrium; the
    helper says so and returns the ramp point V(B) = v*, Newton gives up."""
    scenario = ccc.load_scenario()
    p = ccc.start_values(scenario)
    point = platoon_point(p, 30.0, f_roll=0.015)
    needed = 30.0 + holding_force(p, 30.0, 0.015, 0.0) / p["k_b"]
    assert needed > p["v_max"] and not point.equilibrium
    assert point.needed_v == pytest.approx(needed)
    assert p["ov_slope"] * (point.gap - p["B_st"]) == pytest.approx(30.0)
    with pytest.raises(OperatingPointError, match="no point"):
        operating_point(
            ccc, scenario, point.states, point.inputs, free=("p1", "p2", "p5", "u4", "a1_cmd"),
            steady=[f"v{i}" for i in range(1, 6)], system=ccc_systems[2], max_iter=20,
        )  # fmt: skip
    with pytest.raises(ConfigError, match="not on the OV ramp"):
        platoon_point(p, p["v_max"], f_roll=0.015)
    with pytest.raises(ConfigError, match="needs"):
        platoon_point(p, 20.0, f_roll=0.5)


def test_string_gains_are_the_closed_form(scenario: Any, paper: Any) -> None:
    p = scenario.plant
    assert [a.point.speed for a in paper] == [h.speed for h in held_speeds(scenario)]
    for analysis in paper:
        v = analysis.point.speed
        expected = np.abs(closed_form(p, v, OMEGA))
        peak, where = closed_form_peak(p, v)
        assert where == 0.0  # Table I: string stable, the peak is the steady-state gain
        assert [g.car for g in analysis.gains] == [2, 3, 5]
        assert [g.input for g in analysis.gains] == ["a1_cmd", "a1_cmd", "u4"]
        for gain in analysis.gains:
            assert np.max(np.abs(gain.magnitude - expected) / expected) <= 1e-9
            assert gain.peak_frequency == 0.0
            assert gain.peak == pytest.approx(peak, abs=1e-9)
            assert gain.stable
        assert analysis.string_stable


@pytest.mark.parametrize("k_p", [200.0, 400.0])
def test_string_unstable_drivers_peak_where_the_closed_form_says(
    ccc: Any, scenario: Any, k_p: float
) -> None:
    """Weaker relative-velocity gains: (k_b + k_p + F_r')^2 - k_p^2 < 2 M k_b kappa, so the
    chain amplifies oscillations near the closed form's w*."""
    other = dataclasses.replace(scenario, plant=scenario.plant.replace(k_p=k_p))
    analysis = analyse_point(ccc, other, HeldSpeed(20.0, 0.0, "test"))
    peak, where = closed_form_peak(other.plant, 20.0)
    assert peak > 1.0 and where > 0.0
    for gain in analysis.gains:
        assert gain.peak == pytest.approx(peak, rel=1e-10)
        assert gain.peak_frequency == pytest.approx(where, rel=1e-5)
        assert not gain.stable
    assert not analysis.string_stable


def test_eigenvalues_are_the_closed_form(scenario: Any, paper: Any) -> None:
    for analysis in paper:
        expected = closed_form_eigenvalues(scenario.plant, analysis.point.speed)
        got = analysis.eigenvalues
        # repeated eigenvalues of a non-normal A: computed to about sqrt(machine epsilon)
        for e in expected:
            assert np.min(np.abs(got - e)) <= 1e-6 * (1.0 + abs(e))
        assert len(got) == len(expected) == 10
        assert np.all(got.real <= 1e-6)


def test_eigenvalue_text_groups_repeated_values() -> None:
    values = np.array([0.0, 1e-9, -1e-9 + 1e-10j, -0.5 + 0.25j, -0.5 - 0.25j, -2.0, -2.0 + 1e-9])
    assert (
        eigenvalue_text(values)
        == "0 (\u00d73), \u22120.5 \u2212 0.25j, \u22120.5 + 0.25j, \u22122 (\u00d72)"
    )


def test_the_report_sections(scenario: Any) -> None:
    sections = linear_analysis(load_problem("ccc"), scenario)
    assert [s.title for s in sections] == [
        "Operating points",
        "Head-to-tail string stability of the human-driven chain",
        "Eigenvalues of the linearized platoon (u4 held)",
    ]
    for section in sections:
        assert section.problems() == []
    points, string, eigen = sections
    assert [r[0] for r in points.table_rows] == ["18", "19.1", "20", "30"]
    assert [r[-1] for r in points.table_rows][::2] == ["yes", "yes"]
    assert points.table_rows[3][-1].startswith("no (needs V(B) = 55.99 m/s)")
    assert len(string.table_rows) == 4 * 3 and all(r[-1] == "yes" for r in string.table_rows)
    # one panel: the four operating points' |G_i| differ by less than a pixel (the title
    # says by how much); the table keeps each point's peak
    (svg,) = string.figures
    assert "the same to" in "".join(ET.fromstring(svg).itertext())
    for svg in string.figures:
        assert inline_svg_problem(svg) is None
        root = ET.fromstring(svg)
        assert "log10" in "".join(root.itertext())
    assert eigen.table_rows[0][1].startswith("0 (\u00d73), \u22120.007878 (\u00d73)")


def test_a_speed_without_a_platoon_point_is_listed_not_analysed(scenario: Any) -> None:
    from lbsc_fmi.problems.ccc.scenario import LeadSegment

    fast = dataclasses.replace(
        scenario,
        lead=(LeadSegment("accelerate", 0.0, target_velocity=45.0, acceleration=1.0),),
        duration=60.0,
        phases=(),
    )
    points, string, _ = linear_analysis(load_problem("ccc"), fast)
    assert [r[0] for r in points.table_rows] == ["18", "45"]
    assert points.table_rows[1][-1].startswith("not analysed: platoon point: v* = 45.0 m/s")
    assert {r[0] for r in string.table_rows} == {"18"}
