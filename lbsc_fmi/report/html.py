"""Self-contained HTML reports (inline CSS and SVG, no script, no network) and the files that
go with them: ``report.html``, ``summary.json`` and, for a campaign, ``junit.xml``."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.binding.analysis import AnalysisSection
from lbsc_fmi.report._json import dumps
from lbsc_fmi.report._text import clean_text
from lbsc_fmi.report._units import pretty_unit
from lbsc_fmi.report.campaign import campaign_context
from lbsc_fmi.report.junit import junit_xml
from lbsc_fmi.report.layout import PlotSpec, ReportLayout
from lbsc_fmi.report.paper import PaperRun, paper_context, paper_summary
from lbsc_fmi.report.summary import campaign_summary
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.verification.results.outcomes import CampaignReport

__all__ = [
    "render_campaign_report",
    "render_paper_report",
    "write_campaign_report",
    "write_paper_report",
]


def _finalize(value: Any) -> Any:
    # Strip what HTML forbids from every interpolated string; Markup (inline SVG) is ours.
    if isinstance(value, str) and not isinstance(value, Markup):
        return clean_text(value)
    return value


def _pct(value: float | None) -> str:
    """A probability as a percentage."""
    if value is None or not math.isfinite(value):
        return format_number(value)
    return f"{format_number(100.0 * value)} %"


def _margin(value: float | None, unit: str = "") -> str:
    text = format_number(value)
    unit = pretty_unit(unit, "(fraction)")
    return f"{text} {unit}".strip() if value is not None and math.isfinite(value) else text


_KEY_NAMES = {
    "mae": "MAE",
    "sha256": "SHA-256",
    "catalogue_sha256": "catalogue SHA-256",
    "fmi_version": "FMI version",
    "fmu": "FMU",
    "date_utc": "date (UTC)",
    "cpus": "CPUs",
    "gp": "GP",
    "gp_coverage": "GP coverage",
    "qp_time_us": "QP time [\u00b5s]",
    "step_time_us": "control step time [\u00b5s]",
    "c_delta": "c_\u03b4 (GP band width in \u03c3)",
    "v_d": "v_d (desired speed)",
    "p99": "99th percentile",
    # a run's departure from its reference input (the metrics' ``intervention``)
    "active_fraction": "time active (fraction of the steps)",
    "mean_abs": "mean |u \u2212 u_ref|",
    "max_abs": "max |u \u2212 u_ref|",
    "t_max": "time of the max [s]",
    "lbsc-fmi": "lbsc-fmi",
}
_KEY_UNITS = (("_us", "\u00b5s"), ("_ms", "ms"), ("_s", "s"), ("_mps", "m/s"), ("_m", "m"))


def _key_name(key: Any) -> str:
    """A readable name for a data key: ``safety_violation_steps`` -> ``safety violation
    steps``, ``wall_time_s`` -> ``wall time [s]``; names with no underscore stay as they are
    (they are symbols: FMU variable names such as ``v`` or ``F_w``)."""
    name = str(key)
    if name in _KEY_NAMES:
        return _KEY_NAMES[name]
    if "_" not in name:
        return name
    for suffix, unit in _KEY_UNITS:
        if name.endswith(suffix) and len(name) > len(suffix):
            return f"{name[: -len(suffix)].replace('_', ' ')} [{unit}]"
    if name.startswith(("min_", "max_")):
        return name  # a range of a recorded column: its identifier is the name
    return name.replace("_", " ")


def _general(value: float | None) -> str:
    """Shortest plain form (times such as phase edges: 0, 20, 70.5)."""
    if value is None or not math.isfinite(value):
        return format_number(value)
    return f"{value:g}"


def _slug(value: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", value).strip("-") or "x"


def _scalar(value: Any) -> str:
    if value is None:
        return "not recorded"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return _data_number(value)
    return str(value)


def _exact(value: Any) -> str:
    """As :func:`_scalar`, a float with every digit (a diff's values, data attributes)."""
    if isinstance(value, float) and math.isfinite(value):
        return repr(value)
    return _scalar(value)


def _data_number(value: float) -> str:
    """A number of the data tables (scenario, metrics, provenance) to four significant digits,
    without trailing zeros (0.015, 1650, 7.173); summary.json keeps every digit."""
    if not math.isfinite(value):
        return format_number(value)
    text = f"{value:.4g}"
    return format_number(value, 4) if "e" in text else text.replace("-", "\u2212")


def _flat(value: Any, path: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    """Nested data as (path, leaf) rows, ``design › GP › window``: a case's data as
    one narrow table that flows over columns and pages (nested tables cannot)."""
    if isinstance(value, Mapping) and value:
        items = [(_key_name(k), v) for k, v in value.items()]
    elif isinstance(value, list | tuple) and value and not _is_scalar_list(value):
        items = [(str(i), v) for i, v in enumerate(value, start=1)]
    else:
        return [(" › ".join(path), value)]
    return [row for key, item in items for row in _flat(item, (*path, key))]


def _is_scalar_list(value: Any) -> bool:
    return isinstance(value, list | tuple) and all(
        not isinstance(v, Mapping | list | tuple) for v in value
    )


_SUFFIXES = (" against its bounds", " against its reference")


def spec_name(spec: PlotSpec) -> str:
    """What a plotted signal is, with its unit: ``Distance to the lead car [m]`` (not ``z``)."""
    name = spec.title
    for suffix in _SUFFIXES:
        name = name.removesuffix(suffix)
    unit = spec.axis[spec.axis.rfind("[") + 1 : -1] if spec.axis.endswith("]") else ""
    unit = pretty_unit(unit)
    symbol = f" {spec.column}" if spec.column.lower() not in name.lower() else ""
    return f"{name}{symbol} [{unit}]" if unit else f"{name}{symbol}"


def column_names(layout: ReportLayout) -> dict[str, str]:
    """Column -> readable name with unit, for every signal the layout knows."""
    specs = (*layout.signals, layout.clf)
    names = {spec.column: spec_name(spec) for spec in specs}
    names["c_delta"] = _KEY_NAMES["c_delta"]
    return names


@cache
def _environment() -> Environment:
    env = Environment(
        loader=PackageLoader("lbsc_fmi.report", "templates"),
        autoescape=True,
        undefined=StrictUndefined,
        finalize=_finalize,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters.update(
        num=format_number,
        g=_general,
        pct=_pct,
        margin=_margin,
        slug=_slug,
        scalar=_scalar,
        exact=_exact,
        flat=_flat,
        key_name=_key_name,
        spec_name=spec_name,
        unit=pretty_unit,
        svg=Markup,
    )
    env.tests["scalar_list"] = _is_scalar_list
    return env


def render_campaign_report(report: CampaignReport) -> str:
    """The campaign's HTML report: verdicts, statistics, traced cases with plots, provenance."""
    return _environment().get_template("campaign.html").render(campaign_context(report))


def write_campaign_report(report: CampaignReport, out_dir: str | Path) -> dict[str, Path]:
    """Write ``report.html``, ``summary.json`` and ``junit.xml`` into ``out_dir`` (each file
    atomically); returns their paths under the keys ``html``, ``summary`` and ``junit``."""
    out = Path(out_dir)
    paths = {
        "html": out / "report.html",
        "summary": out / "summary.json",
        "junit": out / "junit.xml",
    }
    atomic_write_text(paths["summary"], dumps(campaign_summary(report)))
    atomic_write_text(paths["junit"], junit_xml(report))
    atomic_write_text(paths["html"], render_campaign_report(report))
    return paths


def render_paper_report(
    runs: Mapping[str, PaperRun],
    *,
    layout: ReportLayout,
    claims: Sequence[Mapping[str, Any]] = (),
    provenance: Mapping[str, Any] | None = None,
    gp_controller: str | None = None,
    analysis: Sequence[AnalysisSection] = (),
) -> str:
    """The reproduction report: the scenario's signals, the GP against the true model error,
    the controllers compared, per-phase results, the problem's linear analysis (when it has
    one), compute times and the claims table. ``runs`` maps a controller name to its run;
    the GP plots use ``gp_controller`` (default: "lbsc", else the first run with a GP)."""
    context = paper_context(
        runs,
        layout=layout,
        claims=claims,
        provenance=provenance or {},
        gp_controller=gp_controller,
        analysis=analysis,
    )
    context["names"] = column_names(layout)
    return _environment().get_template("paper.html").render(context)


def write_paper_report(
    runs: Mapping[str, PaperRun],
    out_dir: str | Path,
    *,
    layout: ReportLayout,
    claims: Sequence[Mapping[str, Any]] = (),
    provenance: Mapping[str, Any] | None = None,
    gp_controller: str | None = None,
    analysis: Sequence[AnalysisSection] = (),
) -> dict[str, Path]:
    """Write ``report.html`` and ``summary.json`` into ``out_dir`` (each atomically)."""
    out = Path(out_dir)
    paths = {"html": out / "report.html", "summary": out / "summary.json"}
    summary = paper_summary(
        runs, layout=layout, claims=claims, provenance=provenance or {}, analysis=analysis
    )
    atomic_write_text(paths["summary"], dumps(summary))
    html = render_paper_report(
        runs,
        layout=layout,
        claims=claims,
        provenance=provenance,
        gp_controller=gp_controller,
        analysis=analysis,
    )
    atomic_write_text(paths["html"], html)
    return paths
