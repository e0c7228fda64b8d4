"""Time error: each method at a scheme setting against the same method run time-converged.

Groups are named ``<case>-<setting>``; the group ``<case>-<reference>`` (option ``reference``)
holds the time-converged runs. For every other run of a case, against the reference run of
its method (same spacing, same scene but for the time settings), the page reports:

- the separation time t_sep, the first time max c - min c reaches ``level`` (``common.separation_time``),
  and its relative error ``t_sep_time_error``;
- the free energy F at the case's ``late_times`` and the largest relative error there,
  ``energy_time_error``;
- the path: the largest relative L2 distance of the field c from the reference's over the outputs
  in the case's ``path_window`` (``common.field_error``), ``field_time_error``. t_sep and F are
  integrals that forgive where a domain pinches off; the field does not.

So the difference isolates the time integration: the spatial discretisation is the same in
both runs.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sphch.validation import Key, in_range

from .. import conclusions as say
from .. import figures
from ..page import Conclusion, Figure, Page, Section, Table, quantities
from .common import HEALTH, field_error, health_rows, health_table, label, row, separation_time, series, values_at

OPTIONS = {
    "reference": Key(str, "converged", "the setting (group suffix) of the time-converged runs", None),
    "level": Key((int, float), 0.5, "max c - min c at separation", in_range(0, 1, True, True)),
    "late_times": Key(dict, {}, "per case, the times at which F is compared (output times of its runs)", None),
    "path_window": Key(dict, {}, "per case, [t_from, t_to]: the outputs at which the field is compared", None),
}
QUANTITIES = ("t_sep_time_error", "energy_time_error", "field_time_error", *HEALTH)


def _split(group: str) -> tuple[str, str]:
    case, _, setting = group.rpartition("-")
    return case, setting


def _key(run) -> tuple:
    return run.method, run.scene["domain"]["spacing"]


def build(study, results) -> Page:
    opts = study.options
    ref_name, level = opts["reference"], float(opts["level"])
    cases = list(dict.fromkeys(_split(r.labels["group"])[0] for r in results.runs))
    rows, table, sections, said = [], [], [], []
    for case in cases:
        runs = [r for r in results.runs if _split(r.labels["group"])[0] == case]
        refs = {_key(r): r for r in runs if _split(r.labels["group"])[1] == ref_name}
        late = [float(x) for x in opts["late_times"].get(case, [])]
        window = opts["path_window"].get(case)
        series_F, case_rows = [], []
        for r in runs:
            setting = _split(r.labels["group"])[1]
            ref = refs.get(_key(r))
            ts_ref = separation_time(ref, level) if ref is not None and ref.ok else math.nan
            ts = separation_time(r, level) if r.ok else math.nan
            F_ref = values_at(ref, "energy", late) if ref is not None and ref.ok else np.full(len(late), math.nan)
            F = values_at(r, "energy", late) if r.ok else np.full(len(late), math.nan)
            entry = {"case": case, "setting": setting, "run": label(r), "scheme": r.scene["time"]["scheme"],
                     "tolerance": r.scene["time"]["tolerance"], "t_sep": ts, "steps": r.summary.get("steps"),
                     "Newton": r.summary.get("newton_iterations"), "Krylov": r.summary.get("krylov_iterations"),
                     "wall time (s)": r.summary.get("wall_time_s"), "status": r.status_text()}
            for T, f in zip(late, F):
                entry[f"F({T:g})"] = f
            if setting != ref_name:
                e_ts = abs(ts / ts_ref - 1) if ts_ref > 0 else math.nan
                rel = np.abs(F / F_ref - 1)
                e_F = float(np.max(rel)) if rel.size and np.all(np.isfinite(rel)) else math.nan
                e_c = field_error(r, ref, *window) if window and ref is not None and r.ok and ref.ok else math.nan
                entry.update({"t_sep error": e_ts, "largest F error": e_F, "largest field error": e_c})
                rows.append(row("t_sep_time_error", e_ts, r, case=case, setting=setting))
                rows.append(row("energy_time_error", e_F, r, case=case, setting=setting))
                if window:
                    rows.append(row("field_time_error", e_c, r, case=case, setting=setting))
                case_rows.append((r, setting, e_ts, e_F, e_c))
                t, Fr = series(r, "energy")
                tr, Fref = series(ref, "energy") if ref is not None else (np.array([]), np.array([]))
                common, ia, ib = np.intersect1d(np.round(t, 9), np.round(tr, 9), return_indices=True)
                if common.size:
                    series_F.append({"label": label(r), "x": common,
                                     "y": np.abs(Fr[ia] / Fref[ib] - 1)})
            table.append(entry)
        name = f"{case}: relative F error against the converged run"
        png = figures.line_plot(series_F, xlabel="t", ylabel="|F / F_converged - 1|", logx=True, logy=True,
                                notes=[f"{label(r)}: {r.status_text()}" for r in runs if not r.ok])
        sections.append(Section(f"Case {case}", f"Each run against its method's {ref_name} run.",
                                figures=(Figure(name, png, pd.DataFrame([{k: s[k] for k in ("label",)}
                                                                          for s in series_F])),)))
        said += _conclusions(case, case_rows, name, window)
    rows += health_rows(results.runs)
    sections.append(Section("Every run", "", tables=(Table("Separation time, energies and cost", pd.DataFrame(table)),
                                                     Table("Conservation and cost", health_table(results.runs)))))
    return Page(tuple(sections), quantities(rows), tuple(said))


def _conclusions(case, case_rows, figure, window) -> list[Conclusion]:
    out = []
    for setting in dict.fromkeys(s for _, s, *_ in case_rows):
        mine = [(r, a, b, c) for r, s, a, b, c in case_rows if s == setting]
        done = [(r, a, b, c) for r, a, b, c in mine if say.finite(a) and say.finite(b)]
        if not done:
            out.append(Conclusion(f"{case}, {setting}: {say.NOT_MEASURED}.", figure, ("t_sep_time_error",)))
            continue
        worst_ts = max(done, key=lambda x: x[1])
        worst_F = max(done, key=lambda x: x[2])
        text = (f"{case}, {setting}: the time error of the separation time is at most "
                f"{100 * worst_ts[1]:.2g} % ({label(worst_ts[0])}), of F at the late times at most "
                f"{100 * worst_F[2]:.2g} % ({label(worst_F[0])})")
        fields = [x for x in done if say.finite(x[3])]
        if window and fields:
            worst_c = max(fields, key=lambda x: x[3])
            text += (f", of the field over t in [{window[0]:g}, {window[1]:g}] at most {worst_c[3]:.2g} "
                     f"({label(worst_c[0])}; relative L2)")
        text += f", over {len(done)} methods ({say.cost([r for r, *_ in done])})."
        missing = [label(r) for r, a, b, _ in mine if not (say.finite(a) and say.finite(b))]
        if missing:
            text += " Not measured for " + say.prose(missing) + "."
        shown = ("t_sep_time_error", "energy_time_error") + (("field_time_error",) if window else ())
        out.append(Conclusion(text, figure, shown))
    return out
