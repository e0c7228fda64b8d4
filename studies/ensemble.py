"""Seed ensembles: runs that differ only in their seeds, and statistics over them.

A run belongs to an ensemble when its labels carry a seed as a sweep coordinate (``SEEDS``: the
initial noise, the particle disorder); its ensemble is every run of the same group with the same
other labels. A statistic over an ensemble is the mean over its seeds with the Student-t interval
of that mean (docs/studies.md#ensembles): the seeds are independent samples of the same random
initial state, and with 8 of them the interval is about 0.84 standard deviations either side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .results import Run

SEEDS = ("initial.seed", "sph.seed")
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Ensemble:
    labels: dict            # the members' shared labels (no seed)
    runs: tuple[Run, ...]   # in seed order

    @property
    def method(self) -> str:
        return self.labels["method"]

    @property
    def seeds(self) -> list:
        return [tuple(r.labels[k] for k in SEEDS if k in r.labels) for r in self.runs]


def split(runs: list[Run]) -> tuple[list[Run], list[Ensemble]]:
    """The runs without a seed coordinate, and the ensembles of those with one (in order of first member)."""
    singles, members = [], {}
    for r in runs:
        if not any(k in r.labels for k in SEEDS):
            singles.append(r)
            continue
        shared = {k: v for k, v in r.labels.items() if k not in SEEDS}
        members.setdefault(tuple(sorted((k, repr(v)) for k, v in shared.items())), (shared, []))[1].append(r)
    ensembles = [Ensemble(shared, tuple(sorted(rs, key=lambda r: [r.labels.get(k, 0) for k in SEEDS])))
                 for shared, rs in members.values()]
    return singles, ensembles


def interval(values, confidence: float = CONFIDENCE) -> dict:
    """Mean of the finite values, the half-width of its t-interval and their count (NaN below two)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = int(v.size)
    mean = float(v.mean()) if n else math.nan
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * v.std(ddof=1) / math.sqrt(n)) if n >= 2 else math.nan
    return {"mean": mean, "half": half, "n": n}


def band(series: list[tuple[np.ndarray, np.ndarray]], confidence: float = CONFIDENCE):
    """(t, mean, lo, hi) over the times every member has: the mean of the members and its t-interval."""
    series = [(np.asarray(t, dtype=float), np.asarray(y, dtype=float)) for t, y in series if len(t)]
    if not series:
        return (np.array([]),) * 4
    times = [x for x in series[0][0] if all(np.isclose(t, x, rtol=1e-9).any() for t, _ in series[1:])]
    mean, lo, hi = [], [], []
    for x in times:
        got = interval([float(y[np.flatnonzero(np.isclose(t, x, rtol=1e-9))[0]]) for t, y in series], confidence)
        half = got["half"] if math.isfinite(got["half"]) else 0.0
        mean.append(got["mean"])
        lo.append(got["mean"] - half)
        hi.append(got["mean"] + half)
    return np.array(times), np.array(mean), np.array(lo), np.array(hi)


def overlap(a: dict, b: dict) -> float:
    """|mean_a - mean_b| over the sum of the two half-widths: at most 1 where the intervals overlap."""
    width = a["half"] + b["half"]
    if not (math.isfinite(width) and width > 0):
        return math.nan
    return abs(a["mean"] - b["mean"]) / width
