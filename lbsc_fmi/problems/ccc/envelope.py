"""The CCC problem's own envelope checks: the lead car's force budget and the plant's mismatch
against Table I."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbsc_fmi.binding.model import CheckKind
from lbsc_fmi.problems.ccc.inputs import ccc_inputs, lead_force
from lbsc_fmi.problems.ccc.plant import PlantParameters
from lbsc_fmi.problems.ccc.scenario import CccScenario
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.envelope import EnvelopeContext

__all__ = ["CCC_CHECKS", "LeadForceFraction", "PlantRanges"]

_TABLE_I = PlantParameters()


def _ccc(ctx: EnvelopeContext) -> CccScenario:
    if not isinstance(ctx.scenario, CccScenario):
        raise TypeError(f"a CCC envelope check got a {type(ctx.scenario).__name__}")
    return ctx.scenario


@dataclass(frozen=True)
class LeadForceFraction:
    limit: float = spec(gt=0.0, le=1.0)


def _lead_force_fraction(a: LeadForceFraction, ctx: EnvelopeContext) -> str | None:
    sc = _ccc(ctx)
    exo = ccc_inputs(sc)
    start, end = lead_force(sc.plant, exo)
    force = np.maximum(np.abs(start), np.abs(end))
    bound = np.where(np.minimum(start, end) < 0, -sc.plant.u_min, sc.plant.u_max)
    fraction = force / bound
    k = int(np.argmax(fraction))
    if fraction[k] > a.limit:
        return f"the lead car needs {fraction[k]:.0%} of its force bound at t={exo.time[k]:.2f} s (limit {a.limit:.0%})"
    return None


@dataclass(frozen=True)
class PlantRanges:
    mass_ratio: tuple[float, float] | None = None
    drag_ratio: tuple[float, float] | None = None
    human_gain_ratio: tuple[float, float] | None = None
    rolling_resistance: tuple[float, float] | None = None
    grade_abs_max: float | None = spec(None, ge=0.0)


def _ratio_problem(
    name: str, value: float, nominal: float, bounds: tuple[float, float] | None
) -> str | None:
    if bounds is None or nominal == 0.0:
        return None
    ratio = value / nominal
    if not (bounds[0] <= ratio <= bounds[1]):
        return f"{name} = {value:g} is {ratio:.3g} x Table I (allowed {bounds[0]:g}..{bounds[1]:g})"
    return None


def _plant_ranges(a: PlantRanges, ctx: EnvelopeContext) -> str | None:
    sc = _ccc(ctx)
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
        worst = float(np.max(np.abs(ccc_inputs(sc).g_dtheta), initial=0.0))
        if worst > a.grade_abs_max + 1e-12:
            found.append(f"|g dtheta| reaches {worst:.3g} m/s2 (limit {a.grade_abs_max:g})")
    return "; ".join(f for f in found if f) or None


CCC_CHECKS = (
    CheckKind("lead_force_fraction", LeadForceFraction, _lead_force_fraction,
              "the lead car's motion within a fraction of its force bounds"),
    CheckKind("plant_ranges", PlantRanges, _plant_ranges, "plant mismatch against Table I"),
)  # fmt: skip
