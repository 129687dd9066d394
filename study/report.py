"""The study report, results/report.md: the facts of ``study.facts`` through a Jinja2 template.

The template (``study/templates/report.md.j2``) holds the prose. Every number and every verdict
about our results in it is a fact (``{{ ... }}``) or chosen by one (``{% if ... %}``); fixed text
is either about the paper or explains the method. A missing fact is an error
(``StrictUndefined``), never an empty string.
"""
from __future__ import annotations

from pathlib import Path

import jinja2

TEMPLATES = Path(__file__).parent / "templates"
TEMPLATE = "report.md.j2"


def fmt(value, spec: str = "g") -> str:
    """``format(value, spec)``; ``n/a`` for None (a fact that could not be computed)."""
    return "n/a" if value is None else format(value, spec)


def environment() -> jinja2.Environment:
    """The Jinja2 environment of the report: Markdown out (no HTML escaping), strict."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES),
                             undefined=jinja2.StrictUndefined, autoescape=False,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["f"] = fmt
    return env


def render(facts: dict, tables: dict[str, str], figures: dict[str, str],
           motion: list[str] = ()) -> str:
    """report.md from the facts, the rendered tables (``itae``, ``steady``, ``chattering``:
    ``study.tables`` at heading level 3), the figure file names ``{key: name}`` and the
    markdown lines of the motion section (``viewer.report``), placed before the footer."""
    return environment().get_template(TEMPLATE).render(facts=facts, tables=tables,
                                                       figures=figures, motion=list(motion))
