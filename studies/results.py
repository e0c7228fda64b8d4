"""A study's results: each task with its summary, selectable by label, as a pandas table."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import pandas as pd

from . import time_error
from .store import Store
from .task import Task, failed

SCALARS = (int, float, str, bool, type(None))


@dataclass(frozen=True)
class Run:
    task: Task
    summary: dict
    store: Store

    @property
    def labels(self) -> dict:
        return self.task.labels

    @property
    def method(self) -> str:
        return self.task.method

    @property
    def scene(self) -> dict:
        return self.task.params["scene"]

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def pending(self) -> bool:
        return bool(self.summary.get("unavailable"))

    @property
    def has_data(self) -> bool:
        """Ok, or diverged with the outputs before the divergence."""
        return self.status == "ok" or (self.status == "diverged" and len(self.summary.get("times", [])) > 1)

    def status_text(self) -> str:
        s = self.summary
        if self.pending:
            return f"pending: {s['reason']}"
        if s["status"] == "diverged":
            return f"diverged at t = {s.get('t_fail', math.nan):.6g}: {s['reason']}"
        if s["status"] == "failed":
            return f"failed: {s['reason']}"
        return "ok"

    @cached_property
    def arrays(self) -> dict:
        got = self.store.read(self.task.key)
        return {} if got is None else got[1]


class Results:
    """The compared runs (``runs``) and, apart, their tight reruns for the time error (``rerun``)."""

    def __init__(self, tasks: tuple[Task, ...], store: Store, transient: dict):
        self.all_runs = []
        for t in tasks:
            summary = transient.get(t.key) or store.summary(t.key) or failed("not computed")
            self.all_runs.append(Run(t, summary, store))
        # the analyses compare ``runs``; a tight rerun only measures the time error of its run
        self.runs = [r for r in self.all_runs if not time_error.is_rerun(r.task)]
        self._reruns = {time_error.pair_key(r.labels): r for r in self.all_runs if time_error.is_rerun(r.task)}

    def rerun(self, run: Run) -> Run | None:
        """The tight rerun of ``run`` (studies/time_error.py), or None if the study asked for none."""
        return self._reruns.get(time_error.pair_key(run.labels))

    def select(self, **labels) -> list[Run]:
        return [r for r in self.runs if all(r.labels.get(k) == v for k, v in labels.items())]

    def one(self, **labels) -> Run | None:
        got = self.select(**labels)
        return got[0] if got else None

    def table(self) -> pd.DataFrame:
        """One row per run: labels, key, status and the scalar results (nested one level, 'a.b')."""
        rows = []
        for r in self.all_runs:
            row = dict(r.labels, key=r.task.key, status=r.status, status_text=r.status_text(),
                       pending=r.pending)
            for k, v in r.summary.items():
                if k in ("status", "scene", "versions", "code", "traceback", "key"):
                    continue
                if isinstance(v, SCALARS):
                    row[k] = v
                elif isinstance(v, dict):
                    row.update({f"{k}.{j}": x for j, x in v.items() if isinstance(x, SCALARS)})
            rows.append(row)
        return _uniform(pd.DataFrame(rows))


def _uniform(df: pd.DataFrame) -> pd.DataFrame:
    """Columns of one type each (Parquet needs it): a column mixing kinds becomes text."""
    for col in df.columns:
        kinds = {type(v) for v in df[col] if v is not None and not (isinstance(v, float) and math.isnan(v))}
        if len(kinds) > 1 and not kinds <= {int, float}:
            df[col] = df[col].map(lambda v: None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v))
    return df
