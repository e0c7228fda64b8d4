"""Droplets on a wall (seed §3.2, Fig. 4): the contact angle measured from the equilibrium c = 1/2
contour (``sphch.wetting.contact_angle``) against the prescribed one, per wall law and method."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sphch import wetting
from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import figures
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import HEALTH, health_rows, health_table, label, row

OPTIONS = {
    "side": Key(str, "bottom", "the wall the droplet sits on", None),
    "exclude": Key((int, float), wetting.DEFAULT_EXCLUDE, "contour points nearer the wall than this are not "
                   "fitted (sphch.wetting)", in_range(0, None)),
}
QUANTITIES = ("abs_angle_error", *HEALTH)


def measure(run, side: str, exclude: float) -> tuple[float, str]:
    """Mean measured angle over the droplet's contact points, or NaN and why there is none."""
    if not run.has_data or "c" not in run.arrays or len(run.arrays["c"]) == 0:
        return math.nan, run.status_text()
    sc = run.scene
    per = (sc["domain"]["boundary"]["left"] == "periodic", sc["domain"]["boundary"]["bottom"] == "periodic")
    try:
        angles = wetting.contact_angle(run.arrays["c"][-1], sc["output"]["sample_spacing"], per, side,
                                       exclude=exclude)
    except ValueError as exc:
        return math.nan, f"not measurable: {exc}"
    if not angles:
        return math.nan, "no contact line on the wall (the droplet spread into a film or left the wall)"
    return float(np.mean(angles)), ""


def build(study, results) -> Page:
    opts = study.options
    runs = results.runs
    rows, table = [], []
    for r in runs:
        alpha, law = r.scene["wall"]["contact_angle"], r.scene["wall"]["law"]
        got, why = measure(r, opts["side"], opts["exclude"])
        table.append({"method": r.method, "law": law, "prescribed": alpha, "measured": got,
                      "error": got - alpha, "note": why or r.status_text()})
        interior = 0 < alpha < 180
        if interior:
            rows.append(row("abs_angle_error", abs(got - alpha), r, note=why, law=law))
        elif not r.has_data:
            rows.append(row("abs_angle_error", math.nan, r, law=law))
    df = pd.DataFrame(table)
    methods = list(dict.fromkeys(r.method for r in runs))
    laws = list(dict.fromkeys(r.scene["wall"]["law"] for r in runs))
    alphas = sorted({r.scene["wall"]["contact_angle"] for r in runs})
    series = []
    for m in methods:
        for law in laws:
            sub = df[(df.method == m) & (df.law == law)].sort_values("prescribed")
            series.append({"label": f"{m}, {law} law", "x": sub.prescribed, "y": sub.measured})
    plot = figures.line_plot(series, xlabel="prescribed angle (deg)", ylabel="measured angle (deg)",
                             lines=[{"label": "measured = prescribed", "x": [0, 180], "y": [0, 180], "style": "k:"}],
                             notes=[f"{t.method}, {t.law}, {t.prescribed:g}: {t.note}"
                                    for t in df.itertuples() if t.note and t.note != "ok"])
    png, data = _droplets(runs, alphas)
    text = ("A square of c = 0.99 in c = 0.01 resting on the bottom wall relaxes to a droplet. The angle is "
            "measured through the c = 1 phase by fitting a circle to the c = 1/2 contour away from the wall's "
            "diffuse layer (sphch.wetting). The cubic law gives Young's angle exactly when its sigma is the "
            "model's own interface tension; the paper law (seed eq. 25, gamma = 0.5) is phenomenological. "
            "At 0 and 180 degrees there is no contact line to measure: the droplet wets the wall as a film, "
            "or leaves it.")
    rows += health_rows(runs)
    return Page((
        Section("Measured against prescribed angle", text,
                figures=(Figure("Measured contact angle", plot, df),
                         Figure("Equilibrium droplets", png, pd.DataFrame(data))),
                tables=(Table("Angles", df),)),
        Section("Conservation and cost", "", tables=(Table("Per run", health_table(runs)),)),
    ), quantities(rows), tuple(_conclusions(runs, df)))


def _conclusions(runs, df) -> list[Conclusion]:
    out = []
    interior = df[(df.prescribed > 0) & (df.prescribed < 180)]
    for law in dict.fromkeys(df.law):
        sub = interior[interior.law == law]
        if sub.empty:
            continue
        worst, where = {}, {}
        for m, g in sub.groupby("method", sort=False):
            err = g.error.abs()
            worst[m] = float(err.max()) if err.notna().all() else float("nan")
            where[m] = float(g.prescribed[err.idxmax()]) if err.notna().any() else float("nan")
        have, missing = say.ranked(worst)
        angles = sorted(set(sub.prescribed))
        cost = {m: say.cost([r for r in runs if r.method == m and r.scene["wall"]["law"] == law]) for m in worst}
        parts = [f"{m} within {v:.1f} deg (worst at {where[m]:g} deg; {cost[m]})" for m, v in have]
        parts += [f"{m} {say.NOT_MEASURED} at every angle ("
                  + "; ".join(sorted({t for t in sub[sub.method == m].note if t})) + ")" for m in missing]
        if len(have) > 1:
            parts[0] += ", the closest"
        out.append(Conclusion(f"{law.capitalize()} law, {len(angles)} prescribed angles strictly between 0 and "
                              "180 deg: " + "; ".join(parts) + ".", "Measured contact angle",
                              ("abs_angle_error",), scene=say.scene_of(runs), labels=(("law", law),)))
    if not out:
        out.append(Conclusion(f"Contact angle error: {say.NOT_MEASURED} (no prescribed angle strictly between "
                              "0 and 180 deg).", "Measured contact angle", ("abs_angle_error",)))
    ends = df[(df.prescribed <= 0) | (df.prescribed >= 180)]
    if not ends.empty:
        out.append(Conclusion("At " + say.prose(sorted({f"{a:g}" for a in ends.prescribed})) + " deg: "
                              + "; ".join(f"{t.method}, {t.law} law, {t.prescribed:g} deg: "
                                          + (f"measured {t.measured:.1f} deg" if say.finite(t.measured)
                                             else t.note) for t in ends.itertuples()) + ".",
                              "Equilibrium droplets"))
    out.append(Conclusion(say.outcome(runs, label) + " " + say.health(runs, label), "Equilibrium droplets",
                          ("mass_drift", "energy_increases")))
    return out


def _droplets(runs, alphas):
    """One row per (method, law) that ran, one column per angle; a cell without a run says so."""
    keys = list(dict.fromkeys((r.method, r.scene["wall"]["law"]) for r in runs))
    fig, axes = figures.plt.subplots(len(keys), len(alphas), figsize=(1.6 * len(alphas), 1.6 * len(keys)),
                                     squeeze=False)
    data, filled = [], set()
    for r in runs:
        alpha, law = r.scene["wall"]["contact_angle"], r.scene["wall"]["law"]
        i, j = keys.index((r.method, law)), alphas.index(alpha)
        figures.final_field(axes[i, j], r)
        filled.add((i, j))
        data.append({"method": r.method, "law": law, "alpha": alpha, "status": r.status_text()})
    figures.label_grid(axes, [f"{m}\n{law} law" for m, law in keys], [f"alpha = {a:g}" for a in alphas], filled)
    fig.tight_layout()
    return figures.png(fig), data
