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
from lbsc_fmi.binding.layout import ReportLayout
from lbsc_fmi.report._json import dumps
from lbsc_fmi.report._text import clean_text
from lbsc_fmi.report.campaign import campaign_context
from lbsc_fmi.report.junit import junit_xml
from lbsc_fmi.report.paper import PaperRun, paper_context, paper_summary
from lbsc_fmi.report.summary import campaign_summary
from lbsc_fmi.report.ticks import format_number
from lbsc_fmi.verification.results import CampaignReport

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
    return f"{text} {unit}".strip() if value is not None and math.isfinite(value) else text


def _general(value: float | None) -> str:
    """Shortest plain form (times such as phase edges: 0, 20, 70.5)."""
    if value is None or not math.isfinite(value):
        return format_number(value)
    return f"{value:g}"


def _slug(value: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "-", value).strip("-") or "x"


def _scalar(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else format_number(value)
    return str(value)


def _is_scalar_list(value: Any) -> bool:
    return isinstance(value, list | tuple) and all(
        not isinstance(v, Mapping | list | tuple) for v in value
    )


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
