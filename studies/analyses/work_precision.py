"""Work against precision: the error in Omega(t) and in the field against a converged reference,
against CPU time, for method x resolution x time-step ladder (and scheme against scheme).

Cost is the CPU time of the run's process (``cpu_time_s``, set-up included): on a shared machine,
and with several runs side by side, wall time measures the neighbours too.

The spec pairs ladder groups with a reference group (``pairs``); a ladder run is compared
with the reference run of its own method if the reference group has one, else with the
reference group's first run. Every run of a pair must share the sample grid and output times
(the spec sets ``output.sample_spacing`` and ``time.outputs``), so fields are compared point
for point.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import figures
from .. import time_error
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import aligned, coords, distance_time_error, field_error, label, row, status_notes


def _pairs(v):
    ok = all(isinstance(p, dict) and set(p) == {"title", "ladder", "reference"} and isinstance(p["title"], str)
             and isinstance(p["reference"], str) and isinstance(p["ladder"], list)
             and all(isinstance(g, str) for g in p["ladder"]) for p in v)
    return None if ok else "a list of tables {title = '...', ladder = ['group', ...], reference = 'group'}"


OPTIONS = {
    "pairs": Key(list, [], "[{title, ladder = [groups], reference = group}, ...]", _pairs),
    "t_from": Key((int, float), 0.0, "errors are measured at outputs from this time on", in_range(0, None)),
    "time_error": time_error.OPTION,
}
LADDER_KEYS = ("time.tolerance", "time.dt", "fd.pypde_tolerance")
RESOLUTION_KEYS = ("domain.spacing",)  # a competitor's own ladder too: the conclusion picks its best point
# a relative field error of 1 is as far from the reference as the field's own spread: such a run has not
# followed the dynamics at all, so being the cheapest of those says nothing about accuracy
USEFUL = 1.0


def omega_error(run, ref, t_from: float) -> float:
    t, a, b = aligned(run, ref, "omega_contour", (t_from, math.inf))
    ok = b > 0
    return float(np.max(np.abs(a[ok] - b[ok]) / b[ok])) if ok.any() else math.nan


def _line(run) -> str:
    """A run's line in the figures: everything but the ladder coordinate."""
    return label(run, omit=LADDER_KEYS, group=True)


def build(study, results) -> Page:
    opts = study.options
    sections, rows, said = [], [], []
    for pair in opts["pairs"]:
        ladder = [r for g in pair["ladder"] for r in results.select(group=g)]
        if ladder:
            refs = results.select(group=pair["reference"])
            errors, dominated = {}, set()
            sections.append(_pair_section(results, ladder, refs, pair["title"], pair["reference"], opts["t_from"],
                                          rows, errors, dominated))
            said += cheapest(ladder, refs, pair["title"], errors, group=len(pair["ladder"]) > 1, dominated=dominated)
            said += time_dominated(ladder, rows, pair["title"])
    if not said:
        said.append(Conclusion(f"Error against cost: {say.NOT_MEASURED} (no ladder group of this study has runs)."))
    return Page(tuple(sections), quantities(rows), tuple(said))


def time_dominated(ladder, rows, title: str) -> list[Conclusion]:
    """The ladder runs whose field error the time error dominates, named apart: their error is the time
    scheme's, so the figure's ranking of them says nothing about their method; [] when there are none."""
    hit = []
    for r in ladder:
        want = coords(r)
        q = next((q for q in rows if q["quantity"] == "field_error"
                  and all(q.get(k) == v for k, v in want.items())), {})
        if q.get("time_verdict") == time_error.DOMINATED:
            hit.append((r, q))
    if not hit:
        return []
    return [Conclusion(f"{title}: {len(hit)} of {len(ladder)} runs are {time_error.DOMINATED} (the time error of "
                       "their field error not below a third of it), so their error is the time scheme's, not "
                       "their method's: " + "; ".join(f"{label(r, group=True)} error {q['value']:.2g}, time error "
                                                      f"{q['time_error']:.2g}" for r, q in hit) + ".",
                       f"{title}: field error against CPU time", ("field_error",))]


def _reference(run, refs):
    """The reference run a ladder run is compared with: its own method's, else the group's first."""
    return next((x for x in refs if x.method == run.method), refs[0] if refs else None)


def cheapest(ladder, refs, title: str, errors: dict, group: bool = False, dominated=frozenset()) -> list[Conclusion]:
    """Which competitor reaches a common field error at the least CPU time, one sentence per reference run.

    A competitor is a line of the figure with its spacings merged (a method, or a scheme); the target is
    the smallest field error every competitor reaches, so each has a run that meets it and the costs
    compare like with like. Errors against different reference runs are never compared. ``errors``: the
    field error of each ladder run, by task key; ``group``: name each competitor's group too; ``dominated``:
    the task keys of the runs whose field error is time-dominated, marked so where the sentence names them.
    """
    def tag(r) -> str:
        return f" ({time_error.DOMINATED})" if r.task.key in dominated else ""

    out = []
    by_ref = {}
    for r in ladder:
        ref = _reference(r, refs)
        by_ref.setdefault(ref.task.key if ref else None, (ref, []))[1].append(r)
    for ref, mine in by_ref.values():
        points = {}
        for r in mine:
            cost = _cost(r)
            points.setdefault(label(r, omit=LADDER_KEYS + RESOLUTION_KEYS, group=group), []).append(
                (errors[r.task.key], cost, r))
        have = {k: [p for p in v if say.finite(p[0]) and say.finite(p[1])] for k, v in points.items()}
        missing = [k for k, v in have.items() if not v]
        have = {k: v for k, v in have.items() if v}
        against = f"against {label(ref)}" if ref is not None else "without a reference run"
        figure = f"{title}: field error against CPU time"
        # rated on the index only where methods compete: a ladder of one method's schemes answers another question
        scene = say.scene_of(mine) if len({r.method for r in mine}) > 1 else ""
        if not have:
            out.append(Conclusion(f"{title}: field error {against}: {say.NOT_MEASURED} for every run.", figure,
                                  ("field_error",), scene=scene))
            continue
        target = max(min(p[0] for p in v) for v in have.values())
        best = {k: min((p for p in v if p[0] <= target), key=lambda p: p[1]) for k, v in have.items()}
        ranked = sorted(best.items(), key=lambda kv: kv[1][1])
        front = _front([(k, *p) for k, v in have.items() for p in v if p[0] < USEFUL])
        text = f"{title}, field error {against}: "
        if front:
            segments = [p for i, p in enumerate(front) if i == 0 or p[0] != front[i - 1][0]]
            text += ("most accurate for the cost " + ", then ".join(f"{k} from {w:.3g} s" for k, _, w, _ in segments)
                     + " (the runs no other run beats on both CPU time and error: "
                     + "; ".join(f"{k} {w:.3g} s, {_where(r)}, error {e:.2g}{tag(r)}" for k, e, w, r in front) + ").")
        else:
            text += f"no run comes within an error of {USEFUL:g}."
        if len(ranked) > 1:
            (first, (_, w0, _)), (second, (_, w1, _)) = ranked[0], ranked[1]
            text += (f" To reach {target:.2g}, the smallest error every line reaches, {first} is the cheapest, "
                     f"{w1 / w0:.2g} times cheaper than {second}; the cheapest run of each there: "
                     + "; ".join(f"{k} {w:.3g} s ({_where(r)}){tag(r)}" for k, (e, w, r) in ranked) + ".")
            w_at = _cost_at(have[first], target)
            if say.finite(w_at) and w_at < w0:
                text += (f" Interpolated between its runs (log-log) to exactly that error, {first} needs "
                         f"{w_at:.3g} s, {w1 / w_at:.2g} times less than {second}.")
        if missing:
            text += " Not measured for " + say.prose(missing) + "."
        out.append(Conclusion(text, figure, ("field_error",), scene=scene))
    return out


def _cost(run) -> float:
    return run.summary.get("cpu_time_s", math.nan) if run.has_data else math.nan


def _cost_at(points, target: float) -> float:
    """The cost at exactly the error ``target``, interpolated in log-log between the two runs of a line
    that bracket it (of its runs no other of them beats on both); NaN when none do."""
    front = [(e, w) for _, e, w, _ in _front([(None, *p) for p in points])]
    for (e_hi, w_lo), (e_lo, w_hi) in zip(front, front[1:]):
        if e_lo <= target <= e_hi and e_lo > 0 and e_hi > e_lo:
            f = math.log(e_hi / target) / math.log(e_hi / e_lo)
            return w_lo * (w_hi / w_lo) ** f
    return math.nan


def _front(points):
    """The (line, error, cost, run) no other point beats on both CPU time and error, cheapest first."""
    out, best = [], math.inf
    for p in sorted(points, key=lambda p: (p[2], p[1])):
        if p[1] < best:
            out.append(p)
            best = p[1]
    return out


def _where(run) -> str:
    """The ladder and resolution coordinates of a run, e.g. 'spacing=1.0 tolerance=0.001'."""
    keep = LADDER_KEYS + RESOLUTION_KEYS
    return " ".join(f"{k.split('.')[-1]}={v}" for k, v in run.labels.items() if k in keep) or "its only run"


def _pair_section(results, ladder, refs, title_, ref_name, t_from, rows, errors, dominated) -> Section:
    table, lines = [], {}
    for r in ladder:
        ref = _reference(r, refs)
        if ref is None or not ref.has_data:
            why = "no reference group" if ref is None else f"reference {label(ref)}: {ref.status_text()}"
            fe = oe = math.nan
            pending = ref is not None and ref.pending
        else:
            fe, oe, why, pending = field_error(r, ref, t_from), omega_error(r, ref, t_from), "", False
        # the time error of a distance to the reference: each run's distance to its own tight rerun
        both = [r] + ([ref] if ref is not None else [])
        fe_t = distance_time_error(results, both, fe, lambda a, b: field_error(a, b, t_from))
        oe_t = distance_time_error(results, both, oe, lambda a, b: omega_error(a, b, t_from))
        cost = _cost(r)
        note = why or ("" if r.ok else r.status_text())
        errors[r.task.key] = fe
        if fe_t.get("time_verdict") == time_error.DOMINATED:
            dominated.add(r.task.key)
        rows.append(row("field_error", fe, r, note=note, pending=pending or r.pending, **fe_t))
        rows.append(row("omega_error", oe, r, note=note, pending=pending or r.pending, **oe_t))
        table.append({"run": label(r, group=True), "reference": label(ref) if ref else "—", "cpu_time_s": cost,
                      "steps": r.summary.get("steps"), "field error": fe,
                      "field time error": fe_t.get("time_error", math.nan),
                      "field verdict": fe_t.get("time_verdict", ""), "Omega error": oe,
                      "Omega time error": oe_t.get("time_error", math.nan),
                      "Omega verdict": oe_t.get("time_verdict", ""), "status": r.status_text()})
        lines.setdefault(_line(r), []).append((cost, fe, oe, fe_t.get("time_error", math.nan),
                                               oe_t.get("time_error", math.nan)))
    figs = []
    timed = any(math.isfinite(p[3]) for pts in lines.values() for p in pts)
    for k, title in ((1, "field error"), (2, "Omega error")):
        ser = []
        for name, pts in lines.items():
            pts = sorted(pts, key=lambda p: (not math.isfinite(p[0]), p[0]))  # a run without a time last
            s = {"label": name, "x": [p[0] for p in pts], "y": [p[k] for p in pts]}
            if timed:
                s["yerr"] = [p[k + 2] for p in pts]
            ser.append(s)
        figs.append(Figure(f"{title_}: {title} against CPU time", figures.line_plot(
            ser, xlabel="CPU time (s)", ylabel=f"relative {title}", logx=True, logy=True,
            notes=status_notes(ladder)), pd.DataFrame(table),
            "Error bars: the time error of each point (its runs against their tight reruns)." if timed else ""))
    refs_text = ", ".join(f"{label(x)} ({x.status_text()})" for x in refs) or "none"
    text = (f"Every run against the reference group '{ref_name}': {refs_text}. Field error: "
            f"the largest relative L2 distance of the sampled field over the outputs from t = {t_from:g}; "
            f"Omega error: the largest relative difference of the contour length over the same outputs.")
    if timed:
        text += (" Time error (docs/studies.md#time-error): the same distance between each run and its tight rerun, "
                 "the reference's added where it has one; a point whose time error is not below a third of its "
                 f"error is {time_error.DOMINATED}: its error is the time scheme's, not the method's.")
    return Section(title_, text, figures=tuple(figs),
                   tables=(Table("Runs", pd.DataFrame(table)),))
