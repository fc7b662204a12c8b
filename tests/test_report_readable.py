"""Reports a reviewer can read: the worst margin marked and zoomed, unsafe regions and
violation intervals drawn, one panel per controller for inputs, bar labels that never touch,
readable names and units, no raw null, evidence outside collapsed sections, failed rows
marked, and the claims summary with the reason beside every claim not reproduced."""

from __future__ import annotations

import re

import numpy as np
from test_report import LAYOUT, PAPER_CLAIMS, _paper_runs, _report

from lbsc_fmi.report import render_campaign_report, render_paper_report
from lbsc_fmi.report._svg_bars import BarSeries, bar_chart, bar_labels
from lbsc_fmi.report._units import pretty_unit
from lbsc_fmi.report.claims import claims_summary
from lbsc_fmi.report.html import _key_name, _scalar
from lbsc_fmi.report.safety import panel_figure, safety_figures, violation_intervals

BOUNDS = {"min": 25.0, "max": 100.0}


def _headway(dip: float, n: int = 5000) -> dict[str, list[float]]:
    t = np.arange(n) * 0.02
    y = 70 + 40 * np.sin(t / 15)  # 30 .. 110 m: a 20-120 m axis
    y = np.clip(y, 30.0, 90.0)
    k = n // 3
    y[k - 20 : k + 21] = 25.0 + dip + 0.02 * np.abs(np.arange(-20, 21))  # a narrow dip
    y[k] = 25.0 + dip
    return {"time": t.tolist(), "headway": y.tolist()}


def _figures(dip: float) -> list:
    runs = {"cbf-clf-qp": _headway(dip)}
    return safety_figures("Headway", runs, "headway", "headway [m]", BOUNDS)


def test_a_small_violation_is_marked_and_zoomed() -> None:
    figures = _figures(-0.197)
    assert len(figures) == 2  # the full plot and the zoom around the worst margin
    main, zoom = figures
    assert "\u22120.197 m at t = 33.3" in main.caption
    assert "1 interval(s)" in main.caption
    assert "zoom around the worst margin" in zoom.title
    for fig in figures:
        assert fig.svg is not None
        assert "\u22120.197 m at t = 33.3" in fig.svg  # the marker's label
        assert "unsafe (beyond a bound)" in fig.svg and "violation intervals" in fig.svg
        assert 'clip-path="url(#clip-' in fig.svg
    # The zoomed y axis spans about the violation, not the 20-120 m of the full plot.
    ticks = [float(v.replace("\u2212", "-")) for v in re.findall(
        r'text-anchor="end" fill="#222">([\u22120-9.]+)<', zoom.svg or "")]  # fmt: skip
    assert ticks and max(ticks) - min(ticks) < 2.0


def test_a_few_millimetres_of_margin_are_zoomed_too() -> None:
    figures = _figures(0.0038)
    assert len(figures) == 2
    assert "0.00380 m" in figures[0].caption and "No violation." in figures[0].caption
    assert len(_figures(10.0)) == 1  # a margin readable on the full axis: no zoom


def test_violation_intervals() -> None:
    t = np.arange(10.0)
    y = np.array([30, 24, 24, 30, 30, 101, 30, 30, 24, 30.0])
    assert violation_intervals(t, y, 25.0, 100.0) == [(1.0, 2.0), (5.0, 5.0), (8.0, 8.0)]


def test_inputs_get_one_panel_per_controller() -> None:
    runs = {name: run.columns for name, run in _paper_runs(n=500).items()}
    fig = panel_figure(
        "Wheel force", runs, "u4", "u4 [N]", styles={n: i for i, n in enumerate(runs)}
    )
    assert fig.svg is not None and fig.svg.count("<svg") == len(runs)
    axes = {tuple(re.findall(r'text-anchor="end" fill="#222">([^<]+)<', part))
            for part in fig.svg.split("</svg>")[:-1]}  # fmt: skip
    assert len(axes) == 1  # the same value axis in every panel


def _label_boxes(svg: str) -> list[tuple[float, float, float]]:
    """(x_left, x_right, y) of every horizontal value label of a bar chart."""
    boxes = []
    for x, y, size, anchor, extra, content in re.findall(
        r'<text x="([\d.]+)" y="([\d.]+)" font-size="([\d.]+)" text-anchor="(\w+)" '
        r'fill="#222"([^>]*)>([^<]*)</text>',
        svg,
    ):
        if "rotate" in extra or anchor != "middle":
            continue
        w = 0.6 * float(size) * len(content)
        boxes.append((float(x) - w / 2, float(x) + w / 2, float(y)))
    return boxes


def test_bar_value_labels_never_overlap() -> None:
    values = [
        [0.315, 2.68, 0.0166],
        [0.315, 2.38, 0.0165],
        [0.0621, 3.3, 2.12],
        [0.092, 2.44, 0.0648],
    ]
    for width in (500, 800, 960):
        svg = bar_chart(
            ["phase 1", "phase 2", "phase 3"],
            [BarSeries(f"c{i}", v) for i, v in enumerate(values)],
            title="MAE",
            y_label="MAE [m/s]",
            width=width,
        )
        boxes = _label_boxes(svg)
        for i, a in enumerate(boxes):
            for b in boxes[i + 1 :]:
                overlap_x = a[0] < b[1] and b[0] < a[1]
                assert not (overlap_x and abs(a[2] - b[2]) < 12), (width, a, b)
    assert bar_labels([0.0166, 0.0165], 30.0)[2]  # too narrow: written upright
    assert not bar_labels([0.0166, 0.0165], 60.0)[2]


def test_units_and_names_are_readable() -> None:
    assert pretty_unit("m2/s2") == "m\u00b2/s\u00b2"
    assert pretty_unit("1", "(fraction)") == "(fraction)"
    assert _key_name("safety_violation_steps") == "safety violation steps"
    assert _key_name("wall_time_s") == "wall time [s]"
    assert _key_name("code_version") == "code version"
    assert _scalar(None) == "not recorded"


def test_campaign_report_reads_without_raw_identifiers() -> None:
    report = _report(traced=2, n=1500)
    html = render_campaign_report(report)
    assert ">null<" not in html and "null" not in re.sub(r"<svg.*?</svg>", "", html, flags=re.S)
    cases = re.findall(r'<article class="case".*?</article>', html, flags=re.S)
    assert cases and all("<details" not in c for c in cases)  # evidence prints
    assert all("<h4>Metrics of this run</h4>" in c for c in cases)
    assert 'class="row-failed"' in html
    assert "m\u00b2/s\u00b2" in html or "m2/s2" not in html


def test_paper_report_tells_its_story() -> None:
    claims = [dict(c) for c in PAPER_CLAIMS]
    claims[1]["reason"] = "in phase 3 the headway stays in [54.1, 95.8] m"
    html = render_paper_report(_paper_runs(n=1500), layout=LAYOUT, claims=claims)
    line = claims_summary(claims)
    assert line == "1 of 2 claims reproduced (1 not reproduced; 1 measured, not judged)"
    assert html.index(line) < html.index('id="claims"')  # at the top
    assert "Why not:</strong> in phase 3 the headway stays in [54.1, 95.8] m" in html
    assert "Headway p3 \u2212 p4 [m]" in html  # the phase table's readable column names
    assert html.count("<svg") >= 4 + 3  # u4 in one panel per controller, and the rest
