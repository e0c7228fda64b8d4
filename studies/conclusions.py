"""Phrases the analyses build their conclusions from: numbers that say "not measured" when
there is none, lists in prose, the cost of runs and the runs that did not end ok.

An analysis states its conclusions as ``page.Conclusion`` sentences computed from the same
numbers its figures and quantity rows hold; nothing here knows about a particular study.
"""

from __future__ import annotations

import math

from .results import Run

NOT_MEASURED = "not measured"


def finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def num(v, spec: str = ".2g", unit: str = "") -> str:
    """``v`` formatted, or "not measured" when it is missing or not finite."""
    return f"{v:{spec}}{unit}" if finite(v) else NOT_MEASURED


def prose(items: list[str], conj: str = "and") -> str:
    items = [str(i) for i in items]
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + f" {conj} " + items[-1]


def scene_of(runs: list[Run]) -> str:
    """The scene the runs share, for a sentence rating accuracy per cost on it ("" if they differ)."""
    names = {r.labels.get("scene", "") for r in runs}
    return names.pop() if len(names) == 1 else ""


def cpu_seconds(runs: list[Run]) -> float:
    """CPU time of the distinct runs (a run two groups share is paid once); NaN if none recorded it."""
    seen, total, any_ = set(), 0.0, False
    for r in runs:
        v = r.summary.get("cpu_time_s")
        if r.task.key in seen or not finite(v):
            continue
        seen.add(r.task.key)
        total += v
        any_ = True
    return total if any_ else math.nan


def cost(runs: list[Run]) -> str:
    return num(cpu_seconds(runs), ".3g", " CPU-s")


def ranked(values: dict[str, float]) -> tuple[list[tuple[str, float]], list[str]]:
    """(name, value) of the finite values, smallest first, and the names without a value."""
    have = sorted(((k, v) for k, v in values.items() if finite(v)), key=lambda kv: kv[1])
    return have, [k for k, v in values.items() if not finite(v)]


def outcome(runs: list[Run], label) -> str:
    """Which runs did not end ok, with their reasons in full; or that every run did."""
    bad = [r for r in runs if not r.ok and not r.pending]
    pending = [r for r in runs if r.pending]
    parts = []
    if not bad:
        parts.append(f"All {len(runs) - len(pending)} computed runs ended ok.")
    else:
        parts.append(f"{len(bad)} of {len(runs)} runs did not end ok: "
                     + "; ".join(f"{label(r)} ({r.status_text()})" for r in bad) + ".")
    if pending:
        parts.append(f"{len(pending)} runs are pending: " + prose(sorted({label(r) for r in pending})) + ".")
    return " ".join(parts)


def health(runs: list[Run], label) -> str:
    """Mass drift and energy rises over the runs that have data."""
    with_data = [r for r in runs if r.has_data]
    if not with_data:
        return f"Mass drift and energy rises: {NOT_MEASURED} (no run has data)."
    drift = [r.summary.get("mass_drift", math.nan) for r in with_data]
    drift = [d for d in drift if finite(d)]
    rising = [r for r in with_data if (r.summary.get("energy_increases") or 0) > 0]
    text = f"Largest mass drift {num(max(drift) if drift else math.nan)}"
    if rising:
        text += "; the energy rose in " + prose([f"{label(r)} ({r.summary['energy_increases']} intervals)"
                                                 for r in rising])
    else:
        text += "; the energy never rose between outputs"
    return text + f" ({len(with_data)} runs with data)."
