"""Expectations of a spec evaluated on the quantities its analysis computed.

A gate selects the rows of one quantity whose labels match ``where``, combines
their values (max / min / mean / the only one / the worst: the row with the least
margin) and compares with the bound. The margin is how far inside the bound the
value is (negative: by how much it failed). A gate whose every selected row is pending (its method not available
yet) is ``pending``, neither passed nor failed; a selected row without a value
(the run failed or diverged) fails the gate.

Every gate is of a kind: ``accuracy`` (a bug can move its value) or ``invariant`` (the code
enforces the property by construction, so a pass is no evidence). Both kinds fail a study;
only accuracy gates count as evidence in a page's summary.

A quantity row may carry a time error (``time_error``, ``time_verdict``: studies/time_error.py).
A gate fails, whatever its margin, when a selected row is time-dominated (its time error not below
a third of its value) or its time error was asked for and is missing: the value would then speak
for the time scheme, not for the method. Its note says so and the gate reports the largest time
error of its rows.
"""

from __future__ import annotations

import math

import pandas as pd

from . import time_error
from .spec import Gate

REDUCE = {"max": max, "min": min, "mean": lambda v: sum(v) / len(v)}


def applies(gate: Gate, tier: str) -> bool:
    """Whether the gate applies to a study of this tier ('reduced', 'full' or 'large')."""
    return tier in gate.mode


def evaluate(gates, quantities: pd.DataFrame, tier: str) -> list[dict]:
    return [_one(g, quantities) for g in gates if applies(g, tier)]


def _one(g: Gate, q: pd.DataFrame) -> dict:
    out = {"name": g.name, "kind": g.kind, "quantity": g.quantity, "where": g.where, "op": g.op, "bound": g.bound,
           "tol": g.tol, "value": math.nan, "margin": math.nan, "time_error": math.nan, "status": "fail",
           "note": "", "basis": g.basis or ""}
    rows = q[q["quantity"] == g.quantity] if not q.empty else q
    for k, v in g.where.items():
        rows = rows[rows[k] == v] if k in rows.columns else rows.iloc[0:0]
    if rows.empty:
        out["note"] = f"no rows of quantity '{g.quantity}' with {g.where}"
        return out
    live = rows[~rows["pending"].astype(bool)]
    if live.empty:
        out["status"], out["note"] = "pending", "; ".join(sorted(set(rows["note"])))
        return out
    values = [float(v) for v in live["value"]]
    bad = [n for v, n in zip(values, live["note"]) if not math.isfinite(v)]
    if bad:
        out["note"] = "no value: " + "; ".join(sorted(set(n for n in bad if n)) or ["not finite"])
        return out
    if g.reduce == "only" and len(values) != 1:
        out["note"] = f"'only' needs exactly one row, {len(values)} match"
        return out
    if g.reduce == "worst":  # every row must pass: the one with the least margin speaks
        value = min(values, key=lambda v: _margin(g, v))
    else:
        value = values[0] if g.reduce == "only" else REDUCE[g.reduce](values)
    margin = _margin(g, value)
    out.update(value=value, margin=margin, status="pass" if margin >= 0 else "fail")
    notes = [f"{len(rows) - len(live)} of {len(rows)} rows pending"] if len(live) < len(rows) else []
    if "time_verdict" in live.columns:
        timed = live[live["time_verdict"].fillna("").astype(str) != ""]
        if not timed.empty:
            out["time_error"] = float(timed["time_error"].max())
        blocked = time_error.blocking(timed["time_verdict"])
        if blocked:
            # the margin may be fine, but the number is the time scheme's: not evidence about the method
            out["status"] = "fail"
            dominated, missing = blocked.count(time_error.DOMINATED), blocked.count(time_error.NOT_MEASURED)
            notes.insert(0, f"{time_error.DOMINATED}: of {len(timed)} rows, {dominated} with a time error not below "
                         f"a third of the value, {missing} with none measured; largest time error "
                         f"{out['time_error']:.3g}")
    out["note"] = "; ".join(notes)
    return out


def evidence(gates: list[dict]) -> list[dict]:
    """The gates that count as evidence: the accuracy gates (results of older versions have no kind)."""
    return [g for g in gates if g.get("kind", "accuracy") == "accuracy"]


def failed(gates: list[dict]) -> list[dict]:
    return [g for g in gates if g["status"] == "fail"]


def _margin(g: Gate, value: float) -> float:
    if g.op == "within":
        return g.tol - abs(value - g.bound)
    return g.bound - value if g.op == "<=" else value - g.bound


def bound_text(g: dict) -> str:
    if g["op"] == "within":
        return f"within {g['bound']:.6g} ± {g['tol']:.6g}"
    return f"{g['op']} {g['bound']:.6g}"
