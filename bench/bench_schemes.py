"""The default time scheme against the former one, side by side in one run.

``paper_periodic.toml`` to t = 30000 with every method, at the default scheme
(``convex-splitting`` at its default tolerance; the same runs the other modules time) and at
the former default (``semi-implicit`` at its default tolerance 1e-3): wall time of each and
their ratio, default / former. The time error of each is not the same: the time-accuracy study
measures it (the former default's separation time on this scene comes out several per cent
late), so this is speed at unequal accuracy.
"""

from __future__ import annotations

from .common import paper, timed

METHODS = ("spectral", "fd", "fem", "sph")
FORMER = {"time.scheme": "semi-implicit", "time.tolerance": 1e-3}


def run() -> list[dict]:
    sc = paper("paper_periodic")
    rows = []
    for method in METHODS:
        new, wall_new = timed(sc, method)
        old, wall_old = timed(sc.with_overrides(FORMER), method)
        note = (f"default: {new['status']}, {new['steps']} steps, {new['newton_iterations']} Newton / "
                f"{new['krylov_iterations']} Krylov iterations, {wall_new:.3g} s; former: {old['status']}, "
                f"{old['steps']} steps, {wall_old:.3g} s")
        rows.append({"group": "schemes", "name": f"paper_periodic t=30000 {method}: wall time default / former scheme",
                     "value": wall_new / wall_old, "unit": "ratio", "note": note})
    return rows
