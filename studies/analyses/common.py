"""What several analyses need: run labels, time series, quantity rows, status notes."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from sphch import metrics

from .. import time_error
from ..results import Run

BASE_LABELS = ("group", "method", "scene")
HEALTH = ("mass_drift", "energy_increases", "c_min", "c_max")  # the quantities of health_rows
CONVERGING = 0.5  # a fit order above this is an error that falls with N


def label(run: Run, omit: tuple[str, ...] = (), group: bool = False) -> str:
    """The method and the sweep coordinates, e.g. 'sph disorder=0.05'; with ``group``, 'group: ...' first."""
    parts = [f"{run.labels['group']}: {run.method}" if group else run.method]
    parts += [f"{k.split('.')[-1]}={v}" for k, v in run.labels.items() if k not in BASE_LABELS + omit]
    return " ".join(parts)


def coords(run: Run) -> dict:
    """The labels a quantity row carries: group, method and every sweep coordinate."""
    return {k: v for k, v in run.labels.items() if k != "scene"}


def series(run: Run, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of a per-output series of a run's summary; empty if it has none."""
    if not run.has_data:
        return np.array([]), np.array([])
    t = np.asarray(run.summary.get("times", []), dtype=float)
    v = np.asarray(run.summary.get(name, []), dtype=float)
    n = min(len(t), len(v))
    return t[:n], v[:n]


def values_at(run: Run, name: str, times) -> np.ndarray:
    """A per-output series of a run at the given output times (NaN where the run has no such output)."""
    t, v = series(run, name)
    out = []
    for T in times:
        j = np.flatnonzero(np.isclose(t, T, rtol=1e-9))
        out.append(float(v[j[0]]) if j.size else math.nan)
    return np.array(out)


def aligned(a: Run, b: Run, name: str, window=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The times both runs have (within the window), with both runs' values there."""
    ta, va = series(a, name)
    tb, vb = series(b, name)
    ia, ib = [], []
    for i, t in enumerate(ta):
        j = np.flatnonzero(np.isclose(tb, t, rtol=1e-9, atol=1e-12))
        if j.size and (window is None or window[0] * (1 - 1e-12) <= t <= window[1] * (1 + 1e-12)):
            ia.append(i)
            ib.append(int(j[0]))
    return ta[ia], va[ia], vb[ib]


def field_error(run: Run, ref: Run, t_from: float, t_to: float = math.inf) -> float:
    """max over the shared outputs t_from <= t <= t_to of ||c - c_ref||_2 / ||c_ref - mean c_ref||_2
    (the same sample grid); NaN where there is none."""
    if not (run.has_data and ref.has_data):
        return math.nan
    ta, tb = np.asarray(run.summary["times"]), np.asarray(ref.summary["times"])
    ca, cb = run.arrays.get("c"), ref.arrays.get("c")
    if ca is None or cb is None or ca.shape[1:] != cb.shape[1:]:
        return math.nan
    worst = math.nan
    for i, t in enumerate(ta):
        j = np.flatnonzero(np.isclose(tb, t, rtol=1e-9))
        if not t_from <= t <= t_to or not j.size or i >= len(ca) or j[0] >= len(cb):
            continue
        scale = np.linalg.norm(cb[j[0]] - cb[j[0]].mean())
        if scale > 0:
            e = float(np.linalg.norm(ca[i] - cb[j[0]]) / scale)
            worst = e if math.isnan(worst) else max(worst, e)
    return worst


def separation_time(run: Run, level: float) -> float:
    """The first time max c - min c reaches ``level``, linear between outputs (NaN if it never does)."""
    t, hi = series(run, "c_max")
    _, lo = series(run, "c_min")
    return metrics.first_crossing(t, hi - lo, level) if t.size else math.nan


def max_epsilon(a: Run, ref: Run, name: str, window) -> float:
    """max over the window of the seed's eq. (27) between two runs; NaN if they share no time."""
    t, va, vr = aligned(a, ref, name, window)
    eps = metrics.epsilon(va, vr)
    eps = eps[np.isfinite(eps)]
    return float(eps.max()) if eps.size else math.nan


def row(quantity: str, value: float, run: Run | None = None, note: str = "", pending: bool = False,
        **labels) -> dict:
    """One quantity row; a run that is not ok lends its status as the note (and pending flag)."""
    if run is not None:
        labels = dict(coords(run), **labels)
        if not run.ok:
            note = note or run.status_text()
            pending = pending or run.pending
    return {"quantity": quantity, "value": float(value) if value is not None else math.nan,
            "pending": pending, "note": note, **labels}


def status_notes(runs: list[Run], omit: tuple[str, ...] = ()) -> list[str]:
    """One line per run that is not ok: what a plot shows instead of NaNs."""
    return [f"{label(r, omit)}: {r.status_text()}" for r in runs if not r.ok]


def t_end(run: Run) -> float:
    return float(run.scene["time"]["t_end"])


def health_rows(runs: list[Run]) -> list[dict]:
    """Conservation and stability of every simulation: mass drift, energy rises, extremes of c."""
    out = []
    for r in runs:
        s = r.summary if r.has_data else {}
        out.append(row("mass_drift", s.get("mass_drift", math.nan), r))
        out.append(row("energy_increases", s.get("energy_increases", math.nan), r))
        out.append(row("c_min", min(s.get("c_min") or [math.nan]), r))
        out.append(row("c_max", max(s.get("c_max") or [math.nan]), r))
    return out


def health_table(runs: list[Run], omit: tuple[str, ...] = ()):
    """The same per run, with steps, wall time and status, as a table."""
    import pandas as pd

    rows = []
    for r in runs:
        s = r.summary
        rows.append({"run": label(r, omit), "status": r.status_text(), "c_min": min(s.get("c_min") or [math.nan]),
                     "c_max": max(s.get("c_max") or [math.nan]), "mass_drift": s.get("mass_drift", math.nan),
                     "energy_increases": s.get("energy_increases", math.nan), "steps": s.get("steps"),
                     "rejected": s.get("rejected_steps"), "wall_time_s": s.get("wall_time_s", math.nan)})
    return pd.DataFrame(rows)


def recomputed_time_error(results, runs: list[Run], value: float, measure) -> dict:
    """The time-error columns of ``value = measure(*runs)``: |value - measure(the tight reruns)|,
    extrapolated for the reruns' own time error (``time_error.extrapolated``).

    A run without a tight rerun stands for itself; {} when none of the runs has one (the study asked
    for none); a time error that cannot be measured (a rerun without data) is NaN, "not measured".
    """
    tight = [results.rerun(r) for r in runs]
    if all(t is None for t in tight):
        return {}
    if any(t is not None and not t.has_data for t in tight):
        return time_error.fields(value, math.nan)
    difference = abs(value - measure(*[t or r for t, r in zip(tight, runs)]))
    return time_error.fields(value, time_error.extrapolated(difference, next(t for t in tight if t is not None)))


def distance_time_error(results, runs: list[Run], value: float, distance) -> dict:
    """The time-error columns of a distance ``value`` between runs: the sum over the runs of the distance
    of each to its own tight rerun, extrapolated for the rerun's own time error, which bounds how far the
    time error can move ``value`` (the triangle inequality). {} when none of the runs has a rerun; NaN
    when a rerun has no data."""
    pairs = [(r, results.rerun(r)) for r in runs]
    pairs = [(r, t) for r, t in pairs if t is not None]
    if not pairs:
        return {}
    if any(not (r.has_data and t.has_data) for r, t in pairs):
        return time_error.fields(value, math.nan)
    return time_error.fields(value, sum(time_error.extrapolated(distance(r, t), t) for r, t in pairs))


def orders(h, e, tol: float, floor=0.0) -> dict:
    """Observed order p of e ~ h^p: least-squares over all points, pairwise, and the asymptotic flag.

    ``floor`` (one value, or one per point): errors at or below it are round-off and give no order;
    ``roundoff`` counts them, so that an operator exact at every point is told apart from a missing one.
    """
    h, e = np.asarray(h, dtype=float), np.asarray(e, dtype=float)
    floor = np.broadcast_to(np.asarray(floor, dtype=float), e.shape)
    keep = np.isfinite(e) & (e > floor)
    roundoff = int(np.sum(np.isfinite(e) & ~keep))
    h, e = h[keep], e[keep]
    order = np.argsort(-h)
    h, e = h[order], e[order]
    out = {"points": len(h), "roundoff": roundoff, "fit": math.nan, "pairwise": [], "last": math.nan,
           "asymptotic": False}
    if len(h) >= 2:
        out["fit"] = float(stats.linregress(np.log(h), np.log(e)).slope)
        out["pairwise"] = [float(math.log(e[i] / e[i + 1]) / math.log(h[i] / h[i + 1])) for i in range(len(h) - 1)]
        out["last"] = out["pairwise"][-1]
    if len(out["pairwise"]) >= 2:
        a, b = out["pairwise"][-2:]
        out["asymptotic"] = bool(abs(a - b) <= tol * max(abs(b), 1e-12))
    return out


def slopes(ser, powers=(2, 4)) -> list[dict]:
    """Reference lines N^-p, one per power p, through the first point of the first series that has one."""
    for s in ser:
        x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
        ok = np.isfinite(y) & (y > 0)
        if ok.any():
            x0, y0 = x[ok][0], y[ok][0]
            xs = np.array([x.min(), x.max()])
            return [{"label": f"N^-{p}", "x": xs, "y": y0 * (xs / x0) ** -p, "style": style}
                    for p, style in zip(powers, ("k:", "k-.", "k--"))]
    return []
