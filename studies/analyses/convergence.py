"""Convergence (docs/studies.md, convergence): Laplacian, biharmonic and a solved problem on sin sin, against
resolution, support ratio and disorder, with observed orders by fit and pairwise; and the Cahn-Hilliard
solution itself (``solution``), the third level.

Groups the spec is expected to have (any may be missing): ``n`` (SPH on the regular lattice at
a fixed support ratio, swept over ``domain.spacing`` and possibly ``sph.laplacian``), ``support``
(SPH swept over ``sph.support_radius``), ``disorder`` and ``disorder-gmls`` (SPH swept over
spacing, ``sph.disorder``, ``sph.seed`` and possibly ``sph.laplacian``), ``support-growing`` (the
support radius zipped with the spacing) and ``grid`` (the grid methods swept over spacing); the
``solution-*`` groups are simulations (``solution``). Every operator run, of these groups or any
other (boundary boxes), gives its ``mass_leak``.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sphch.validation import Key, in_range, one_of

from .. import conclusions as say
from .. import ensemble, figures
from .. import time_error
from . import solution
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import CONVERGING, orders, row, slopes

OPERATORS = ("laplacian", "biharmonic", "solution")
QUANTITIES = (*(f"{q}_{op}{s}" for op in OPERATORS for q, s in (("order", ""), ("max_error", ""),
              ("order", "_disordered"), ("order", "_growing"))), "mass_leak",
              *solution.QUANTITIES)
GROWING = "support-growing"  # the group whose support radius grows as N^(1/2) (zipped with the spacing)
NAMES = {"laplacian": "Laplacian", "biharmonic": "biharmonic", "solution": "solved problem"}
OPTIONS = {
    "norm": Key(str, "rms", "error norm of the figures and orders: 'rms' or 'max'", one_of("rms", "max")),
    "asymptotic_tol": Key((int, float), 0.1, "the last two pairwise orders agree within this fraction: "
                          "the asymptotic range is reached", in_range(0, 1)),
    "roundoff_factor": Key((int, float), 10, "an error below this many times the round-off scale its operator "
                           "task recorded (eps (lap_bound / k^2)^p) is round-off: it gives no order",
                           in_range(1, None)),
    "time_error": time_error.OPTION,
    **solution.OPTIONS,
}
EXACT = "exact to round-off"


def _err(run, op: str, norm: str) -> float:
    return run.summary.get("errors", {}).get(f"{op}_{norm}", math.nan) if run.ok else math.nan


def _roundoff(run, op: str) -> float:
    """The round-off scale of the run's operator (0 when its task recorded none: every error counts)."""
    return run.summary.get("roundoff", {}).get(op, 0.0) if run.ok else 0.0


def _note(o: dict, runs, factor: float) -> str:
    """Why a fit gives no order: every error is round-off, a run did not end ok, or too few points."""
    if o["points"] >= 2:
        return ""
    if o["roundoff"] and o["points"] == 0:
        return f"{EXACT}: every error within {factor:g} eps (lap_bound / k^2)^p"
    bad = [r.status_text() for r in runs if not r.ok]
    return bad[0] if bad else "fewer than two errors above round-off"


def _n(run) -> float:
    return run.scene["domain"]["size"][0] / run.scene["domain"]["spacing"]


def build(study, results) -> Page:
    opts = study.options
    norm, tol, factor = opts["norm"], opts["asymptotic_tol"], opts["roundoff_factor"]
    rows, sections, order_table = [], [], []
    by_method = _resolution_runs(results)

    figs = []
    for op in OPERATORS:
        ser, data = [], []
        for name, runs in by_method.items():
            runs = sorted(runs, key=_n)
            hs = [r.scene["domain"]["spacing"] for r in runs]
            es = [_err(r, op, norm) for r in runs]
            ser.append({"label": name, "x": [_n(r) for r in runs], "y": es})
            data += [{"run": name, "N": _n(r), "spacing": h, "error": e, "status": r.status_text()}
                     for r, h, e in zip(runs, hs, es)]
            o = orders(hs, es, tol, [factor * _roundoff(r, op) for r in runs])
            order_table.append({"operator": op, "run": name, "fit order": o["fit"],
                                "pairwise": ", ".join(f"{p:.2f}" for p in o["pairwise"]),
                                "asymptotic": o["asymptotic"], "points": o["points"],
                                "at round-off": o["roundoff"]})
            ref = runs[0] if runs else None
            pending = bool(runs) and all(r.pending for r in runs)
            note = _note(o, runs, factor)
            labels = {"method": ref.method if ref else name, "group": ref.labels["group"] if ref else ""}
            if ref is not None and _laplacian(ref):
                labels["sph.laplacian"] = _laplacian(ref)
            rows.append(row(f"order_{op}", o["fit"], None, note=note, pending=pending, **labels))
            finite = [e for e in es if math.isfinite(e)]
            rows.append(row(f"max_error_{op}", max(finite) if finite else math.nan, None,
                            note="" if finite else note, pending=pending, **labels))
        figs.append(Figure(f"{op} error against N", figures.line_plot(
            ser, xlabel="nodes per side N", ylabel=f"relative {norm} error", logx=True, logy=True,
            lines=slopes(ser, (2, 4))), pd.DataFrame(data)))
    sections.append(Section(
        "Against resolution", f"Relative {norm} error of each operator on u = sin(2 pi x/L) sin(2 pi y/L), L = "
        "fixed, N nodes per side; SPH at a fixed support radius in units of the spacing. The solved problem is "
        "(I + tau lap^2) x = (1 + tau k^4) u with tau = 1/k^4 through the method's own resolvent.",
        figures=tuple(figs),
        tables=(Table("Observed orders (e ~ h^p)", pd.DataFrame(order_table),
                      f"Fit: least squares over every point above round-off ({factor:g} eps (lap_bound / k^2)^p "
                      "for the p-th power of the Laplacian, p = 0 for the solve: the operator's amplification "
                      "of one ulp in u at the highest mode the method resolves); pairwise: between neighbours, "
                      f"coarse to fine; asymptotic: the last two pairwise orders agree within {tol:.0%}."),)))

    support = sorted(results.select(group="support"), key=lambda r: r.labels["sph.support_radius"])
    if support:
        ser = [{"label": op, "x": [r.labels["sph.support_radius"] for r in support],
                "y": [_err(r, op, norm) for r in support]} for op in OPERATORS]
        data = [{"support_radius": r.labels["sph.support_radius"], "N": _n(r),
                 **{op: _err(r, op, norm) for op in OPERATORS}, "status": r.status_text()} for r in support]
        sections.append(Section("Against support ratio", "SPH on the regular lattice at one N, the kernel support "
                                "radius in units of the spacing swept (the seed uses 3.1).",
                                figures=(Figure("SPH error against support radius", figures.line_plot(
                                    ser, xlabel="support radius / spacing", ylabel=f"relative {norm} error",
                                    logy=True), pd.DataFrame(data)),)))

    sections.append(_disorder_section(results, norm, tol, factor, rows))
    growing = _growing_section(results, norm, tol, factor, rows)
    if growing is not None:
        sections.append(growing)
    rows += [row("mass_leak", r.summary.get("mass_leak", math.nan) if r.ok else math.nan, r,
                 conservative=_laplacian(r) in (None, "brookshaw"),
                 **({"sph.laplacian": _laplacian(r)} if _laplacian(r) else {}))
             for r in results.runs if r.task.func != time_error.SIMULATE]
    # operators alone, no time stepping: every quantity's time error is zero, so none is time-dominated
    rows = [dict(q, **time_error.fields(q["value"], 0.0)) for q in rows]
    solved, said = solution.section(results, opts, tol, rows)
    if solved is not None:
        sections.append(solved)
    return Page(tuple(sections), quantities(rows), tuple(said + _conclusions(by_method, rows, norm)))


def _conclusions(by_method, rows, norm) -> list[Conclusion]:
    out = []
    for op in OPERATORS:
        parts, errors = [], {}
        for name, runs in by_method.items():
            method = runs[0].method if runs else name
            got = {q: r for q in (f"order_{op}", f"max_error_{op}") for r in rows
                   if r["quantity"] == q and r.get("method") == method
                   and r.get("group") == (runs[0].labels["group"] if runs else "")
                   and r.get("sph.laplacian") == (_laplacian(runs[0]) if runs else None)}
            order, err = got[f"order_{op}"]["value"], got[f"max_error_{op}"]["value"]
            errors[name] = tuple(_err(r, op, norm) for r in sorted(runs, key=_n))
            why = got[f"order_{op}"]["note"]
            if say.finite(order):
                parts.append(f"{name} at order {order:.2f}")
            elif why.startswith(EXACT):
                worst = max((_err(r, op, norm) / _roundoff(r, op) for r in runs if _roundoff(r, op) > 0),
                            default=math.nan)
                parts.append(f"{name} {EXACT} (largest error {err:.1e}; at most {worst:.2g} times its "
                             "round-off scale at any N)")
            else:
                parts.append(f"{name}: order {say.NOT_MEASURED}" + (f" ({why})" if why else ""))
        same = [f"{b} and {a}" for a, b in figures.coinciding(
            [{"label": k, "x": np.arange(len(v)), "y": v} for k, v in errors.items()]).items()]
        text = f"Order of the {NAMES[op]} (fit of the {norm} error against the spacing): " + "; ".join(parts) + "."
        if same:
            text += (" The errors of " + say.prose(same) + " agree to 1e-9 at every N: one curve lies on the "
                     "other (drawn dashed in the figure).")
        out.append(Conclusion(text, f"{op} error against N", (f"order_{op}", f"max_error_{op}")))
    dis = [r for r in rows if r["quantity"].endswith("_disordered")]
    for lap in sorted({r["sph.laplacian"] for r in dis}, key=lambda op: (op != "brookshaw", op)):
        mine = [r for r in dis if r["sph.laplacian"] == lap]
        worst = max((r["sph.disorder"] for r in mine), default=math.nan)
        at = {r["quantity"].removeprefix("order_").removesuffix("_disordered"): r["value"]
              for r in mine if r["sph.disorder"] == worst}
        parts = [f"the {NAMES[op]} {say.num(at.get(op, math.nan), '.2f')}" for op in OPERATORS]
        text = (f"Under the largest disorder ({worst:g} L0) the fit orders of {_sph_name(lap)} ({lap}) are "
                + say.prose(parts) + "; an order near 0 or below means the error stops decreasing with N.")
        if lap == "brookshaw":
            lattice = next((r["value"] for r in mine if r["sph.disorder"] == 0
                            and r["quantity"] == "order_biharmonic_disordered"), math.nan)
            text += (f" The seed's eqs. (16) and (17) put the nested biharmonic's truncation error at "
                     f"|grad A| O(h^4 (L0/h)^(2 zeta + 2)) on the lattice and |grad A| O(d^2 L0^2 (L0/h)^(2 zeta + 2)) "
                     f"under disorder: at a fixed support ratio, with d a fixed fraction of L0, both order 4. "
                     f"Measured: {say.num(lattice, '.2f')} on the lattice and "
                     f"{say.num(at.get('biharmonic', math.nan), '.2f')} at +-{worst:g} L0.")
            solved, pointwise = at.get("solution", math.nan), at.get("biharmonic", math.nan)
            if say.finite(solved) and say.finite(pointwise):
                text += (" So the seed's claim that the approximation is not sensitive to disorder "
                         + ("holds" if pointwise > CONVERGING else "does not hold") + " pointwise, and "
                         + ("holds" if solved > CONVERGING else "does not hold") + " for the solved problem.")
        out.append(Conclusion(text, _disorder_figure(lap, "laplacian"),
                              tuple(f"order_{op}_disordered" for op in OPERATORS)))
    growing = {r["quantity"].removeprefix("order_").removesuffix("_growing"): r["value"] for r in rows
               if r["quantity"].endswith("_growing")}
    if growing:
        parts = [f"the {NAMES[op]} {say.num(growing.get(op, math.nan), '.2f')}" for op in OPERATORS]
        pointwise = [growing.get(op, math.nan) for op in ("laplacian", "biharmonic")]
        verdict = ("converge" if all(say.finite(o) and o > CONVERGING for o in pointwise) else "do not both converge")
        out.append(Conclusion("With the support radius growing as N^(1/2) the disordered SPH fit orders are "
                              + say.prose(parts) + f": the pointwise operators that diverge at a fixed support "
                              f"ratio {verdict} when the support outgrows the spacing.", GROWING_FIGURE,
                              tuple(f"order_{op}_growing" for op in OPERATORS)))
    leaks = [r for r in rows if r["quantity"] == "mass_leak" and r.get("method") == "sph"
             and say.finite(r["value"])]
    for lap in sorted({r["sph.laplacian"] for r in leaks} - {"brookshaw"}):
        mine = [r for r in leaks if r["sph.laplacian"] == lap]
        disordered = [r["value"] for r in mine if r.get("sph.disorder", 0) > 0]
        if disordered:
            out.append(Conclusion(
                f"{_sph_name(lap)} does not conserve mass by itself: its V L has column sums that are not "
                f"round-off, a leak |sum V (L v)| / sum V |L v| of {min(disordered):.2g} to "
                f"{max(disordered):.2g} on random fields under disorder, where Brookshaw's is round-off. "
                "Consistency and conservation are not had together here; the engine removes the V-weighted "
                "mean of L v (its Lmu is the projected operator), so runs conserve mass by that projection.",
                "", ("mass_leak",)))
    return out


def _laplacian(run) -> str | None:
    """The SPH Laplacian of a run (``sph.laplacian``), None for the grid methods."""
    return run.scene["sph"]["laplacian"] if run.method == "sph" else None


def _sph_name(laplacian: str) -> str:
    return "sph" if laplacian == "brookshaw" else f"sph {laplacian}"


def _resolution_runs(results) -> dict:
    out = {}
    for r in results.select(group="n") + results.select(group="grid"):
        name = r.method if r.labels["group"] == "grid" else f"{_sph_name(_laplacian(r))} regular"
        out.setdefault(name, []).append(r)
    return out


def _disorder_section(results, norm, tol, factor, rows) -> Section:
    runs = results.select(group="disorder") + results.select(group="disorder-gmls") + results.select(group="n")
    laplacians = sorted({_laplacian(r) for r in runs}, key=lambda op: (op != "brookshaw", op))
    figs, table = [], []
    for lap in laplacians:
        mine = [r for r in runs if _laplacian(r) == lap]
        levels = sorted({r.scene["sph"]["disorder"] for r in mine})
        for op in OPERATORS:
            ser, data = [], []
            for d in levels:
                at = [r for r in mine if r.scene["sph"]["disorder"] == d]
                ns = sorted({_n(r) for r in at})
                mean, lo, hi, floor, per_n = _over_seeds(at, ns, op, norm, factor)
                data += [dict(laplacian=lap, disorder=d, **x) for x in per_n]
                ser.append({"label": f"disorder {d:g}", "x": ns, "y": mean, "band": (lo, hi)})
                spacing = [at[0].scene["domain"]["size"][0] / n for n in ns] if at else []
                o = orders(spacing, mean, tol, floor)
                table.append({"laplacian": lap, "operator": op, "disorder": d, "fit order": o["fit"],
                              "pairwise": ", ".join(f"{p:.2f}" for p in o["pairwise"]),
                              "asymptotic": o["asymptotic"]})
                pending = bool(at) and all(r.pending for r in at)
                note = _note(o, at, factor)
                rows.append(row(f"order_{op}_disordered", o["fit"], None, note=note, pending=pending, method="sph",
                                **{"sph.disorder": d, "sph.laplacian": lap}))
            figs.append(Figure(_disorder_figure(lap, op), figures.line_plot(
                ser, xlabel="particles per side N", ylabel=f"relative {norm} error", logx=True, logy=True,
                lines=slopes(ser, (2, 4))), pd.DataFrame(data), "Mean over seeds, band: 95 % interval of the mean (Student t)."))
    return Section("Against particle disorder", "Each particle displaced uniformly by up to +-d L0 per axis, "
                   "several seeds per level, for each SPH Laplacian (sph.laplacian): Brookshaw's (the seed's eq. 10) "
                   "and the GMLS operators exact for polynomials of degree 2 and 4. The seed's eq. (17) predicts "
                   "an error that stops decreasing. The pointwise errors of the Laplacian and the nested biharmonic "
                   "beside the error of a solved problem, the resolvent (I + tau lap^2) x = (1 + tau k^4) u.",
                   figures=tuple(figs), tables=(Table("Observed orders by disorder", pd.DataFrame(table)),))


def _growing_section(results, norm, tol, factor, rows) -> Section | None:
    """SPH with the support radius H/L0 growing as N^(1/2) (groups ``support-growing*``): then the
    smoothing error (H^2) and the discretisation error under disorder (L0^2 / H^4 for the nested
    biharmonic, Quinlan, Basa and Lastiwka 2006) both fall, so the pointwise operators converge."""
    runs = [r for r in results.runs if str(r.labels.get("group", "")).startswith(GROWING)]
    if not runs:
        return None
    ns = sorted({_n(r) for r in runs})
    ser, data, table = [], [], []
    for op in OPERATORS:
        mean, lo, hi, floor, per_n = _over_seeds(runs, ns, op, norm, factor)
        first = {n: next(r for r in runs if _n(r) == n).scene["sph"] for n in ns}
        data += [dict(operator=op, **{"support radius": first[x["N"]]["support_radius"],
                                      "disorder": first[x["N"]]["disorder"]}, **x) for x in per_n]
        ser.append({"label": op, "x": ns, "y": mean, "band": (lo, hi)})
        o = orders([runs[0].scene["domain"]["size"][0] / n for n in ns], mean, tol, floor)
        table.append({"operator": op, "fit order": o["fit"], "pairwise": ", ".join(f"{p:.2f}" for p in o["pairwise"]),
                      "asymptotic": o["asymptotic"]})
        rows.append(row(f"order_{op}_growing", o["fit"], None, note=_note(o, runs, factor),
                        pending=all(r.pending for r in runs), method="sph"))
    d = runs[0].scene["sph"]["disorder"]
    return Section("Against N with the support growing as N^(1/2)",
                   f"SPH (Brookshaw) at disorder {d:g}, the support radius in units of the spacing growing as "
                   "N^(1/2) from the seed's 3.1 L0 at the coarsest N, several seeds per N: the smoothing / "
                   "discretisation split of Quinlan, Basa and Lastiwka (2006), under which a standard SPH second "
                   "derivative converges on disordered particles.",
                   figures=(Figure(GROWING_FIGURE, figures.line_plot(
                       ser, xlabel="particles per side N", ylabel=f"relative {norm} error", logx=True, logy=True,
                       lines=slopes(ser, (2, 4))), pd.DataFrame(data),
                       "Mean over seeds, band: 95 % interval of the mean (Student t)."),),
                   tables=(Table("Observed orders, support growing as N^(1/2)", pd.DataFrame(table)),))


GROWING_FIGURE = "SPH error against N, support growing as N^(1/2)"


def _disorder_figure(laplacian: str, op: str) -> str:
    return f"{_sph_name(laplacian)} {op} error against N, by disorder"


def _over_seeds(runs, ns, op: str, norm: str, factor: float):
    """Per N: the mean error over the runs (seeds) at that N, its 95 % interval (lo, hi), the round-off
    floor of the fit, and a table row each."""
    mean, lo, hi, floor, table = [], [], [], [], []
    for n in ns:
        at = [r for r in runs if _n(r) == n]
        es = np.array([_err(r, op, norm) for r in at])
        es = es[np.isfinite(es)]
        m, half = _mean_ci(es)
        mean.append(m)
        lo.append(m - half)
        hi.append(m + half)
        floor.append(factor * max((_roundoff(r, op) for r in at), default=0.0))
        table.append({"N": n, "seeds": len(es), "mean error": m, "ci95 half-width": half})
    return mean, lo, hi, floor, table


def _mean_ci(values: np.ndarray) -> tuple[float, float]:
    """The mean and its 95 % half-width (0 for one value: a single seed has no spread to show)."""
    iv = ensemble.interval(values)
    return iv["mean"], (0.0 if iv["n"] == 1 else iv["half"])
