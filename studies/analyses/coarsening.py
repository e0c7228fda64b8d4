"""Spinodal decomposition and coarsening (seed §3.1, Figs. 1-2): snapshots, Omega(t) with its
power law, the structure factor's length l(t) with its power law and local exponent, and eq. (27)'s
epsilon of every method against a reference method, both Omega ways; for seed ensembles
(``studies.ensemble``) the same as means over the seeds with their intervals."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sphch import metrics
from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import ensemble as ens
from .. import figures
from .. import time_error
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import (HEALTH, aligned, health_rows, health_table, label, max_epsilon, recomputed_time_error, row,
                     separation_time, series, status_notes)

OPTIONS = {
    "snapshots": Key(list, [0, 500, 1500, 3000, 6000], "snapshot times (the final state is added)", None),
    "window": Key(list, [500, 30000], "fit window [t0, t1] of the coarsening exponent", None),
    "reference": Key(str, "fd", "the method epsilon is measured against (seed eq. 27: fd)", None),
    "epsilon_window": Key(list, [], "[t0, t1] of the max_epsilon_* quantities (default: the fit window); "
                          "max_epsilon_*_fit is always over the fit window", None),
    "theory": Key((int, float), -1 / 3, "the exponent drawn as a line (Lifshitz-Slyozov)", in_range(-2, 2)),
    "time_error": time_error.OPTION,
    "ensemble_reference": Key(str, "spectral", "the method whose ensemble exponents every other ensemble's are "
                              "compared with (their intervals' overlap)", None),
}
OMEGAS = (("omega_canny", "Canny edges (seed)"), ("omega_contour", "c = 1/2 contour length"))
QUANTITIES = (*(f"{q}_{w}{s}" for w in ("canny", "contour") for q, s in (("exponent", ""), ("exponent", "_ci"),
              ("max_epsilon", ""), ("max_epsilon", "_fit"))), "exponent_length", "exponent_length_ci", *HEALTH,
              *(f"ensemble_{q}{s}" for q in ("exponent_contour", "exponent_canny", "exponent_length", "t_sep",
                                             "t_sep_difference", "max_epsilon_contour") for s in ("", "_ci")),
              "ensemble_exponent_contour_overlap", "ensemble_exponent_length_overlap")
# the separation time of an ensemble member: max c - min c first reaching this, between outputs
SEPARATED = 0.5


def build(study, results) -> Page:
    opts = study.options
    window = tuple(float(v) for v in opts["window"])
    runs, ensembles = ens.split(results.runs)
    rows, sections = [], []

    # a tier of ensembles alone (the large one) shows the first member of each
    shown = runs or [e.runs[0] for e in ensembles]
    png, data = figures.snapshot_grid([(label(r), r) for r in shown], [*opts["snapshots"], math.inf])
    whose = "every run" if runs else "the first member of every ensemble"
    sections.append(Section("Snapshots", f"The concentration of {whose} at the seed's Fig. 1 times and at the "
                            "end, from one continuous initial field; dark is c = 1.",
                            figures=(Figure("Snapshots", png, pd.DataFrame(data)),)))
    eps_window = tuple(float(v) for v in opts["epsilon_window"]) or window
    conclusions = _single_runs(results, runs, opts, window, eps_window, rows, sections) if runs else []
    if ensembles:
        section, conclusion = _ensemble_section(results, ensembles, opts, window, eps_window, rows)
        sections.append(section)
        conclusions.append(conclusion)
    rows += health_rows(results.runs)
    sections.append(Section("Conservation and cost", "Mass drift is max |m(t) - m(0)| / m(0); energy rises "
                            "count the output intervals over which the discrete energy grew.",
                            tables=(Table("Per run", health_table(results.runs)),)))
    return Page(tuple(sections), quantities(rows), tuple(conclusions))


def _single_runs(results, runs, opts, window, eps_window, rows, sections) -> list[Conclusion]:
    """The sections and conclusions of the runs outside the ensembles: Omega(t) and its exponent, l(t),
    epsilon against the reference; their quantities go into ``rows``, their sections into ``sections``."""
    fit_rows, figs = [], []
    for name, title in OMEGAS:
        ser, numbers = [], []
        for r in runs:
            t, om = series(r, name)
            ser.append({"label": label(r), "x": t, "y": om})
            numbers += [{"run": label(r), "t": a, name: b} for a, b in zip(t, om)]
            fit_rows.append(_fitted(rows, name.replace("omega", "exponent"), r, t, om, window, Omega=title))
        ref_line = _theory_line(ser, window, opts["theory"])
        figs.append(Figure(f"Omega(t), {title}", figures.line_plot(
            ser, xlabel="t", ylabel="Omega", logx=True, logy=True, lines=ref_line,
            notes=status_notes(runs)), pd.DataFrame(numbers),
            f"Fit window t in [{window[0]:g}, {window[1]:g}]; dashed: slope {opts['theory']:.3f}."))
    sections.append(Section(
        "Interface size and the coarsening exponent",
        "Omega(t) both ways (docs/metrics.md): the seed's Canny edge count times L0 on the L0 grid, and the "
        "length of the c = 1/2 contour. The exponent is the least-squares slope of log Omega against log t "
        "over the fit window, with its 95 % interval; theory (seed eq. 26) is -1/3.",
        figures=tuple(figs), tables=(Table("Fitted exponents", pd.DataFrame(fit_rows)),)))

    sections.append(_length_section(runs, window, -opts["theory"], rows))
    sections.append(_epsilon_section(results, runs, opts["reference"], window, eps_window, rows))
    return _conclusions(runs, opts, window, eps_window, rows)


def _fitted(rows, quantity, run, t, v, window, **columns) -> dict:
    """The power law of v(t) over the window: its exponent and interval half-width go into ``rows``
    (``quantity``, ``quantity``_ci), and its line of the fit table (with ``columns`` after the run)
    is returned."""
    fit = metrics.power_law(t, v, window)
    rows.append(row(quantity, fit["exponent"], run))
    rows.append(row(quantity + "_ci", (fit["ci_high"] - fit["ci_low"]) / 2, run))
    return {"run": label(run), **columns, "exponent": fit["exponent"], "ci_low": fit["ci_low"],
            "ci_high": fit["ci_high"], "points": fit["n_points"], "status": run.status_text()}


def local_exponent(t, v) -> tuple[np.ndarray, np.ndarray]:
    """d ln v / d ln t between successive outputs, at the geometric mean of their times (outputs with
    t > 0 and v > 0 only): where it is flat, a power law holds, and that is where to fit one."""
    t, v = np.asarray(t, dtype=float), np.asarray(v, dtype=float)
    ok = (t > 0) & (v > 0)
    lt, lv = np.log(t[ok]), np.log(v[ok])
    return np.exp(0.5 * (lt[1:] + lt[:-1])), np.diff(lv) / np.diff(lt)


def _length_section(runs, window, theory, rows) -> Section:
    ser, local, numbers, fits = [], [], [], []
    for r in runs:
        t, ell = series(r, "length_sk")
        ser.append({"label": label(r), "x": t, "y": ell})
        tm, p = local_exponent(t, ell)
        local.append({"label": label(r), "x": tm, "y": p})
        numbers += [{"run": label(r), "t": a, "length_sk": b} for a, b in zip(t, ell)]
        fits.append(_fitted(rows, "exponent_length", r, t, ell, window))
    xs = np.concatenate([s["x"] for s in local]) if local else np.array([])
    flat = [{"label": f"{theory:.3f}", "x": [xs.min(), xs.max()], "y": [theory, theory], "style": "k--"}] \
        if xs.size else []
    figs = (Figure("l(t) = 2 pi / k_1 of the structure factor", figures.line_plot(
                ser, xlabel="t", ylabel="l", logx=True, logy=True, lines=_theory_line(ser, window, theory),
                notes=status_notes(runs)), pd.DataFrame(numbers),
                f"Fit window t in [{window[0]:g}, {window[1]:g}]; dashed: slope {theory:.3f}."),
            Figure("Local exponent d ln l / d ln t", figures.line_plot(
                local, xlabel="t", ylabel="d ln l / d ln t", logx=True, lines=flat, notes=status_notes(runs)),
                pd.DataFrame([{"run": s["label"], "t": a, "local exponent": b}
                              for s in local for a, b in zip(s["x"], s["y"])]),
                f"Between successive outputs; dashed: {theory:.3f}."))
    return Section(
        "The structure factor's length and its local exponent",
        "l = 2 pi / k_1, k_1 the first moment of the circularly averaged structure factor S(k) of the sampled "
        "field (docs/metrics.md), the length scale coarsening studies use; it grows as t^(1/3) where Omega "
        "falls as t^(-1/3). The local exponent, d ln l / d ln t between successive outputs, shows where a power "
        "law holds, and so which fit window the data support; the fitted exponent is over the same window as "
        "Omega's, with its 95 % interval.",
        figures=figs, tables=(Table("Fitted exponents of l", pd.DataFrame(fits)),))


def _conclusions(runs, opts, window, eps_window, rows) -> list[Conclusion]:
    ref = opts["reference"]
    out = []
    # a time-dominated epsilon is the time scheme's difference: it is named apart, never ranked
    timed = {label(r): _row(rows, "max_epsilon_contour", r) for r in runs if r.method != ref}
    dominated = {k: q for k, q in timed.items() if q.get("time_verdict") == time_error.DOMINATED}
    eps = {k: q.get("value", math.nan) for k, q in timed.items() if k not in dominated}
    canny = {}
    for r in runs:
        if r.method != ref:
            q = _row(rows, "max_epsilon_canny", r)
            tag = f", {time_error.DOMINATED}" if q.get("time_verdict") == time_error.DOMINATED else ""
            canny[label(r)] = f"{say.num(q.get('value', math.nan))}{tag}"
    cost = {label(r): say.cost([r]) for r in runs}
    have, missing = say.ranked(eps)
    span = f"t in [{eps_window[0]:g}, {eps_window[1]:g}]"
    ref_runs = [r for r in runs if r.method == ref]
    ref_cost = say.cost(ref_runs) if ref_runs else say.NOT_MEASURED
    if have:
        (best, v), (worst, w) = have[0], have[-1]
        text = (f"Closest to {ref} over {span}: {best}, max epsilon {say.num(v)} by the contour length "
                f"({canny[best]} by Canny edges), at {cost[best]} against {ref}'s {ref_cost}")
        if len(have) > 1:
            text += f"; farthest: {worst}, max epsilon {say.num(w)} at {cost[worst]}"
        text += "."
        if missing:
            text += " Not measured for " + say.prose(missing) + "."
    elif not dominated:
        text = f"Agreement with {ref} over {span}: {say.NOT_MEASURED} (no run shares output times with a {ref} run)."
    else:
        text = f"Agreement with {ref} over {span}: no max epsilon that the time error does not dominate."
    if dominated:
        text += (f" {time_error.DOMINATED.capitalize()}, not a method difference (the time error of max epsilon "
                 f"not below a third of it): " + "; ".join(
                     f"{k}, max epsilon {say.num(q['value'])} with time error {say.num(q['time_error'])}"
                     for k, q in dominated.items()) + ".")
    out.append(Conclusion(text, "epsilon(t) against " + ref + ", " + OMEGAS[1][1],
                          ("max_epsilon_contour", "max_epsilon_canny"), scene=say.scene_of(runs)))
    out.append(_exponents(runs, rows, "exponent_contour", "Coarsening exponent of the contour length", window,
                          f"{opts['theory']:.3f} (Lifshitz-Slyozov)", "Omega(t), " + OMEGAS[1][1],
                          ("exponent_contour", "exponent_canny")))
    out.append(_exponents(runs, rows, "exponent_length", "Growth exponent of the structure factor's length l",
                          window, f"{-opts['theory']:.3f}", "l(t) = 2 pi / k_1 of the structure factor",
                          ("exponent_length",)))
    out.append(Conclusion(say.outcome(runs, label) + " " + say.health(runs, label), "Snapshots",
                          ("mass_drift", "energy_increases")))
    return out


def _exponents(runs, rows, quantity, what, window, theory, figure, names) -> Conclusion:
    """The range and mean of one fitted exponent over the runs, against theory."""
    have, missing = say.ranked({label(r): _value(rows, quantity, r) for r in runs})
    span = f"{what} over t in [{window[0]:g}, {window[1]:g}]"
    if not have:
        return Conclusion(f"{span}: {say.NOT_MEASURED}.", figure, names)
    mean = sum(v for _, v in have) / len(have)
    text = (f"{span}: from {have[0][1]:.3f} ({have[0][0]}) to {have[-1][1]:.3f} ({have[-1][0]}), mean {mean:.3f} "
            f"over {len(have)} runs, against {theory}.")
    if missing:
        text += " Not measured for " + say.prose(missing) + "."
    return Conclusion(text, figure, names)


def _row(rows, quantity, run) -> dict:
    """The quantity row of ``run`` ({} if it has none)."""
    want = {k: v for k, v in run.labels.items() if k != "scene"}
    return next((r for r in rows if r["quantity"] == quantity and all(r.get(k) == v for k, v in want.items())), {})


def _value(rows, quantity, run) -> float:
    """The value of the quantity row of ``run`` (NaN if it has none)."""
    return _row(rows, quantity, run).get("value", math.nan)


def _theory_line(ser, window, slope) -> list[dict]:
    """The theory slope through the geometric mean of the first run with data in the window."""
    for s in ser:
        t, y = np.asarray(s["x"]), np.asarray(s["y"])
        keep = (t >= window[0]) & (t <= window[1]) & (y > 0)
        if keep.sum() >= 2:
            t0, y0 = math.exp(np.log(t[keep]).mean()), math.exp(np.log(y[keep]).mean())
            x = np.array(window)
            return [{"label": f"t^{slope:.3f}", "x": x, "y": y0 * (x / t0) ** slope, "style": "k--"}]
    return []


def _epsilon_section(results, runs, reference, window, eps_window, rows) -> Section:
    refs = [r for r in runs if r.method == reference]
    ref = refs[0] if refs else None
    figs, text = [], (f"epsilon(t) = (Omega - Omega_{reference})^2 / Omega_{reference}^2 (seed eq. 27) over the "
                      f"fit window, for both Omega definitions; then the largest epsilon of every pair of runs. "
                      f"max_epsilon_* is the largest over t in [{eps_window[0]:g}, {eps_window[1]:g}], "
                      f"max_epsilon_*_fit over the whole fit window.")
    if any(results.rerun(r) is not None for r in runs):
        text += (f" Band and time_error: |epsilon - epsilon of the tight reruns| (docs/studies.md#time-error); a "
                 f"max epsilon whose time error is not below a third of it is {time_error.DOMINATED}, the time "
                 f"scheme's difference rather than the methods'.")
    if ref is None or not ref.has_data:
        why = "not in this study" if ref is None else ref.status_text()
        text += f" The reference {reference} has no data ({why}), so there is no epsilon against it yet."
        for r in runs:
            if r is not ref:
                for name, _ in OMEGAS:
                    for suffix in ("", "_fit"):
                        rows.append(row(name.replace("omega", "max_epsilon") + suffix, math.nan, r,
                                        note=f"reference {reference}: {why}", pending=ref is None or ref.pending))
    else:
        for name, title in OMEGAS:
            ser, numbers = [], []
            for r in runs:
                if r is ref:
                    continue
                t, eps, err = _epsilon_with_time_error(results, r, ref, name, window)
                s = {"label": label(r), "x": t, "y": eps}
                if err is not None:
                    # the band's floor keeps it on a log axis where the time error exceeds epsilon itself
                    s["band"] = (np.maximum(eps - err, eps * 1e-3), eps + err)
                ser.append(s)
                numbers += [{"run": label(r), "t": x, "epsilon": e, "time_error": d}
                            for x, e, d in zip(t, eps, np.full(eps.shape, math.nan) if err is None else err)]
                for suffix, w in (("", eps_window), ("_fit", window)):
                    v = max_epsilon(r, ref, name, w) if r.has_data else math.nan
                    rows.append(row(name.replace("omega", "max_epsilon") + suffix, v, r,
                                    **recomputed_time_error(results, [r, ref], v,
                                                            lambda a, b: max_epsilon(a, b, name, w))))
            figs.append(Figure(f"epsilon(t) against {reference}, {title}", figures.line_plot(
                ser, xlabel="t", ylabel="epsilon", logx=True, logy=True, notes=status_notes(runs)),
                pd.DataFrame(numbers)))
    pairs = []
    with_data = [r for r in runs if r.has_data]
    for i, a in enumerate(with_data):
        for b in with_data[i + 1:]:
            pairs.append({"run": label(a), "against": label(b),
                          **{f"max eps ({t})": max_epsilon(a, b, n, window) for n, t in OMEGAS}})
    return Section("Agreement between methods (seed eq. 27)", text, figures=tuple(figs),
                   tables=(Table("Largest epsilon of every pair of runs", pd.DataFrame(pairs)),))


def _epsilon_with_time_error(results, run, ref, name, window):
    """epsilon(t) of ``run`` against ``ref`` and its time error at each time, |epsilon - epsilon of the
    tight reruns| extrapolated for their own (None where the study has no reruns; NaN where a rerun lacks
    that time)."""
    t, a, b = aligned(run, ref, name, window)
    eps = metrics.epsilon(a, b)
    tight, tight_ref = results.rerun(run), results.rerun(ref)
    if tight is None and tight_ref is None:
        return t, eps, None
    err = np.full(eps.shape, math.nan)
    if (tight or run).has_data and (tight_ref or ref).has_data:
        tt, ta, tb = aligned(tight or run, tight_ref or ref, name, window)
        for i, x in enumerate(t):
            j = np.flatnonzero(np.isclose(tt, x, rtol=1e-9))
            if j.size:
                err[i] = abs(eps[i] - metrics.epsilon(ta[j[:1]], tb[j[:1]])[0])
    return t, eps, time_error.extrapolated(err, tight or tight_ref)


# what each ensemble member contributes: quantity -> the series it is measured on (None: not a fit)
MEMBER = {"exponent_contour": "omega_contour", "exponent_canny": "omega_canny", "exponent_length": "length_sk",
          "t_sep": None, "t_sep_difference": None, "max_epsilon_contour": None}
PAIRED = ("t_sep_difference", "max_epsilon_contour")  # against the reference member: none of its own


def _member(run, ref, window, eps_window) -> dict:
    """The quantities of one ensemble member: its three fitted exponents, its separation time, and against
    the reference method's member of the same seed (the same initial field, so the seeds' spread drops
    out) its separation time's relative difference and its max epsilon (NaN where not measured)."""
    out = dict.fromkeys(MEMBER, math.nan)
    if not run.has_data:
        return out
    for q, name in MEMBER.items():
        if name is not None:
            t, v = series(run, name)
            out[q] = metrics.power_law(t, v, window)["exponent"]
    out["t_sep"] = separation_time(run, SEPARATED)
    if ref is not None and ref is not run and ref.has_data:
        out["t_sep_difference"] = out["t_sep"] / separation_time(ref, SEPARATED) - 1.0
        out["max_epsilon_contour"] = max_epsilon(run, ref, "omega_contour", eps_window)
    return out


def _noise(run):
    """What makes a run's initial field: the noise's seed and the box (a seed on another box draws another
    field). The reference member of the same field shares it, whether the ensemble sweeps the seed or
    holds it (an ensemble of particle arrangements)."""
    return run.scene["initial"].get("seed"), tuple(run.scene["domain"]["size"])


def _name(e, boxes: bool = False) -> str:
    """The ensemble's method and coordinates, which seed it varies when that is not the noise's, and with
    ``boxes`` (the ensembles differ in box, as the large tier's) its box."""
    varied = [k for k in ens.SEEDS if k in e.runs[0].labels]
    size = e.runs[0].scene["domain"]["size"]
    return (label(e.runs[0], omit=ens.SEEDS) + ("" if varied == ["initial.seed"] else f" over {' and '.join(varied)}")
            + (f" on {size[0]:g} x {size[1]:g}" if boxes else ""))


def _several_boxes(ensembles) -> bool:
    return len({tuple(e.runs[0].scene["domain"]["size"]) for e in ensembles}) > 1


def _coords(e) -> dict:
    """The labels an ensemble's quantity rows carry (its members' coords without the seeds)."""
    return {k: v for k, v in e.labels.items() if k != "scene"}


def _twin(results, run):
    """The compared single run computed from the same task as this member (seed 1 is usually both), if it
    has a tight rerun: its time error stands for the ensemble's."""
    return next((r for r in results.runs if r.task.key == run.task.key and results.rerun(r) is not None), None)


def _ensemble_time_error(results, e, refs, window, eps_window) -> dict:
    """quantity -> time-error columns, from the first member that has a twin with a tight rerun."""
    for r in e.runs:
        twin = _twin(results, r)
        if twin is None:
            continue
        ref = refs.get(_noise(r))
        ref_twin = _twin(results, ref) if ref is not None else None
        tight, tight_ref = results.rerun(twin), results.rerun(ref_twin) if ref_twin is not None else None
        if not tight.has_data:
            return {q: time_error.fields(math.nan, math.nan) for q in MEMBER}
        own = _member(twin, ref_twin, window, eps_window)
        other = _member(tight, tight_ref or ref_twin, window, eps_window)
        return {q: time_error.fields(own[q], time_error.extrapolated(abs(own[q] - other[q]), tight))
                for q in MEMBER}
    return {}


def _ensemble_section(results, ensembles, opts, window, eps_window, rows) -> tuple[Section, Conclusion]:
    ref_method = opts["reference"]
    refs = {_noise(r): r for e in ensembles if e.method == ref_method for r in e.runs}
    summary, members, stats, bands = [], [], {}, {n: [] for n in ("omega_contour", "length_sk", "epsilon")}
    boxes = _several_boxes(ensembles)
    names = [_name(e, boxes) for e in ensembles]
    for e, name in zip(ensembles, names):
        per = [_member(r, refs.get(_noise(r)), window, eps_window) for r in e.runs]
        members += [{"ensemble": name, "seed": ", ".join(f"{k}={r.labels[k]}" for k in ens.SEEDS if k in r.labels),
                     "status": r.status_text(), **m} for r, m in zip(e.runs, per)]
        errors = _ensemble_time_error(results, e, refs, window, eps_window)
        bad = [r for r in e.runs if not r.has_data]
        note = f"{len(bad)} of {len(e.runs)} seeds without data: {bad[0].status_text()}" if bad else ""
        waiting = any(r.pending for r in e.runs)  # a statistic with members to come is not a verdict yet
        labels = _coords(e)
        stats[name] = {}
        entry = {"ensemble": name, "seeds": len(e.runs) - len(bad)}
        for q in MEMBER:
            got = ens.interval([m[q] for m in per])
            stats[name][q] = got
            if q in PAIRED and e.method == ref_method:
                continue
            rows.append(row(f"ensemble_{q}", got["mean"], note=note, pending=waiting, seeds=got["n"], **labels,
                            **errors.get(q, {})))
            rows.append(row(f"ensemble_{q}_ci", got["half"], note=note, pending=waiting, seeds=got["n"], **labels))
            entry[q] = got["mean"]
            entry[f"{q} ±"] = got["half"]
        summary.append(entry)
        for n in ("omega_contour", "length_sk"):
            t, mean, lo, hi = ens.band([series(r, n) for r in e.runs if r.has_data])
            bands[n].append({"label": f"{name} ({entry['seeds']} seeds)", "x": t, "y": mean, "band": (lo, hi)})
        if e.method != ref_method:
            pairs = [(r, refs.get(_noise(r))) for r in e.runs]
            eps = [(t, metrics.epsilon(a, b)) for t, a, b in
                   (aligned(r, ref, "omega_contour", window) for r, ref in pairs
                    if ref is not None and r.has_data and ref.has_data)]
            t, mean, lo, hi = ens.band(eps)
            bands["epsilon"].append({"label": name, "x": t, "y": mean, "band": (np.maximum(lo, mean * 1e-3), hi)})
    ref_name, overlaps = _overlaps(ensembles, names, stats, opts["ensemble_reference"], rows)
    theory = opts["theory"]
    notes = status_notes([r for e in ensembles for r in e.runs])
    local = [dict(zip(("label", "x", "y"), (s["label"], *local_exponent(s["x"], s["y"])))) for s in bands["length_sk"]]
    figs = (Figure("Ensemble mean of Omega(t), c = 1/2 contour length", figures.line_plot(
                bands["omega_contour"], xlabel="t", ylabel="Omega", logx=True, logy=True,
                lines=_theory_line(bands["omega_contour"], window, theory), notes=notes),
                _band_table(bands["omega_contour"], "omega_contour"),
                f"Band: the 95 % t-interval of the mean over the seeds; dashed: slope {theory:.3f}."),
            Figure("Ensemble mean of l(t) = 2 pi / k_1", figures.line_plot(
                bands["length_sk"], xlabel="t", ylabel="l", logx=True, logy=True,
                lines=_theory_line(bands["length_sk"], window, -theory), notes=notes),
                _band_table(bands["length_sk"], "length_sk"),
                f"Band: the 95 % t-interval of the mean over the seeds; dashed: slope {-theory:.3f}."),
            Figure("Local exponent of the ensemble mean of l", figures.line_plot(
                local, xlabel="t", ylabel="d ln l / d ln t", logx=True, notes=notes),
                pd.DataFrame([{"ensemble": s["label"], "t": a, "local exponent": b}
                              for s in local for a, b in zip(s["x"], s["y"])]),
                f"Between successive outputs of the mean; {-theory:.3f} is Lifshitz-Slyozov."),
            Figure(f"Ensemble mean of epsilon(t) against {ref_method} of the same seed", figures.line_plot(
                bands["epsilon"], xlabel="t", ylabel="epsilon", logx=True, logy=True, notes=notes),
                _band_table(bands["epsilon"], "epsilon"), "Band: the 95 % t-interval of the mean over the seeds."))
    text = (f"Runs that differ only in a seed (docs/studies.md#ensembles): of the initial noise (initial.seed, "
            f"every method from the same fields), of the particle arrangement (sph.seed, on one field), or of "
            f"both at once (each member its own field and its own particles). Each "
            f"quantity of the runs above, measured on every seed, and its mean "
            f"with the 95 % Student-t interval of the mean. The exponents are fitted over t in [{window[0]:g}, "
            f"{window[1]:g}]; t_sep is the first time max c - min c reaches {SEPARATED} (linear between outputs, "
            f"so resolved only to their spacing); t_sep_difference is its relative difference from the {ref_method} "
            f"run of the same seed and max epsilon is over t in [{eps_window[0]:g}, {eps_window[1]:g}] against that "
            f"run (the same initial field: the seeds' own spread drops out of both). Overlap: |mean - mean of "
            f"{opts['ensemble_reference']}| over the sum of both half-widths, at most 1 where the two intervals "
            f"overlap. The time error of each mean is that of the ensemble's member that has a tight rerun (seed 1, "
            f"the single run above).")
    section = Section("Seed ensembles", text, figures=figs,
                      tables=(Table("Means over the seeds, with the half-widths of their 95 % intervals",
                                    pd.DataFrame(summary)),
                              Table("Every member", pd.DataFrame(members))))
    return section, _ensemble_conclusion(stats, overlaps, ref_name, ref_method, window)


def _band_table(series, name) -> pd.DataFrame:
    return pd.DataFrame([{"ensemble": s["label"], "t": t, name: y, "low": a, "high": b}
                         for s in series for t, y, a, b in zip(s["x"], s["y"], *s["band"])])


def _overlaps(ensembles, names, stats, reference, rows) -> tuple[str | None, dict]:
    """The reference method's first ensemble, and each other ensemble's exponent intervals against its
    (``names``: the ensembles' names, which key ``stats``)."""
    ref, ref_name = next(((e, n) for e, n in zip(ensembles, names) if e.method == reference), (None, None))
    if ref is None:
        return None, {}
    out = {}
    for e, name in zip(ensembles, names):
        if e is ref:
            continue
        labels = _coords(e)
        waiting = any(r.pending for r in (*e.runs, *ref.runs))
        for q in ("exponent_contour", "exponent_length"):
            v = ens.overlap(stats[name][q], stats[ref_name][q])
            rows.append(row(f"ensemble_{q}_overlap", v, pending=waiting, seeds=stats[name][q]["n"], **labels))
            out[(name, q)] = v
    return ref_name, out


def _ensemble_conclusion(stats, overlaps, ref, paired_with, window) -> Conclusion:
    def pm(q):
        return "; ".join(f"{n} {s[q]['mean']:.3f} ± {s[q]['half']:.3f}" for n, s in stats.items()
                         if math.isfinite(s[q]["mean"]))

    n = max((s["exponent_contour"]["n"] for s in stats.values()), default=0)
    text = (f"Over {n} seeds (mean ± 95 % interval), t in [{window[0]:g}, {window[1]:g}]: the contour length's "
            f"exponent {pm('exponent_contour')}. The structure factor length's: {pm('exponent_length')}.")
    diffs = [f"{n} {100 * d['mean']:+.2f} ± {100 * d['half']:.2f} %" + ("" if abs(d["mean"]) > d["half"] else
                                                                        " (no difference)")
             for n, s in stats.items() if math.isfinite((d := s["t_sep_difference"])["mean"])]
    if diffs:
        text += f" Separation time against {paired_with} of the same seed: " + "; ".join(diffs) + "."
    for q, what in (("exponent_contour", "contour-length exponent"), ("exponent_length", "length exponent")) \
            if overlaps else ():
        apart = [(name, v) for (name, qq), v in overlaps.items() if qq == q and not v <= 1]
        if apart:
            text += (f" The {what} of " + say.prose(
                [f"{name} differs from {ref}'s by {abs(stats[name][q]['mean'] - stats[ref][q]['mean']):.3f} "
                 f"({v:.2g} times the two half-widths)" for name, v in apart]) + ".")
        else:
            text += f" Every {what} interval overlaps {ref}'s."
    return Conclusion(text, "Ensemble mean of Omega(t), c = 1/2 contour length",
                      ("ensemble_exponent_contour", "ensemble_exponent_length", "ensemble_exponent_contour_overlap"))
