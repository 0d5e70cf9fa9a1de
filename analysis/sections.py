"""A section of the report made outside `analysis.report`: its text and its tables, as plain data.

`analysis.data_quality` and `analysis.paper_vs_data` build `ReportSection`s; the report turns each
`SectionTable` into one of its tables (on the page and as tables/<id>.csv) and renders the section
at its ``place``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

PLACES = ("after_completeness", "after_methods")


@dataclass
class SectionTable:
    """A table of a section: the frame, the columns shown (source -> heading) and their decimals."""

    id: str
    caption: str
    frame: pd.DataFrame
    columns: dict[str, str]
    digits: dict[str, int] = field(default_factory=dict)
    group_by: str | None = None
    note: str = ""


@dataclass
class ReportSection:
    """A titled part of the report: paragraphs, a list of points, tables, figures ((SVG text, alt text))."""

    id: str
    title: str
    place: str
    paragraphs: list[str] = field(default_factory=list)
    items: list[str] = field(default_factory=list)
    tables: list[SectionTable] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)
