"""The default time scheme against the former ones, side by side in one run.

``paper_periodic.toml`` to t = 30000 with every method, at the default scheme (``implicit`` at
its default tolerance; the same runs the other modules time), at ``convex-splitting`` at the same
tolerance and at the former default (``semi-implicit`` at its default tolerance 1e-3): wall time
of each and the ratios default / former and convex-splitting / former. The time error of each is not the same: the time-accuracy study
measures it (the former default's separation time on this scene comes out several per cent
late), so this is speed at unequal accuracy.
"""

from __future__ import annotations

from .common import paper, timed

METHODS = ("spectral", "fd", "fem", "sph")
FORMER = {"time.scheme": "semi-implicit", "time.tolerance": 1e-3}
CONVEX = {"time.scheme": "convex-splitting"}


def _cost(summary: dict, wall: float) -> str:
    return (f"{summary['status']}, {summary['steps']} steps, {summary['newton_iterations']} Newton / "
            f"{summary['krylov_iterations']} Krylov iterations, {wall:.3g} s")


def run() -> list[dict]:
    sc = paper("paper_periodic")
    rows = []
    for method in METHODS:
        new, wall_new = timed(sc, method)
        convex, wall_convex = timed(sc.with_overrides(CONVEX), method)
        old, wall_old = timed(sc.with_overrides(FORMER), method)
        former = f"former: {old['status']}, {old['steps']} steps, {wall_old:.3g} s"
        rows.append({"group": "schemes", "name": f"paper_periodic t=30000 {method}: wall time default / former scheme",
                     "value": wall_new / wall_old, "unit": "ratio", "note": f"default: {_cost(new, wall_new)}; {former}"})
        rows.append({"group": "schemes",
                     "name": f"paper_periodic t=30000 {method}: wall time convex-splitting / former scheme",
                     "value": wall_convex / wall_old, "unit": "ratio",
                     "note": f"convex-splitting: {_cost(convex, wall_convex)}; {former}"})
    return rows
