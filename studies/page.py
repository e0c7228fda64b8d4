"""What an analysis hands the report: sections of text, figures with the numbers behind them,
tables, and the quantities gates are evaluated on."""

from __future__ import annotations

from dataclasses import dataclass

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
class Page:
    sections: tuple[Section, ...]
    quantities: pd.DataFrame  # columns: quantity, value, pending, note, and the labels of each row


def quantities(rows: list[dict]) -> pd.DataFrame:
    """The quantities table from rows {quantity, value, [pending], [note], labels...}."""
    cols = ["quantity", "value", "pending", "note"]
    df = pd.DataFrame([{"pending": False, "note": "", **r} for r in rows])
    if df.empty:
        return pd.DataFrame(columns=cols)
    return df[cols + [c for c in df.columns if c not in cols]]
