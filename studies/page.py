"""What an analysis hands the report: its conclusions, sections of text, figures with the numbers
behind them, tables, and the quantities gates are evaluated on."""

from __future__ import annotations

from dataclasses import dataclass

import re

import pandas as pd


@dataclass(frozen=True)
class Figure:
    title: str
    png: str                 # base64 PNG, inlined in the page
    data: pd.DataFrame       # the numbers drawn, shown under the figure
    caption: str = ""


@dataclass(frozen=True)
class Table:
    title: str
    frame: pd.DataFrame
    caption: str = ""


@dataclass(frozen=True)
class Section:
    title: str
    text: str = ""
    figures: tuple[Figure, ...] = ()
    tables: tuple[Table, ...] = ()


@dataclass(frozen=True)
class Conclusion:
    """One sentence computed from the page's own numbers, shown at the top of the page.

    The report links it to the figure of that title and to every gate on one of ``quantities``
    whose ``where`` does not contradict ``labels`` (the rows the sentence is about: a sentence on the
    paper law links no gate on the cubic law's rows). A sentence that says which method is most
    accurate for its cost on one scene names that scene (``scene``, a scene of studies/scenes): the
    index gathers those sentences scene by scene.
    """
    text: str
    figure: str = ""
    quantities: tuple[str, ...] = ()
    scene: str = ""
    labels: tuple[tuple[str, object], ...] = ()


@dataclass(frozen=True)
class Page:
    sections: tuple[Section, ...]
    quantities: pd.DataFrame  # columns: quantity, value, pending, note, and the labels of each row
    conclusions: tuple[Conclusion, ...] = ()


def anchor(kind: str, title: str) -> str:
    """The id of a figure or gate in its page: stable across runs, as the title is."""
    return f"{kind}-" + (re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "x")


def quantities(rows: list[dict]) -> pd.DataFrame:
    """The quantities table from rows {quantity, value, [pending], [note], labels...}."""
    cols = ["quantity", "value", "pending", "note"]
    df = pd.DataFrame([{"pending": False, "note": "", **r} for r in rows])
    if df.empty:
        return pd.DataFrame(columns=cols)
    return df[cols + [c for c in df.columns if c not in cols]]
