"""Reviewer-facing reports: the campaign's HTML report with summary.json and JUnit XML, and
the paper-reproduction report. Self-contained (inline CSS and SVG), no script, no network."""

from __future__ import annotations

from lbsc_fmi.report.html import (
    render_campaign_report,
    render_paper_report,
    write_campaign_report,
    write_paper_report,
)
from lbsc_fmi.report.junit import junit_xml
from lbsc_fmi.report.paper import PaperRun, paper_summary
from lbsc_fmi.report.summary import campaign_summary, overall_verdict

__all__ = [
    "PaperRun",
    "campaign_summary",
    "junit_xml",
    "overall_verdict",
    "paper_summary",
    "render_campaign_report",
    "render_paper_report",
    "write_campaign_report",
    "write_paper_report",
]
