"""Operating-envelope checks: is a scenario inside the assumptions a requirement is claimed
under? A violated assumption is reported with what was violated, never treated as a pass."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lbsc_fmi.plant.parameters import PlantParameters
from lbsc_fmi.scenario.model import Scenario
from lbsc_fmi.scenario.signals import exogenous_inputs, lead_force
from lbsc_fmi.verification.catalogue import Assumption

__all__ = ["CHECKS", "violation"]

_TABLE_I = PlantParameters()


def _lead_force_fraction(a: Assumption, sc: Scenario) -> str | None:
    assert a.limit is not None
    exo = exogenous_inputs(sc)
    start, end = lead_force(sc.plant, exo)
    force = np.maximum(np.abs(start), np.abs(end))
    bound = np.where(np.minimum(start, end) < 0, -sc.plant.u_min, sc.plant.u_max)
    fraction = force / bound
    k = int(np.argmax(fraction))
    if fraction[k] > a.limit:
        return f"the lead car needs {fraction[k]:.0%} of its force bound at t={exo.time[k]:.2f} s (limit {a.limit:.0%})"
    return None


def _initial_safe_set(a: Assumption, sc: Scenario) -> str | None:
    p, d = sc.plant, sc.design
    headway = p.p0_3 - p.p0_4 - p.car_length
    closing = p.v0_3 - p.v0_4
    lo, hi = sc.safety.headway_min, sc.safety.headway_max
    problems = []
    for name, h, dh in (("h1", headway - lo, closing), ("h2", hi - headway, -closing)):
        psi = dh + d.cbf_alpha1 * h
        if h < 0:
            problems.append(f"{name}(0) = {h:.3g} m < 0")
        elif psi < 0:
            problems.append(f"psi_{name}(0) = {psi:.3g} m/s < 0")
    return "; ".join(problems) or None


def _ratio_problem(
    name: str, value: float, nominal: float, bounds: tuple[float, float] | None
) -> str | None:
    if bounds is None or nominal == 0.0:
        return None
    ratio = value / nominal
    if not (bounds[0] <= ratio <= bounds[1]):
        return f"{name} = {value:g} is {ratio:.3g} x Table I (allowed {bounds[0]:g}..{bounds[1]:g})"
    return None


def _plant_ranges(a: Assumption, sc: Scenario) -> str | None:
    p = sc.plant
    found = [_ratio_problem("M", p.M, _TABLE_I.M, a.mass_ratio)]
    found += [
        _ratio_problem(n, getattr(p, n), getattr(_TABLE_I, n), a.drag_ratio)
        for n in ("f0", "f1", "f2")
    ]
    found += [
        _ratio_problem(n, getattr(p, n), getattr(_TABLE_I, n), a.human_gain_ratio)
        for n in ("k_b", "k_p")
    ]
    if a.rolling_resistance is not None:
        lo, hi = a.rolling_resistance
        for t, c in sc.road.rolling_resistance:
            if not lo <= c <= hi:
                found.append(f"rolling resistance {c:g} at t={t:g} s outside [{lo:g}, {hi:g}]")
    if a.grade_abs_max is not None:
        exo = exogenous_inputs(sc)
        worst = float(np.max(np.abs(exo.g_dtheta), initial=0.0))
        if worst > a.grade_abs_max + 1e-12:
            found.append(f"|g dtheta| reaches {worst:.3g} m/s2 (limit {a.grade_abs_max:g})")
    return "; ".join(f for f in found if f) or None


def _sensor_limits(a: Assumption, sc: Scenario) -> str | None:
    s = sc.sensors
    found = []
    for name, limit in (
        ("position_noise", a.position_noise_max),
        ("velocity_noise", a.velocity_noise_max),
        ("acceleration_noise", a.acceleration_noise_max),
    ):
        if limit is not None and getattr(s, name) > limit:
            found.append(f"{name} {getattr(s, name):g} > {limit:g}")
    for fault in s.faults:
        if fault.kind == "dropout" and a.dropout_max is not None and fault.duration > a.dropout_max:
            found.append(
                f"V2V dropout of {fault.duration:g} s at t={fault.start:g} s (limit {a.dropout_max:g} s)"
            )
        if fault.kind == "delay" and a.delay_max is not None and (fault.delay or 0.0) > a.delay_max:
            found.append(
                f"V2V delay of {fault.delay:g} s at t={fault.start:g} s (limit {a.delay_max:g} s)"
            )
        if fault.kind == "stuck" and a.allow_stuck is False:
            found.append(f"stuck {fault.signal} sensor at t={fault.start:g} s")
    return "; ".join(found) or None


CHECKS: dict[str, Callable[[Assumption, Scenario], str | None]] = {
    "lead_force_fraction": _lead_force_fraction,
    "initial_safe_set": _initial_safe_set,
    "plant_ranges": _plant_ranges,
    "sensor_limits": _sensor_limits,
}


def violation(assumption: Assumption, scenario: Scenario) -> str | None:
    """What of ``assumption`` the scenario violates, or None when it holds."""
    return CHECKS[assumption.check](assumption, scenario)
