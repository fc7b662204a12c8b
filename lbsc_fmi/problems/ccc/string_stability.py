"""Head-to-tail string stability of the human-driven chain and the eigenvalues of the
linearized platoon, at the scenario's platoon speeds, from the FMU's linearization.

**Operating points.** Every car at a platoon speed v* of the scenario
(:func:`~lbsc_fmi.problems.ccc.equilibrium.held_speeds`: the initial speed, each speed the
lead cruises at, the centre of its sine), on the road at the time the speed is first held,
car 4's headway mid safe set; an equilibrium where one exists with the drivers on the
optimal-velocity ramp, else the ramp point V(B) = v*
(:func:`~lbsc_fmi.problems.ccc.equilibrium.platoon_point`).

**String stability.** For each human-driven car i in (2, 3, 5) with the car i-1 it follows,
``G_i(jw) = V_i(jw) / V_{i-1}(jw)``, the ratio of the linearized plant's transfer functions
from one input to v_i and to v_{i-1}: the lead's command a1_cmd for cars 2 and 3, car 4's
force u4 for car 5. The chain is string stable at the point iff ``sup_w |G_i(jw)| <= 1`` for
every human car: no speed oscillation grows on its way down the platoon. Linearizing the
driver law ``M v_i' = -F_r(v_i) - f_roll M g + M g_dtheta + k_b (V(B_i) - v_i) +
k_p (v_{i-1} - v_i)`` on the OV ramp (V' = ov_slope = kappa) and eliminating
``B_i' = v_{i-1} - v_i`` gives
``G(s) = (k_p s + k_b kappa) / (M s^2 + (k_b + k_p + F_r'(v*)) s + k_b kappa)``:
|G(0)| = 1, and |G(jw)| <= 1 for all w iff ``(k_b + k_p + F_r')^2 - k_p^2 >= 2 M k_b kappa``;
otherwise the peak is above 1 at ``w > 0``. The code does not use this formula (the tests
check it against it): it evaluates the FMU's linearization with python-control.

**Eigenvalues.** "Closed loop" here is the platoon with car 4's input u4 held (no
controller) and the lead's command held: the human drivers close their own loops through
the driver model inside the plant, so the eigenvalues are those of the linearized plant's
A: per human car the roots of ``M s^2 + (k_b + k_p + F_r') s + k_b kappa``, car 4's
``-F_r'(v*)/M``, and 0 three times (the lead's position and speed, car 4's position).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from lbsc_fmi.binding.linear import linearize, nonlinear_system
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.plant.linear import evaluator_of
from lbsc_fmi.problems.ccc.equilibrium import HeldSpeed, PlatoonPoint, held_speeds, scenario_point
from lbsc_fmi.problems.ccc.scenario import CccScenario

__all__ = [
    "CHAIN",
    "OMEGA",
    "PointAnalysis",
    "StringGain",
    "analyse",
    "analyse_point",
    "string_gain",
    "string_gains",
]

FloatArray = NDArray[np.float64]

#: (human car, the car it follows, the input both transfer functions start from)
CHAIN = ((2, 1, "a1_cmd"), (3, 2, "a1_cmd"), (5, 4, "u4"))
#: The frequencies the peak is searched over [rad/s]: at 1e-6 rad/s |G| equals its
#: low-frequency limit to about 1e-9.
OMEGA = np.logspace(-6, 2, 1601)
#: A peak within this of 1 counts as 1 (rounding of the frequency response).
STABLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class StringGain:
    """``|G_i(jw)|`` of one human car over ``omega``, its peak and where it is
    (``peak_frequency = 0``: the supremum is the low-frequency limit, w -> 0)."""

    car: int
    follows: int
    input: str
    omega: FloatArray
    magnitude: FloatArray
    peak: float
    peak_frequency: float

    @property
    def stable(self) -> bool:
        return self.peak <= 1.0 + STABLE_TOLERANCE


def string_gain(
    lin: control.StateSpace,
    car: int,
    follows: int,
    input_name: str,
    omega: Sequence[float] | FloatArray,
) -> NDArray[np.complex128]:
    """``G(jw) = H_{v_car, input}(jw) / H_{v_follows, input}(jw)`` of a linearized plant."""
    sub = lin[[f"v{car}", f"v{follows}"], input_name]
    response = np.asarray(sub(1j * np.asarray(omega, dtype=np.float64)))  # (2, 1, n)
    return np.asarray(response[0, 0] / response[1, 0])


def _peak(
    lin: control.StateSpace, chain: tuple[int, int, str], omega: FloatArray, magnitude: FloatArray
) -> tuple[float, float]:
    k = int(np.argmax(magnitude))
    if k == 0:
        return float(magnitude[0]), 0.0
    if k == len(omega) - 1:
        return float(magnitude[k]), float(omega[k])

    def negative(log_w: float) -> float:
        return -float(abs(string_gain(lin, *chain, [10.0**log_w])[0]))

    lo, hi = math.log10(omega[k - 1]), math.log10(omega[k + 1])
    best = minimize_scalar(negative, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    if -best.fun >= magnitude[k]:
        return float(-best.fun), float(10.0**best.x)
    return float(magnitude[k]), float(omega[k])


def string_gains(lin: control.StateSpace, omega: FloatArray = OMEGA) -> tuple[StringGain, ...]:
    """``|G_i(jw)|`` and its peak for every human car of :data:`CHAIN`."""
    out = []
    for chain in CHAIN:
        magnitude = np.abs(string_gain(lin, *chain, omega))
        peak, where = _peak(lin, chain, omega, magnitude)
        out.append(
            StringGain(*chain, omega=omega, magnitude=magnitude, peak=peak, peak_frequency=where)
        )
    return tuple(out)


@dataclass(frozen=True)
class PointAnalysis:
    """One operating point: where it comes from, the point, the linearized plant (named
    states, inputs, outputs), the string gains and the eigenvalues of A (u4 held)."""

    held: HeldSpeed
    point: PlatoonPoint
    linear: control.StateSpace
    gains: tuple[StringGain, ...]
    eigenvalues: NDArray[np.complex128]

    @property
    def string_stable(self) -> bool:
        return all(g.stable for g in self.gains)


def analyse_point(
    binding: ProblemBinding,
    scenario: CccScenario,
    held: HeldSpeed,
    *,
    fmi_version: int = 2,
    system: control.NonlinearIOSystem | None = None,
    omega: FloatArray = OMEGA,
) -> PointAnalysis:
    """Linearize the plant at the platoon point of ``held`` and analyse it."""
    point = scenario_point(scenario, binding.start_values(scenario), held)
    lin = linearize(binding, scenario, point.states, point.inputs, fmi_version, system=system)
    eigenvalues = np.sort_complex(np.linalg.eigvals(lin.A))
    return PointAnalysis(held, point, lin, string_gains(lin, omega), eigenvalues)


def analyse(
    scenario: CccScenario,
    *,
    binding: ProblemBinding,
    fmi_version: int = 2,
    skipped: list[tuple[HeldSpeed, str]] | None = None,
) -> tuple[PointAnalysis, ...]:
    """Every platoon speed of the scenario (:func:`held_speeds`), in order of speed; a speed
    that has no platoon point (off the OV ramp, or a holding force beyond the bounds) is left
    out, and appended with the reason to ``skipped`` when given."""
    system: Any = nonlinear_system(binding, scenario, fmi_version)
    out = []
    try:
        for held in held_speeds(scenario):
            try:
                out.append(
                    analyse_point(binding, scenario, held, fmi_version=fmi_version, system=system)
                )
            except ConfigError as exc:
                if skipped is not None:
                    skipped.append((held, str(exc)))
    finally:
        evaluator_of(system).close()
    return tuple(out)
