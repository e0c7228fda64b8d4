"""Numerical stability: the largest stable dt against spacing and its prediction, the
hard cases each method survives or fails detectably, and the cost of the safeguards.

Groups: those of the task ``largest_stable_dt`` (bisections), the hard cases (simulations; each group one
case, every method, swept over its hard parameter), and the safeguard groups named in the
``safeguards`` option (a switch swept on and off).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import ndimage

from sphch import scene as scenes
from sphch.thermo import FreeEnergy
from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import figures
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import BASE_LABELS, label, max_epsilon, row, series, status_notes

BISECTION = "studies.tasks.stability:largest_stable_dt"
OPTIONS = {
    "reference": Key(str, "fd", "the method each hard case's Omega(t) is compared with", None),
    "safeguards": Key(list, [], "groups that switch a safeguard on and off", None),
    "window_fraction": Key((int, float), 1 / 60, "epsilon against the reference over t in [f t_end, t_end]",
                           in_range(0, 1, hi_open=True)),
    "binodal_cases": Key(list, [], "hard cases whose bulk phases are measured against the binodal", None),
    "binodal_from": Key((int, float), 0.2, "the bulk phases' mean is measured at every output from this fraction "
                        "of t_end on", in_range(0, 1)),
}


BULK_DEPTH = 2.0  # interface widths: a node this far from the other phase counts as bulk


def bulk_phases(c: np.ndarray, sc: scenes.Scene, fe: FreeEnergy) -> tuple[float, float]:
    """The median of c over the nodes of the c < 1/2 phase and of 1 - c over those of the other, each
    at least ``BULK_DEPTH`` interface widths from the other phase (NaN where there are none): the bulk,
    not the extremes, which on grids of a few nodes an interface sit in its discrete profile's
    overshoot near the interface."""
    depth = BULK_DEPTH * fe.interface_width / sc.sample_spacing
    pad = int(math.ceil(depth)) + 1
    px, py = sc.periodic
    B = np.pad(c > 0.5, ((pad, pad), (0, 0)), mode="wrap" if py else "edge")
    B = np.pad(B, ((0, 0), (pad, pad)), mode="wrap" if px else "edge")
    inside = (slice(pad, -pad), slice(pad, -pad))
    deep_B = ndimage.distance_transform_edt(B)[inside] >= depth
    deep_A = ndimage.distance_transform_edt(~B)[inside] >= depth
    return (float(np.median(c[deep_A])) if deep_A.any() else math.nan,
            float(np.median(1.0 - c[deep_B])) if deep_B.any() else math.nan)


def binodal_gaps(scene: dict, fields) -> list[tuple[float, float]]:
    """For each field, log10 of each bulk phase's distance to its boundary over the binodal's, c_A / c_b and
    (1 - c_B) / c_b (``bulk_phases``; the regular solution's binodal is symmetric). Far in a phase the
    log potential gives kT ln c = mu - omega and kT ln(1 - c) = -mu - omega, so a uniform chemical
    potential mu (Gibbs-Thomson, in small domains) moves the two by equal and opposite amounts and
    leaves their mean at 0: the mean measures how far the bulk is from local equilibrium, half their
    difference the Gibbs-Thomson shift mu / (kT ln 10)."""
    sc = scenes.validate(scene, "<study>")
    fe = FreeEnergy.from_scene(sc)
    low, _ = fe.binodal
    return [tuple(math.log10(x / low) for x in bulk_phases(c, sc, fe)) for c in fields]


def separation_time(scene: dict) -> float:
    """Linear theory: time for the fastest mode to grow from the noise amplitude to 0.5 (inf if stable).

    sigma_max = M f0''(c0)^2 / (4 kappa) for f0''(c0) < 0 (docs/model.md, free energies); the noise puts an amplitude of
    at most ``initial.amplitude`` in that mode, so this is a lower bound on the true time.
    """
    ini = scene["initial"]
    if ini["kind"] != "noise":
        return math.inf
    return FreeEnergy.from_scene(scenes.validate(scene, "<study>")).separation_time(ini["c0"], ini["amplitude"])


def _point(run) -> tuple:
    return tuple(sorted((k, v) for k, v in run.labels.items() if k not in BASE_LABELS))


def build(study, results) -> Page:
    opts = study.options
    rows, sections, said = [], [], []
    limit = [r for r in results.runs if r.task.func == BISECTION]
    if limit:
        sections.append(_limit_section(limit, rows))
        said += _limit_conclusions(limit)
    skip = {*(r.labels["group"] for r in limit), *opts["safeguards"]}
    groups = list(dict.fromkeys(r.labels["group"] for r in results.runs if r.labels["group"] not in skip))
    if groups:
        sections.append(_hard_section(results, groups, opts, rows))
        said += _hard_conclusions(results, groups, rows, opts)
    guards = [g for g in opts["safeguards"] if results.select(group=g)]
    if guards:
        sections.append(_safeguard_section(results, guards))
        said += [_safeguard_conclusion(results.select(group=g), g) for g in guards]
    if not said:
        said.append(Conclusion(f"Stability: {say.NOT_MEASURED} (this study has no runs)."))
    return Page(tuple(sections), quantities(rows), tuple(said))


def _binodal_text(rows, key) -> str:
    """The largest bulk-phase gap at the end and late mean gap of one case, with the run each is from."""
    name = {k: n for n, k in key.items()}
    parts = []
    for q, what in (("binodal_gap", "each bulk phase at the end within {v:.2f} decades of the binodal"),
                    ("binodal_mean_gap", "the two phases' mean at the late outputs within {v:.2f}")):
        got = [(r["value"], name.get((r["group"], r["method"], _coords(r)), r["method"])) for r in rows
               if r["quantity"] == q and r["group"] in {k[0] for k in key.values()} and say.finite(r["value"])]
        if got:
            v, who = max(got)
            parts.append(what.format(v=v) + f" ({who} the farthest)")
    return "; " + "; ".join(parts) if parts else ""


def _limit_conclusions(runs) -> list[Conclusion]:
    """The explicit limit against its prediction per method; the semi-implicit schemes' limits."""
    out, figure = [], "Largest stable dt against spacing"
    explicit = [r for r in runs if r.scene["time"]["scheme"] == "explicit-euler"]
    if explicit:
        ratios = {}
        for r in explicit:
            ratios.setdefault(r.method, []).append(r.summary.get("ratio", math.nan) if r.ok else math.nan)
        parts = []
        for m, v in ratios.items():
            got = [x for x in v if say.finite(x)]
            if not got:
                parts.append(f"{m} {say.NOT_MEASURED}")
            else:
                parts.append(f"{m} {min(got):.3g}" + (f" to {max(got):.3g}" if max(got) > min(got) else "")
                             + (f" ({len(v) - len(got)} of {len(v)} {say.NOT_MEASURED})" if len(got) < len(v) else ""))
        spacings = sorted({r.scene["domain"]["spacing"] for r in explicit}, reverse=True)
        out.append(Conclusion("Explicit Euler's largest stable dt over the limit `sphch info` predicts, at spacing "
                              + say.prose([f"{h:g}" for h in spacings]) + ": " + "; ".join(parts)
                              + " (1: the prediction is the limit).", figure, ("dt_ratio",)))
    for scheme in dict.fromkeys(r.scene["time"]["scheme"] for r in runs if r not in explicit):
        mine = [r for r in runs if r.scene["time"]["scheme"] == scheme]
        free = [r.method for r in mine if r.ok and r.summary.get("verdict") == "stable at every step tried"]
        bound = [f"{r.method} up to {r.summary.get('ratio', math.nan):.3g} times the explicit limit" for r in mine
                 if r.ok and r.method not in free]
        bad = [f"{r.method} ({r.status_text()})" for r in mine if not r.ok]
        top = max((r.task.params.get("high", math.nan) for r in mine), default=math.nan)
        parts = ([f"stable at every step tried (up to {say.num(top, 'g')} times the explicit limit) for "
                  + say.prose(free)] if free else []) + bound + ([f"{say.NOT_MEASURED} for " + say.prose(bad)]
                                                                  if bad else [])
        out.append(Conclusion(f"{scheme}: " + "; ".join(parts) + ".", figure, ("stable_at_every_step_tried",)))
    return out


def _hard_conclusions(results, groups, rows, opts) -> list[Conclusion]:
    """Per hard case: which methods it breaks, and how (detectably, silently, or by lagging); on the
    deep quenches, how far the bulk phases are from the binodal."""
    flagged = {q: {(r["group"], r["method"], _coords(r)) for r in rows if r["quantity"] == q and r["value"] == 1}
               for q in ("silent_failure", "lagging_dynamics")}
    out = []
    for g in groups:
        runs = results.select(group=g)
        broke = [f"{label(r)} ({r.status_text()})" for r in runs if not r.ok and not r.pending]
        key = {label(r): (g, r.method, _point(r)) for r in runs}
        silent = [n for n, k in key.items() if k in flagged["silent_failure"]]
        lagging = [n for n, k in key.items() if k in flagged["lagging_dynamics"]]
        pending = [label(r) for r in runs if r.pending]
        if broke:
            text = f"{g}: breaks " + "; ".join(broke) + f"; {len(runs) - len(broke) - len(pending)} runs ended ok"
        else:
            text = f"{g}: every one of the {len(runs) - len(pending)} computed runs ended ok"
        if silent:
            text += "; a silent failure (ok, but c left (0, 1) or the energy is not finite) in " + say.prose(silent)
        if lagging:
            text += "; lagging (ended ok, yet not separated five separation times in) in " + say.prose(lagging)
        if pending:
            text += f"; pending: {say.prose(pending)}"
        spoken = ("survived", "silent_failure", "lagging_dynamics")
        if g in opts["binodal_cases"]:
            text += _binodal_text(rows, key)
            spoken += ("binodal_gap", "binodal_mean_gap")
        out.append(Conclusion(text + ".", f"{g}: Omega(t)", spoken))
    return out


def _coords(quantity_row: dict) -> tuple:
    return tuple(sorted((k, v) for k, v in quantity_row.items()
                        if k not in ("quantity", "value", "pending", "note", *BASE_LABELS)))


def _safeguard_conclusion(runs, group) -> Conclusion:
    """What switching the safeguard costs: wall time and rejected steps of every run of its group."""
    parts = [f"{label(r)} {say.num(r.summary.get('wall_time_s'), '.3g', ' s')}, "
             f"{r.summary.get('steps', say.NOT_MEASURED)} steps ({r.summary.get('rejected_steps', 0)} rejected), "
             f"{r.status_text()}" for r in runs]
    return Conclusion(f"{group}: " + "; ".join(parts) + ".", "", ())


def _limit_section(runs, rows) -> Section:
    table, ser, pred = [], {}, {}
    for r in runs:
        s = r.summary
        scheme = r.scene["time"]["scheme"]
        h = r.scene["domain"]["spacing"]
        table.append({"method": r.method, "scheme": scheme, "spacing": h, "predicted (sphch info)":
                      s.get("predicted_dt", math.nan), "largest stable": s.get("dt_stable", math.nan),
                      "smallest unstable": s.get("dt_unstable", math.nan), "stable / predicted": s.get("ratio"),
                      "verdict": s.get("verdict", r.status_text()), "trials": len(s.get("trials", []))})
        ser.setdefault(f"{r.method}, {scheme}", []).append((h, s.get("dt_stable", math.nan)))
        if r.ok:
            pred.setdefault(r.method, []).append((h, s["predicted_dt"]))
        if scheme == "explicit-euler":
            rows.append(row("dt_ratio", s.get("ratio", math.nan), r))
        else:
            rows.append(row("stable_at_every_step_tried", float(s.get("verdict") == "stable at every step tried")
                            if r.ok else math.nan, r))
    series_ = [{"label": k, "x": [p[0] for p in sorted(v)], "y": [p[1] for p in sorted(v)]} for k, v in ser.items()]
    lines = [{"label": f"{m} predicted", "x": [p[0] for p in sorted(v)], "y": [p[1] for p in sorted(v)],
              "style": "--"} for m, v in pred.items()]
    df = pd.DataFrame(table)
    text = ("Each point is a bisection: fixed-step runs from a uniform bulk phase (c0 at the binodal, where every "
            "mode decays physically), stable if they end ok without the spread of c growing. Explicit Euler is "
            "bisected on dt to 1 %; the semi-implicit schemes on their own step ladder 2^(k/4). Dashed: the "
            "explicit limit `sphch info` predicts, 2 / (M lam (kappa lam + max f0'')) with lam the method's "
            "lap_bound. 'stable at every step tried' means no limit up to the top of the search.")
    return Section("Largest stable time step", text, figures=(Figure("Largest stable dt against spacing",
                   figures.line_plot(series_, xlabel="spacing", ylabel="dt", logx=True, logy=True, lines=lines,
                                     notes=status_notes(runs)), df),),
                   tables=(Table("Bisection results", df),))


def _hard_section(results, groups, opts, rows) -> Section:
    table, figs = [], []
    for g in groups:
        runs = results.select(group=g)
        refs = {_point(r): r for r in runs if r.method == opts["reference"]}
        ser = []
        for r in runs:
            s = r.summary if r.has_data else {}
            ref = refs.get(_point(r))
            window = (opts["window_fraction"] * r.scene["time"]["t_end"], r.scene["time"]["t_end"])
            eps = max_epsilon(r, ref, "omega_contour", window) if ref is not None and ref is not r \
                and ref.has_data and r.has_data else math.nan
            c_lo, c_hi = min(s.get("c_min") or [math.nan]), max(s.get("c_max") or [math.nan])
            silent = r.ok and not (0 < c_lo and c_hi < 1 and all(math.isfinite(e) for e in s.get("energy", [])))
            t_sep = separation_time(r.scene)
            spread = (s["c_max"][-1] - s["c_min"][-1]) if s.get("c_max") else math.nan
            lagging = r.ok and r.scene["time"]["t_end"] > 5 * t_sep and spread < 0.5
            gaps, late_mean = (math.nan,) * 2, math.nan
            if g in opts["binodal_cases"]:
                if r.ok and len(r.arrays.get("c", ())):
                    # the last output is t_end, so the last of the late ones is the end
                    late = binodal_gaps(r.scene, [c for t, c in zip(r.arrays["times"], r.arrays["c"])
                                                  if t >= opts["binodal_from"] * r.scene["time"]["t_end"]])
                    gaps, late_mean = late[-1], max(abs(0.5 * (a + b)) for a, b in late)
                rows.append(row("binodal_gap", max(map(abs, gaps)) if r.ok else math.nan, r))
                rows.append(row("binodal_mean_gap", late_mean if r.ok else math.nan, r))
            rows.append(row("survived", float(r.ok) if not r.pending else math.nan, r))
            rows.append(row("silent_failure", float(silent) if r.has_data else (math.nan if r.pending else 0.0), r))
            rows.append(row("lagging_dynamics", float(lagging) if r.has_data else (math.nan if r.pending else 0.0), r))
            if r.ok:
                rows.append(row("mass_drift", s.get("mass_drift", math.nan), r))
            table.append({"case": g, "run": label(r), "status": r.status_text(), "c_min": c_lo, "c_max": c_hi,
                          "spread at end": spread, "t_sep (linear theory)": t_sep,
                          "lagging": "yes" if lagging else "",
                          "log10 c_A / c_b at end": gaps[0], "log10 (1 - c_B) / c_b at end": gaps[1],
                          "largest |mean| of the two, late outputs": late_mean,
                          "energy rises": s.get("energy_increases"), "mass drift": s.get("mass_drift"),
                          f"max eps vs {opts['reference']}": eps, "steps": s.get("steps"),
                          "rejected": s.get("rejected_steps"), "wall_time_s": r.summary.get("wall_time_s")})
            t, om = series(r, "omega_contour")
            ser.append({"label": label(r), "x": t, "y": om})
        figs.append(Figure(f"{g}: Omega(t)", figures.line_plot(ser, xlabel="t", ylabel="Omega (contour)",
                                                               logx=True, logy=True, notes=status_notes(runs)),
                           pd.DataFrame([x for x in table if x["case"] == g])))
    text = ("Each case runs every method that supports it. A method may fail, but detectably: status diverged "
            "(with the time) or failed (with the reason), never an ok run with c outside (0, 1) or a "
            "non-finite energy (counted as a silent failure). A run is 'lagging' when it ended ok, more than "
            "five times the linear-theory separation time t_sep = ln(0.5/amplitude) 4 kappa / (M f0''(c0)^2) "
            "had passed, and max c - min c was still below 0.5: the scheme strode over the instability "
            "instead of following it. 'log10 c_A / c_b' and 'log10 (1 - c_B) / c_b' compare the two bulk "
            f"phases at the end (the median over the nodes at least {BULK_DEPTH:g} interface widths from the other "
            "phase) with the binodal c_b: 0 at equilibrium between flat interfaces. Far in a phase the "
            "log potential gives kT ln c = mu - omega and kT ln(1 - c) = -mu - omega, so the uniform chemical "
            "potential of small domains (Gibbs-Thomson) moves the two by equal and opposite amounts: their mean "
            "measures the distance from local equilibrium, half their difference mu / (kT ln 10). The mean is "
            f"taken at every output from {opts['binodal_from']:g} t_end on and its largest size reported: the "
            "bulk's ln c is held by no part of the error control, which is absolute in c. Safeguards in the shared "
            "schemes: a trial step "
            "that leaves (0, 1) or raises the energy is rejected and retried at a quarter of the step; below "
            "time.dt_min the run ends as diverged. Nothing clips c inside the log.")
    return Section("Hard cases", text, figures=tuple(figs), tables=(Table("Hard cases", pd.DataFrame(table)),))


def _safeguard_section(results, guards) -> Section:
    tables = []
    for g in guards:
        runs = results.select(group=g)
        df = pd.DataFrame([{"run": label(r), "status": r.status_text(),
                            "wall_time_s": r.summary.get("wall_time_s"), "steps": r.summary.get("steps"),
                            "rejected": r.summary.get("rejected_steps"),
                            "energy rises": r.summary.get("energy_increases"),
                            "c_min": min(r.summary.get("c_min") or [np.nan])} for r in runs])
        tables.append(Table(g, df))
    return Section("Safeguards and their cost", "The same run with a safeguard switched on and off: its cost "
                   "in wall time, steps and rejected steps, and what it prevents.", tables=tuple(tables))
