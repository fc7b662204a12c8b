"""The CCC binding's linear analysis for the reproduction report: the operating points, the
string stability of the human-driven chain and the eigenvalues, as report sections.

python-control (and with it matplotlib) is imported only when the analysis runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.analysis import AnalysisSection
from lbsc_fmi.problems.ccc.scenario import CccScenario

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.problems.ccc.equilibrium import HeldSpeed
    from lbsc_fmi.problems.ccc.string_stability import PointAnalysis

__all__ = ["eigenvalue_text", "linear_analysis"]

#: The frequency range the Bode plots show [rad/s].
PLOT_RANGE = (1e-3, 1e2)
#: Operating points whose |G| curves differ by at most this (about a pixel) share one panel.
SAME_CURVE = 1e-2


def linear_analysis(binding: ProblemBinding, scenario: CccScenario) -> list[AnalysisSection]:
    """The sections for ``ProblemBinding.analysis``: FMI 2.0 model exchange, the FMU's
    directional derivatives, python-control."""
    from lbsc_fmi.problems.ccc.string_stability import analyse

    skipped: list[tuple[HeldSpeed, str]] = []
    points = analyse(scenario, binding=binding, skipped=skipped)
    sections = [_operating_points(points, skipped)]
    if points:
        sections += [_string_stability(points), _eigenvalues(points)]
    return sections


def _speed(v: float) -> str:
    return f"{v:.4g}"


def _operating_points(
    points: Sequence[PointAnalysis], skipped: Sequence[tuple[HeldSpeed, str]]
) -> AnalysisSection:
    rows = [
        (
            _speed(p.point.speed),
            p.held.label,
            f"{p.point.f_roll:g}",
            f"{p.point.g_dtheta:g}",
            f"{p.point.gap:.4g}",
            f"{p.point.inputs['u4']:.4g}",
            "yes" if p.point.equilibrium else f"no (needs V(B) = {p.point.needed_v:.4g} m/s)",
        )
        for p in points
    ]
    dash = "\u2014"
    rows += [
        (_speed(h.speed), h.label, dash, dash, dash, dash, f"not analysed: {why}")
        for h, why in skipped
    ]
    rows.sort(key=lambda row: float(row[0]))
    text = (
        "Every car at the platoon speed v*: the initial speed and each speed the lead car "
        "cruises at in this scenario (the centre of its sine too), on the road at the time "
        "the speed is first held (the grade's mean), the lead's command a1_cmd = 0 and car "
        "4's force u4 = R(v*) = F_r(v*) + M (f_roll g \u2212 g\u00b7d\u03b8), which hold them; car "
        "4's headway mid safe set. A human driver holds v* where k_b (V(B) \u2212 v*) "
        "equals that holding force, i.e. V(B*) = v* + R(v*)/k_b: an equilibrium when B* "
        "lies on the optimal-velocity ramp (B_st, B_go).\n\n"
        "Where it does not, the drivers cannot hold v* (their gaps grow slowly and they lag, "
        "as in the recorded trajectories) and the plant is linearized at the ramp point "
        "V(B) = v*: the Jacobian is the same at every ramp point with speeds v*, since the "
        "gaps enter it only through the OV slope and the road only additively."
    )
    header = (
        "v* [m/s]",
        "Where in the scenario",
        "f_roll",
        "g\u00b7d\u03b8 [m/s\u00b2]",
        "Human gap B [m]",
        "u4 [N]",
        "Equilibrium",
    )
    return AnalysisSection("Operating points", text, header, tuple(rows))


def _string_stability(points: Sequence[PointAnalysis]) -> AnalysisSection:
    rows = []
    for p in points:
        for g in p.gains:
            where = (
                "\u2192 0 (steady state)" if g.peak_frequency == 0.0 else f"{g.peak_frequency:.4g}"
            )
            rows.append(
                (
                    _speed(p.point.speed),
                    f"car {g.car}",
                    f"car {g.follows}",
                    g.input,
                    f"{g.peak:.6f}",
                    where,
                    "yes" if g.stable else "NO",
                )
            )
    lo, hi = points[0].gains[0].omega[0], points[0].gains[0].omega[-1]
    text = (
        "G_i(j\u03c9) = V_i(j\u03c9)/V_{i\u22121}(j\u03c9) for the human-driven cars 2 and 3 "
        "(from the lead's command a1_cmd) and 5 (from car 4's force u4), the ratio of two "
        "transfer functions of the CCCPlant FMU linearized by its directional derivatives "
        "(python-control StateSpace, FMI 2.0 model exchange). Head-to-tail string stable iff "
        f"the peak of |G_i(j\u03c9)| over \u03c9 (searched from {lo:g} to {hi:g} rad/s) is at most 1. "
        "On the OV ramp G(s) = (k_p s + k_b \u03ba)/(M s\u00b2 + (k_b + k_p + F_r'(v*)) s + "
        "k_b \u03ba), \u03ba the OV slope: |G(0)| = 1, and string stable iff "
        "(k_b + k_p + F_r')\u00b2 \u2212 k_p\u00b2 \u2265 2 M k_b \u03ba.\n\n"
        + _verdict(points)
        + "The plant has one M, k_b and k_p for every car, so the three drivers' curves coincide."
    )
    spread = _bode_spread(points)
    if len(points) > 1 and spread <= SAME_CURVE:
        # Curves the eye cannot tell apart at every point: one panel, not copies of it.
        others = ", ".join(_speed(p.point.speed) for p in points[1:])
        text += (
            f" The curves at the {len(points)} operating points differ by at most "
            f"{spread:.2g} in |G| over the plotted \u03c9 (under a pixel; F_r'(v*) is the "
            f"only term that changes with v*): one panel shows v* = "
            f"{_speed(points[0].point.speed)} m/s for them all, the table each point's peak."
        )
        figures: tuple[str, ...] = (
            _bode(
                points[0],
                f"v* = {_speed(points[0].point.speed)} m/s (at {others} m/s the same to "
                f"{spread:.2g})",
            ),
        )
    else:
        figures = tuple(_bode(p) for p in points)
    header = (
        "v* [m/s]",
        "Car",
        "Follows",
        "Input",
        "Peak |G|",
        "\u03c9 at peak [rad/s]",
        "String stable",
    )
    return AnalysisSection(
        "Head-to-tail string stability of the human-driven chain",
        text,
        header,
        tuple(rows),
        figures,
    )


def _verdict(points: Sequence[PointAnalysis]) -> str:
    if not all(p.string_stable for p in points):
        return "The chain is NOT string stable at every operating point (see the table). "
    if all(g.peak_frequency == 0.0 for p in points for g in p.gains):
        return (
            "At every operating point the chain is string stable: the peak is the steady-state "
            "gain 1 (\u03c9 \u2192 0); a speed oscillation of any frequency is attenuated on its "
            "way down the platoon. "
        )
    return "At every operating point the chain is string stable: every peak is at most 1. "


def _bode_spread(points: Sequence[PointAnalysis]) -> float:
    """The largest difference in |G| between the operating points' curves (same car, same
    frequency) over the plotted range; inf when their frequency grids differ."""
    spread = 0.0
    for p in points[1:]:
        for g, g0 in zip(p.gains, points[0].gains, strict=False):
            if g.omega.shape != g0.omega.shape or not np.allclose(g.omega, g0.omega):
                return math.inf
            keep = (g.omega >= PLOT_RANGE[0]) & (g.omega <= PLOT_RANGE[1])
            diff = np.abs(g.magnitude[keep] - g0.magnitude[keep])
            spread = max(spread, float(diff.max()) if len(diff) else 0.0)
    return spread


def _bode(p: PointAnalysis, where: str = "") -> str:
    from lbsc_fmi.report.svg import HLine, Series, line_plot

    series = []
    peaks = []
    for g in p.gains:
        keep = (g.omega >= PLOT_RANGE[0]) & (g.omega <= PLOT_RANGE[1])
        peaks += [float(np.nanmax(g.magnitude[keep]))] if keep.any() else []
        series.append(
            Series(
                f"car {g.car} / car {g.follows} (from {g.input})",
                np.log10(g.omega[keep]),
                g.magnitude[keep],
            )
        )
    return line_plot(
        series,
        title=f"|G_i(j\u03c9)| at {where or f'v* = {_speed(p.point.speed)} m/s'}",
        x_label="log10 \u03c9 [rad/s]",
        y_label="|G_i(j\u03c9)|",
        hlines=[HLine(1.0, "|G| = 1")],
        # a magnitude: the axis starts at 0 (and shows the line |G| = 1)
        y_range=(0.0, 1.05 * max([1.0, *peaks])),
        height=260,
    )


def _eigenvalues(points: Sequence[PointAnalysis]) -> AnalysisSection:
    rows, taus = [], []
    for p in points:
        nonzero = [e for e in p.eigenvalues if abs(e) > 1e-6]
        slowest = max((e.real for e in nonzero), default=math.nan)
        if slowest < 0:
            taus.append(-1.0 / slowest)
        rows.append(
            (
                _speed(p.point.speed),
                eigenvalue_text(p.eigenvalues),
                f"{-1.0 / slowest:.4g}" if slowest < 0 else "\u2014",
                _small_zero(max(e.real for e in p.eigenvalues)),
            )
        )
    taus = taus or [math.nan]
    text = (
        "Eigenvalues of the linearized platoon with car 4's force u4 and the lead's command "
        "held (no controller: the human drivers close their own loops through the driver "
        "model inside the plant), i.e. of the plant's A. Per human car the roots of "
        "M s\u00b2 + (k_b + k_p + F_r'(v*)) s + k_b \u03ba, car 4's \u2212F_r'(v*)/M, and 0 "
        "three times (the lead's position and speed under a held command, car 4's position). "
        f"The slowest nonzero mode has a time constant of {_range(taus)} s "
        "over these points: on the OV ramp a human driver's gap settles that slowly."
    )
    header = (
        "v* [m/s]",
        "Eigenvalues of A [1/s]",
        "Slowest nonzero mode: time constant [s]",
        "max Re",
    )
    return AnalysisSection(
        "Eigenvalues of the linearized platoon (u4 held)", text, header, tuple(rows)
    )


def _range(values: Sequence[float]) -> str:
    lo, hi = f"{min(values):.4g}", f"{max(values):.4g}"
    return lo if lo == hi else f"{lo} to {hi}"


def _small_zero(value: float) -> str:
    return "0" if abs(value) < 1e-6 else f"{value:.3g}".replace("-", "\u2212")


def eigenvalue_text(eigenvalues: NDArray[np.complex128], tol: float = 1e-6) -> str:
    """Eigenvalues grouped by value with their multiplicity, e.g. ``0 (×3), −1.232 (×3)``;
    values within ``tol (1 + |lambda|)`` of each other are one (a repeated eigenvalue of a
    non-normal matrix is computed only to about sqrt(machine epsilon)), and so are an
    imaginary part and a real part that small and 0."""
    groups: list[list[complex]] = []
    for e in sorted((complex(z) for z in eigenvalues), key=lambda z: (-z.real, z.imag)):
        for group in groups:
            if abs(group[0] - e) <= tol * (1.0 + abs(e)):
                group.append(e)
                break
        else:
            groups.append([e])
    parts = []
    for group in groups:
        mean = complex(np.mean(group))
        small = tol * (1.0 + abs(mean))
        re = 0.0 if abs(mean.real) < small else mean.real
        im = 0.0 if abs(mean.imag) < small else mean.imag
        value = f"{re:.4g}" if im == 0.0 else f"{re:.4g} {'+' if im > 0 else '-'} {abs(im):.4g}j"
        count = f" (\u00d7{len(group)})" if len(group) > 1 else ""
        parts.append(value.replace("-", "\u2212") + count)
    return ", ".join(parts)
