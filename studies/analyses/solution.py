"""The Cahn-Hilliard solution level of the convergence study (docs/studies.md#convergence).

One smooth start (noise on a coarse lattice, resolved by every N) run to the end by SPH against N,
against the support ratio, against disorder (several particle seeds) and with the support growing as
N^(1/2), and by the grid methods against N; every run measured against one spectral reference run
at a finer spacing and a tighter tolerance (group ``solution-reference``). Three errors per run:

- ``separation``: |t_sep - t_sep,ref| / t_sep,ref, t_sep the first time max c - min c reaches
  ``solution_level`` (linear between outputs): the run's over its nodes, the reference's over the
  same nodes (its field brought there at every output), so that both see the peaks of c through the
  same node set;
- ``energy``: max over ``energy_times`` of |F(t) - F_ref(t)| / |F_ref(t)|, F the method's own discrete
  energy;
- ``field``: at ``linear_time`` (in the linear regime), ||c - c_ref|| / ||c_ref - mean c_ref|| on the
  run's own sample grid, the reference brought to the run's nodes by its cubic spline (it is smooth
  and finer, so that interpolation adds nothing measurable) and from there to the grid as the run's
  field was, by the method's own ``sample`` (fem's interpolant from its vertices, SPH's Shepard
  interpolant from disordered particles).

Groups (``solution-`` + kind, optionally a qualifier such as ``-gmls``, each optionally with a
``-seeds`` twin holding the seeds without a tight rerun): ``n`` (SPH on the lattice, swept over spacing and ``sph.laplacian``), ``grid`` (the grid
methods), ``support`` (SPH at one N over ``sph.support_radius``), ``disorder`` (SPH over spacing and
``sph.disorder``) and ``growing`` (SPH at one disorder, the support radius zipped with the spacing).
The time error of a mean over seeds is that of the member with a tight rerun: the mean moved by
that member's change, reference rerun included.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from sphch import methods, metrics
from sphch import scene as scenes
from sphch.grid import interpolate
from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import ensemble, figures, time_error
from ..page import Conclusion, Figure, Section, Table
from .common import CONVERGING, orders, row, separation_time, slopes, values_at

PREFIX, REFERENCE, SEEDS_SUFFIX = "solution-", "solution-reference", "-seeds"
MEASURES = ("separation", "energy", "field")
NAMES = {"separation": "separation time", "energy": "energy F at fixed times", "field": "linear-regime field"}
QUANTITIES = tuple(f"solution_{k}_{m}" for k in ("order", "error") for m in MEASURES)
OPTIONS = {
    "solution_level": Key((int, float), 0.5, "solution level: the separation time is the first time max c - "
                          "min c reaches this", in_range(0, 1, lo_open=True, hi_open=True)),
    "linear_time": Key((int, float), 20.0, "solution level: the output time (in the linear regime) at which "
                       "the field is compared with the reference", in_range(0, None, lo_open=True)),
    "energy_times": Key(list, [60.0, 200.0], "solution level: the output times at which F is compared with the "
                        "reference", None),
}
FIGURE = "Cahn-Hilliard solution: {} error against N"


@dataclass(frozen=True, eq=False)  # compared (and hashed) as objects: a series is one
class Series:
    kind: str          # n, grid, support, disorder, growing
    method: str
    laplacian: str | None
    disorder: float
    runs: tuple        # every run of the series, seeds included

    @property
    def name(self) -> str:
        if self.method != "sph":
            return self.method
        lap = "" if self.laplacian == "brookshaw" else f" {self.laplacian}"
        where = "regular" if self.disorder == 0 else f"+-{self.disorder:g} L0"
        return f"sph{lap} {where}" + (", support ~ N^1/2" if self.kind == "growing" else "")

    def labels(self) -> dict:
        out = {"group": PREFIX + self.kind, "method": self.method}
        if self.method == "sph":
            out.update({"sph.laplacian": self.laplacian, "sph.disorder": self.disorder})
        return out


def _n(run) -> float:
    return run.scene["domain"]["size"][0] / run.scene["domain"]["spacing"]


def _kind(run) -> str:
    """n, grid, support, disorder or growing: the group's name after the prefix, up to its first '-'
    (a group may add a qualifier, e.g. ``solution-disorder-gmls``, and the ``-seeds`` suffix)."""
    return run.labels["group"].removeprefix(PREFIX).split("-")[0]


def collect(results) -> tuple[object | None, list[Series]]:
    """The reference run and the series of the solution groups (seeds merged)."""
    ref = next(iter(results.select(group=REFERENCE)), None)
    by = {}
    for r in results.runs:
        g = str(r.labels.get("group", ""))
        if not g.startswith(PREFIX) or g == REFERENCE:
            continue
        sph = r.scene["sph"]
        key = (_kind(r), r.method, sph["laplacian"] if r.method == "sph" else None,
               float(sph["disorder"]) if r.method == "sph" else 0.0)
        by.setdefault(key, []).append(r)
    return ref, [Series(*k, tuple(v)) for k, v in by.items()]


def _spline(ref, i: int, x, y) -> np.ndarray:
    """The reference's output i at the points (x, y), by its cubic spline."""
    periodic = (ref.scene["domain"]["boundary"] == "periodic",) * 2
    spacing = float(ref.arrays["x"][1] - ref.arrays["x"][0])
    return interpolate(ref.arrays["c"][i], spacing, periodic, x, y, order=3)


@functools.lru_cache(maxsize=128)
def _discretized(method: str, space_json: str):
    """(nodes (n, 2), sample) of a run's discretization, from its scene without the time settings (a
    tight rerun shares them): where its field lives and how its values reach the sample grid. SPH is
    assembled with Brookshaw's Laplacian: its particles and Shepard volumes, and so both, do not depend
    on the Laplacian."""
    data = json.loads(space_json)
    if method == "sph":
        data["sph"]["laplacian"] = "brookshaw"
    disc = methods.get(method).discretize(scenes.validate(data, "<solution level>"))
    return disc.points, disc.sample


def _view(run):
    return _discretized(run.method, json.dumps({k: v for k, v in run.scene.items() if k != "time"}, sort_keys=True))


def _seen(ref, run, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference's output i as the run sees its own field: (at the run's nodes, on its sample grid).

    Each method's field lives at its nodes (cell centres, fem's vertices, the particles) and reaches the
    sample grid by the method's own ``sample``: the identity where the nodes are the grid, fem's
    interpolant from its vertices, SPH's Shepard interpolant from disordered particles (which smooths
    over about one spacing: an error of first order in N). Those are the sampling's errors, not the
    solution's, so the reference goes the same way: its values at the run's nodes, then the run's
    sampling."""
    nodes, sample = _view(run)
    at = _spline(ref, i, nodes[:, 0], nodes[:, 1])
    return at, sample(at)


def _index(run, t: float) -> int | None:
    i = np.flatnonzero(np.isclose(np.asarray(run.arrays.get("times", [])), t, rtol=1e-9))
    return int(i[0]) if i.size else None


def field_error(run, ref, t: float) -> float:
    """||c - c_ref|| / ||c_ref - mean c_ref|| at time t on the run's sample grid, the reference seen through
    the run's own sampling (``_seen``); NaN without that output."""
    if not (run.has_data and ref.has_data):
        return math.nan
    i, j = _index(run, t), _index(ref, t)
    if i is None or j is None:
        return math.nan
    _, c_ref = _seen(ref, run, j)
    c_ref = c_ref.reshape(run.arrays["c"][i].shape)
    return float(np.linalg.norm(run.arrays["c"][i] - c_ref) / np.linalg.norm(c_ref - c_ref.mean()))


def reference_separation(ref, run, level: float) -> float:
    """The reference's separation time seen at the run's nodes: max - min of the reference at the run's
    nodes (``_seen``) at every output. A coarser node set misses the peaks of c by O(h^2) and so crosses
    later; seen at its own finer nodes the reference would charge that sampling to the run's error."""
    times = np.asarray(ref.arrays.get("times", []), dtype=float)
    spread = []
    for i in range(len(times)):  # up to the first output at the level: the crossing needs no later one
        spread.append(np.ptp(_seen(ref, run, i)[0]))
        if spread[-1] >= level:
            break
    return metrics.first_crossing(times[:len(spread)], spread, level) if spread else math.nan


def errors(run, ref, opts: dict) -> dict:
    """The three relative errors of one run against the reference (NaN where either lacks the data)."""
    if run is None or ref is None or not (run.has_data and ref.has_data):
        return dict.fromkeys(MEASURES, math.nan)
    level = opts["solution_level"]
    t_ref = reference_separation(ref, run, level)
    F, F_ref = values_at(run, "energy", opts["energy_times"]), values_at(ref, "energy", opts["energy_times"])
    energy = np.abs(F - F_ref) / np.abs(F_ref)
    return {"separation": abs(separation_time(run, level) - t_ref) / t_ref,
            "energy": float(energy.max()) if energy.size and np.all(np.isfinite(energy)) else math.nan,
            "field": field_error(run, ref, opts["linear_time"])}


def _points(results, s: Series, ref, opts, x) -> list[dict]:
    """Per abscissa x(run): the mean error over the seeds, its interval, and the mean's time error."""
    tight_ref = results.rerun(ref) if ref is not None else None
    out = []
    for at in sorted({x(r) for r in s.runs}):
        runs = [r for r in s.runs if x(r) == at]
        own = [errors(r, ref, opts) for r in runs]
        timed = next((r for r in runs if results.rerun(r) is not None), None)
        point = {"x": at, "seeds": len(runs), "status": "; ".join(sorted({r.status_text() for r in runs}))}
        for m in MEASURES:
            iv = ensemble.interval([e[m] for e in own])
            point[m] = iv["mean"]
            point[f"{m}_half"] = iv["half"] if iv["n"] >= 2 else 0.0
            if timed is None:
                point[f"{m}_shift"] = None
                continue
            here = own[runs.index(timed)][m]
            tight = results.rerun(timed)
            point[f"{m}_shift"] = time_error.extrapolated(errors(tight, tight_ref or ref, opts)[m] - here, tight)
        out.append(point)
    return out


def _time_fields(value: float, shift) -> dict:
    if shift is None:
        return {}
    return time_error.fields(value, abs(shift) if math.isfinite(shift) else math.nan)


def section(results, opts: dict, tol: float, rows: list) -> tuple[Section | None, list[Conclusion]]:
    """The solution-level section, its quantity rows (appended to ``rows``) and its conclusions."""
    ref, all_series = collect(results)
    if not all_series:
        return None, []
    figs, table, summary, finest_error = [], [], {}, {}
    by_n = [s for s in all_series if s.kind != "support"]
    points = {s: _points(results, s, ref, opts, _n) for s in by_n}
    for m in MEASURES:
        ser, data = [], []
        for s in by_n:
            p = points[s]
            ns = [q["x"] for q in p]
            mean = [q[m] for q in p]
            half = [q[f"{m}_half"] for q in p]
            spacing = [s.runs[0].scene["domain"]["size"][0] / n for n in ns]
            o = orders(spacing, mean, tol)
            shifts = [q[f"{m}_shift"] for q in p]
            if all(d is not None for d in shifts):
                tight = orders(spacing, [e + d for e, d in zip(mean, shifts)], tol)["fit"]
                o_time = _time_fields(o["fit"], tight - o["fit"])
            else:
                o_time = {}
            pending = all(r.pending for r in s.runs)
            bad = [f"{_n(r):g} per side: {r.status_text()}" for r in s.runs if not r.ok]
            note = "; ".join(bad) if bad else ("" if o["points"] >= 2 else "fewer than two errors")
            rows.append(dict(row(f"solution_order_{m}", o["fit"], None, note=note, pending=pending, **s.labels()),
                             **o_time))
            finest = p[-1] if p else {}
            rows.append(dict(row(f"solution_error_{m}", finest.get(m, math.nan), None, note=note, pending=pending,
                                 **s.labels()), **_time_fields(finest.get(m, math.nan), finest.get(f"{m}_shift"))))
            summary[(s, m)] = (o, o_time)
            finest_error[(s, m)] = finest.get(m, math.nan)
            table.append({"series": s.name, "measure": NAMES[m], "fit order": o["fit"],
                          "pairwise": ", ".join(f"{q:.2f}" for q in o["pairwise"]),
                          "error at the finest N": finest.get(m, math.nan),
                          "ci95 half-width": finest.get(f"{m}_half", math.nan),
                          "time error of the order": o_time.get("time_error", math.nan),
                          "time verdict": o_time.get("time_verdict", "")})
            band = ([e - h for e, h in zip(mean, half)], [e + h for e, h in zip(mean, half)])
            ser.append({"label": s.name, "x": ns, "y": mean, **({"band": band} if any(half) else {})})
            data += [{"series": s.name, "N": q["x"], "seeds": q["seeds"], "error": q[m],
                      "ci95 half-width": q[f"{m}_half"], "time error": abs(q[f"{m}_shift"])
                      if q[f"{m}_shift"] is not None else math.nan, "status": q["status"]} for q in p]
        figs.append(Figure(FIGURE.format(NAMES[m]), figures.line_plot(
            ser, xlabel="nodes per side N", ylabel=f"relative error of the {NAMES[m]}", logx=True, logy=True,
            lines=slopes(ser, (1, 2))), pd.DataFrame(data),
            "Mean over seeds where a series has several, band: 95 % interval of the mean (Student t)."))
    support = [s for s in all_series if s.kind == "support"]
    for s in support:
        p = _points(results, s, ref, opts, lambda r: float(r.scene["sph"]["support_radius"]))
        figs.append(Figure("Cahn-Hilliard solution: error against support radius", figures.line_plot(
            [{"label": NAMES[m], "x": [q["x"] for q in p], "y": [q[m] for q in p]} for m in MEASURES],
            xlabel="support radius / spacing", ylabel="relative error", logy=True),
            pd.DataFrame([{"support radius": q["x"], **{m: q[m] for m in MEASURES}, "status": q["status"]}
                          for q in p])))
    text = _description(ref, opts, support)
    sec = Section("The Cahn-Hilliard solution", text, figures=tuple(figs),
                  tables=(Table("Observed orders of the solution (e ~ h^p)", pd.DataFrame(table),
                                "Fit over every N; pairwise coarse to fine; the error at the finest N is the mean "
                                "over seeds; the time error of an order is the change of the fit when every "
                                "error moves by its tight rerun's change (docs/studies.md#time-error)."),))
    return sec, _conclusions(summary, finest_error)


def _description(ref, opts, support) -> str:
    where = "" if ref is None else (f" The reference is {ref.method} at spacing {ref.scene['domain']['spacing']:g} "
                                    f"and tolerance {ref.scene['time']['tolerance']:g}.")
    times = ", ".join(f"{t:g}" for t in opts["energy_times"])
    return ("One smooth start run to the end by each method, its error against a reference run: the separation "
            f"time (max c - min c reaches {opts['solution_level']:g}), F at t = {times} and the field at "
            f"t = {opts['linear_time']:g}, in the linear regime, on the run's own sample grid." + where
            + " SPH against N on the lattice, under disorder with several particle seeds (fixed support ratio) and "
            "with the support radius growing as N^(1/2); the grid methods against N for comparison"
            + ("; and SPH at one N against the support radius." if support else "."))


def _conclusions(summary: dict, finest: dict) -> list[Conclusion]:
    """Which SPH solution measures converge under disorder and at what order, against the seed's claim; then
    every SPH series' orders."""
    sph = sorted({s for s, _ in summary if s.method == "sph"}, key=lambda s: (s.kind, s.laplacian, s.disorder))
    if not sph:
        return []

    def order(s, m) -> str:
        o, t = summary[(s, m)]
        tag = f", {time_error.DOMINATED}" if t.get("time_verdict") == time_error.DOMINATED else ""
        return f"{say.num(o['fit'], '.2f')}{tag}"

    out = []
    fixed = [s for s in sph if s.kind == "disorder" and s.laplacian == "brookshaw"]
    if fixed:
        def levels(ss) -> str:
            return ", ".join(f"{order(s, m)} at +-{s.disorder:g} L0" for s in ss)

        parts, holds, partly, fails = [], [], [], []
        for m in MEASURES:
            up = [s for s in fixed if summary[(s, m)][0]["fit"] > CONVERGING]
            down = [s for s in fixed if s not in up]
            if not down:
                parts.append(f"the {NAMES[m]} converges (order {levels(up)})")
                holds.append(f"the {NAMES[m]}")
            elif not up:
                parts.append(f"the {NAMES[m]} does not (order {levels(down)})")
                fails.append(f"the {NAMES[m]}")
            else:
                parts.append(f"the {NAMES[m]} converges at " + say.prose([f"+-{s.disorder:g} L0" for s in up])
                             + " and not at " + say.prose([f"+-{s.disorder:g} L0" for s in down])
                             + f" (order {levels(fixed)})")
                partly.append(f"the {NAMES[m]} (up to +-{max(s.disorder for s in up):g} L0)")
        text = ("Under particle disorder, at the seed's fixed support ratio, SPH's (Brookshaw) Cahn-Hilliard solution "
                f"against a spectral reference (an order above {CONVERGING:g} counts as converging): "
                + "; ".join(parts) + ". So the seed's claim that its fourth derivative (eq. 12) is not sensitive "
                "to disorder holds for "
                + (say.prose(holds + partly) if holds or partly else "no measure of the solution")
                + (f" and not for {say.prose(fails)}" if fails else "")
                + ", while the same operator's pointwise error grows with N (the disorder section below).")
        for g in (s for s in sph if s.kind == "disorder" and s.laplacian != "brookshaw"):
            twin = next((s for s in fixed if s.disorder == g.disorder), None)
            if twin is not None:
                text += (f" With {g.laplacian} at +-{g.disorder:g} L0 the errors at the finest N are "
                         + say.prose([f"{say.num(finest[(g, m)], '.2g')} in the {NAMES[m]} (Brookshaw "
                                      f"{say.num(finest[(twin, m)], '.2g')}), order {order(g, m)}" for m in MEASURES])
                         + ".")
        out.append(Conclusion(text, FIGURE.format(NAMES["separation"]), QUANTITIES))
    rest = [f"{s.name}: " + say.prose([f"the {NAMES[m]} at order {order(s, m)}" for m in MEASURES]) for s in sph]
    out.append(Conclusion("Fit orders of the solution's errors against the spectral reference: " + "; ".join(rest)
                          + ".", FIGURE.format(NAMES["field"]), QUANTITIES))
    return out
