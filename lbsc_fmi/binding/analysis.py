"""A problem's own analysis for the reproduction report: titled sections of text, one table
and inline SVG figures, rendered generically (``ProblemBinding.analysis``)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["AnalysisSection"]


@dataclass(frozen=True)
class AnalysisSection:
    """One section: a title, a text (paragraphs separated by blank lines), a table (header,
    rows of already formatted cells; may be empty) and figures (each one ``<svg>`` element
    as a string, e.g. from :func:`lbsc_fmi.report.svg.line_plot`)."""

    title: str
    text: str
    table_header: tuple[str, ...]
    table_rows: tuple[tuple[str, ...], ...]
    figures: tuple[str, ...] = ()

    def problems(self) -> list[str]:
        """What is wrong with the section (rows that do not fit the header)."""
        width = len(self.table_header)
        return [
            f"{self.title}: table row {i} has {len(row)} cells, the header {width}"
            for i, row in enumerate(self.table_rows)
            if len(row) != width
        ]
