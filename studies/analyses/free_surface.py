"""Free surfaces (seed §3.2, Fig. 3, eqs. 29-30): snapshots, and which equilibrium shape each
method reaches across the initial composition c0, against the seed's prediction of layers for
1/(4 pi) < c0 < 1 - 1/(4 pi); and over a seed ensemble at one c0, the fraction of seeds whose final
shape is layers, with its Clopper-Pearson interval."""

from __future__ import annotations

import math

import pandas as pd
from scipy import stats

from sphch import metrics
from sphch import scene as scenes
from sphch.thermo import FreeEnergy
from sphch.validation import Key

from .. import conclusions as say
from .. import ensemble as ens
from .. import figures
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import HEALTH, health_rows, health_table, label, row

OPTIONS = {
    "snapshots": Key(list, [0, 15, 50, 150, 500], "snapshot times of the 'snapshots' group (the end is added)",
                     None),
    "thresholds": Key(list, [1 / (4 * math.pi), 1 - 1 / (4 * math.pi)],
                      "c0 between which the seed's eq. (30) predicts layers", None),
    "reference": Key(str, "fd", "the method whose shapes the others are compared with", None),
}
SHAPES = ("layers", "disc", "other", "uniform")
QUANTITIES = ("matches_prediction", "layers_at_0.4", "shape_disagreements", "layers_fraction",
              "layers_fraction_low", "layers_fraction_high", "layers_fraction_apart", *HEALTH)


def predicted(c0: float, thresholds) -> str:
    return "layers" if thresholds[0] < c0 < thresholds[1] else "disc"


def final_shape(run) -> str | None:
    if not run.has_data or "c" not in run.arrays or len(run.arrays["c"]) == 0:
        return None
    sc = run.scene
    return metrics.interface_shape(run.arrays["c"][-1], sc["output"]["sample_spacing"], _periodic(sc))


def _periodic(sc: dict) -> tuple[bool, bool]:
    return sc["domain"]["boundary"]["left"] == "periodic", sc["domain"]["boundary"]["bottom"] == "periodic"


def _spinodal(sweep) -> tuple[float, float]:
    """The spinodal of the sweep's free energy (a c0 sweep varies c0 alone, so one run's scene speaks for all)."""
    return FreeEnergy.from_scene(scenes.validate(sweep[0].scene, "<study>")).spinodal


def unfinished(run) -> str:
    """Why the run's final field is no equilibrium of eqs. (29)-(30), or "" if it may be one.

    Several separate interfaces that do not all span the box are several domains still coarsening:
    merging two (or ripening one into the other) shortens the interface, so such a field is never
    the minimum eq. (30) compares; the energy of the last output interval shows it still falling.
    """
    if final_shape(run) != "other":
        return ""
    sc = run.scene
    n = len(metrics.contours(run.arrays["c"][-1], sc["output"]["sample_spacing"], _periodic(sc)))
    t, energy = run.summary.get("times", []), run.summary.get("energy", [])
    text = f"{n} interfaces"
    if len(t) >= 2 and len(energy) >= 2:
        text += f", F {energy[-2]:.4g} at t = {t[-2]:g} -> {energy[-1]:.4g} at {t[-1]:g}"
    return text


def build(study, results) -> Page:
    opts = study.options
    rows, sections = [], []
    snaps = results.select(group="snapshots")
    if snaps:
        png, data = figures.snapshot_grid([(label(r), r) for r in snaps], [*opts["snapshots"], math.inf])
        sections.append(Section("Snapshots (Fig. 3)", "c0 = 0.4 with free surfaces on every side, every method "
                                "from the same initial field; dark is c = 1.",
                                figures=(Figure("Snapshots", png, pd.DataFrame(data)),)))
    sweep = [r for r in results.runs if "initial.c0" in r.labels]
    if sweep:
        sections.append(_shape_section(sweep, opts, rows))
    seeded = [r for r in results.runs if "initial.seed" in r.labels and "initial.c0" not in r.labels]
    conclusions = []
    if seeded:
        section, conclusion = _seed_section(seeded, opts, rows)
        sections.append(section)
        conclusions.append(conclusion)
    every = snaps + sweep + seeded
    rows += health_rows(every)
    sections.append(Section("Conservation and cost", "", tables=(Table("Per run", health_table(every)),)))
    return Page(tuple(sections), quantities(rows), tuple(_conclusions(sweep, every, opts) + conclusions))


def _conclusions(sweep, every, opts) -> list[Conclusion]:
    thr, ref = opts["thresholds"], opts["reference"]
    out = []
    methods = list(dict.fromkeys(r.method for r in sweep))
    shapes = {(r.method, r.labels["initial.c0"]): final_shape(r) for r in sweep}
    late = {(r.method, r.labels["initial.c0"]): unfinished(r) for r in sweep}
    if sweep:
        parts = []
        for m in methods:
            mine = [(c0, s) for (mm, c0), s in sorted(shapes.items()) if mm == m]
            got = [(c0, s) for c0, s in mine if s is not None and not late[(m, c0)]]
            hits = sum(s == predicted(c0, thr) for c0, s in got)
            miss = [f"{c0:g}: {s}" for c0, s in got if s != predicted(c0, thr)]
            part = f"{m} at {hits} of {len(got)} finished c0" + (f" (off: {', '.join(miss)})" if miss else "")
            if sum(s is None for _, s in mine):
                part += f", {sum(s is None for _, s in mine)} c0 {say.NOT_MEASURED}"
            parts.append(part)
        lo, hi = _spinodal(sweep)
        text = (f"The final shape matches eq. (30)'s prediction (layers for {thr[0]:.4f} < c0 < {thr[1]:.4f}, "
                "else a disc) for " + "; ".join(parts) + ".")
        if "uniform" in shapes.values():
            text += (f" Uniform: no decomposition, as for any c0 outside the spinodal {lo:.4f} < c0 < {hi:.4f}, "
                     "where the initial fluctuation decays.")
        out.append(Conclusion(text, "Final fields across c0", ("matches_prediction", "layers_at_0.4")))
        if any(late.values()):
            t_end = max(r.scene["time"]["t_end"] for r in sweep)
            out.append(Conclusion(
                f"Not finished by t = {t_end:g}, so not compared with eq. (30): "
                + "; ".join(f"{m} at c0 = {c0:g} ({why})" for (m, c0), why in late.items() if why)
                + ". Several interfaces that do not all span the box are several domains still coarsening "
                "(the energy still falls), not an equilibrium: these runs need a longer t_end.",
                "Final fields across c0", ("matches_prediction",)))
        parts = []
        for m in methods:
            if m == ref:
                continue
            both = [c0 for (mm, c0), s in shapes.items() if mm == m and s is not None
                    and shapes.get((ref, c0)) is not None]
            differ = [c0 for c0 in both if shapes[(m, c0)] != shapes[(ref, c0)]]
            runs = [r for r in sweep if r.method == m]
            if both:
                parts.append(f"{m} differs at {len(differ)} of {len(both)} c0"
                             + (f" ({', '.join(f'{c:g}' for c in sorted(differ))})" if differ else "")
                             + f", at {say.cost(runs)}")
            else:
                parts.append(f"{m}: {say.NOT_MEASURED}")
        ref_cost = say.cost([r for r in sweep if r.method == ref])
        if parts:
            out.append(Conclusion(f"Against {ref}'s shapes ({ref_cost} for its sweep): " + "; ".join(parts) + ".",
                                  "Final fields across c0", ("shape_disagreements",), scene=say.scene_of(sweep)))
    else:
        out.append(Conclusion(f"Shape against c0: {say.NOT_MEASURED} (no c0 sweep in this study)."))
    out.append(Conclusion(say.outcome(every, label) + " " + say.health(every, label),
                          "Snapshots", ("mass_drift", "energy_increases")))
    return out


def _shape_section(sweep, opts, rows) -> Section:
    thr = opts["thresholds"]
    methods = list(dict.fromkeys(r.method for r in sweep))
    c0s = sorted({r.labels["initial.c0"] for r in sweep})
    table, shape_of = [], {}
    for r in sweep:
        c0 = r.labels["initial.c0"]
        shape = final_shape(r)
        shape_of[(r.method, c0)] = shape
        expect = predicted(c0, thr)
        late = unfinished(r)
        table.append({"method": r.method, "c0": c0, "predicted (eq. 30)": expect,
                      "final shape": shape or r.status_text(), "t_end": r.scene["time"]["t_end"],
                      "not finished": late})
        rows.append(row("matches_prediction", math.nan if shape is None or late else float(shape == expect), r,
                        note=f"not finished: {late}" if late else ""))
        if abs(c0 - 0.4) < 1e-12:
            rows.append(row("layers_at_0.4", math.nan if shape is None else float(shape == "layers"), r))
    ref = opts["reference"]
    for m in methods:
        if m == ref:
            continue
        both = [(shape_of.get((m, c)), shape_of.get((ref, c))) for c in c0s]
        compared = [(a, b) for a, b in both if a is not None and b is not None]
        value = float(sum(a != b for a, b in compared)) if compared else math.nan
        note = "" if compared else f"no c0 where both {m} and {ref} have a final field"
        pending = not compared and any(r.pending for r in sweep if r.method in (m, ref))
        rows.append(row("shape_disagreements", value, None, note=note, pending=pending, method=m, against=ref))
    finals = sorted(sweep, key=lambda r: (methods.index(r.method), r.labels["initial.c0"]))
    png, data = _final_grid(finals, methods, c0s, "initial.c0")
    lo, hi = _spinodal(sweep)
    text = ("The final field of every run of the c0 sweep, its shape by the c = 1/2 contour (layers: every "
            "contour joins opposite sides; disc: one contour that does not; uniform: no contour; other: several "
            "contours not all spanning, i.e. several domains still coarsening, so the run has not finished), and "
            f"the seed's prediction: layers for {thr[0]:.4f} < c0 < {thr[1]:.4f}. Outside the spinodal "
            f"({lo:.4f} < c0 < {hi:.4f} for this free energy) a small fluctuation does not decompose at all, "
            "so those runs stay uniform: the seed's criterion compares equilibria, not whether one is reached.")
    return Section("Equilibrium shape against c0 (eqs. 29-30)", text,
                   figures=(Figure("Final fields across c0", png, pd.DataFrame(data)),),
                   tables=(Table("Shape per method and c0", pd.DataFrame(table)),))


def _final_grid(runs, methods, values, key):
    """One row per method, one column per value of the sweep key (c0, or the seed); a cell without a run
    says so."""
    fig, axes = figures.plt.subplots(len(methods), len(values), figsize=(1.5 * len(values), 1.6 * len(methods)),
                                     squeeze=False)
    data, filled = [], set()
    name = key.split(".")[-1]
    for r in runs:
        i, j = methods.index(r.method), values.index(r.labels[key])
        shape = final_shape(r)
        figures.final_field(axes[i, j], r, shape)
        filled.add((i, j))
        data.append({"method": r.method, name: r.labels[key], "shape": shape or r.status_text()})
    figures.label_grid(axes, methods, [f"{name} = {v:g}" for v in values], filled, row_size=8)
    fig.tight_layout()
    return figures.png(fig), data


def _seed_section(runs, opts, rows) -> tuple[Section, Conclusion]:
    """Per method, the fraction of the seeds whose final shape is layers, among the finished runs, with
    its exact (Clopper-Pearson) interval; and how far each method's interval is from the reference's."""
    ref = opts["reference"]
    methods = list(dict.fromkeys(r.method for r in runs))
    seeds = sorted({r.labels["initial.seed"] for r in runs})
    c0s = sorted({r.scene["initial"]["c0"] for r in runs})
    table, got = [], {}
    for m in methods:
        mine = [r for r in runs if r.method == m]
        shapes = [final_shape(r) for r in mine]
        done = [s for r, s in zip(mine, shapes) if s is not None and not unfinished(r)]
        k, n = sum(s == "layers" for s in done), len(done)
        lo, hi = (stats.binomtest(k, n).proportion_ci(ens.CONFIDENCE, method="exact") if n else (math.nan, math.nan))
        got[m] = (k, n, float(lo), float(hi))
        note = f"{len(mine) - n} of {len(mine)} seeds not finished or without data" if n < len(mine) else ""
        labels = {"method": m, "group": mine[0].labels["group"]}
        rows.append(row("layers_fraction", k / n if n else math.nan, note=note, seeds=n, **labels))
        rows.append(row("layers_fraction_low", lo, note=note, seeds=n, **labels))
        rows.append(row("layers_fraction_high", hi, note=note, seeds=n, **labels))
        table.append({"method": m, "seeds finished": n, "of": len(mine), "layers": k,
                      "disc": sum(s == "disc" for s in done), "fraction layers": k / n if n else math.nan,
                      "low": lo, "high": hi})
    if ref in got:
        for m, (_, _, lo, hi) in got.items():
            if m != ref:
                apart = max(lo, got[ref][2]) - min(hi, got[ref][3])
                rows.append(row("layers_fraction_apart", apart, method=m, against=ref))
    finals = sorted(runs, key=lambda r: (methods.index(r.method), r.labels["initial.seed"]))
    png, data = _final_grid(finals, methods, seeds, "initial.seed")
    c0 = ", ".join(f"{c:g}" for c in c0s)
    text = (f"c0 = {c0} from {len(seeds)} initial fields (the noise's seed), every method: the final field of each "
            f"and, per method, the fraction of the finished runs that end in layers with its exact 95 % "
            f"(Clopper-Pearson) interval. Which shape a box reaches depends on its initial field; eq. (30) says "
            f"which is the lower-energy equilibrium, not which one a given start coarsens into. "
            f"layers_fraction_apart is the gap between a method's interval and {ref}'s (at most 0 where they "
            f"overlap).")
    parts = [f"{m} {k} of {n} ({lo:.2f}-{hi:.2f})" for m, (k, n, lo, hi) in got.items()]
    conclusion = Conclusion(f"Layers at c0 = {c0} over {len(seeds)} seeds (95 % interval of the fraction): "
                            + "; ".join(parts) + ".", "Final fields across seeds", ("layers_fraction",))
    return Section("Equilibrium shape over seeds", text,
                   figures=(Figure("Final fields across seeds", png, pd.DataFrame(data)),),
                   tables=(Table("Layers per method", pd.DataFrame(table)),)), conclusion
