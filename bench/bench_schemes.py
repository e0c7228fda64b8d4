"""The default time scheme against the former ones, side by side in one run.

``paper_periodic.toml`` to t = 30000 with every method, at the default scheme (``implicit`` at
its default tolerance; the same runs the other modules time), at ``convex-splitting`` at the same
tolerance and at the former default (``semi-implicit`` at its default tolerance 1e-3): wall time
of each and the ratios default / former and convex-splitting / former. The time error of each is
not the same: the time-accuracy study measures it (the former default's separation time on this
scene comes out several per cent late), so this is speed at unequal accuracy.

The former scheme of this tree is not the code the time-integration work started from: it now
measures its own stabilisation lag, which costs resolvent solves. So the default is also timed
against the tree of ``BASELINE`` itself running its own default (``semi-implicit``, 1e-3), taken
from this clone's git history into a temporary folder and run in a subprocess, one method after
the other (a clone without that history reports why and gives no ratio). On a shared machine one
pair of runs can differ by a fifth either way, so each tree runs ``REPEAT`` times, alternating.
"""

from __future__ import annotations

import io
import json
import math
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from sphch.run import simulate

from .common import REPEAT, paper, timed

BASELINE = "6eea4d3"  # the commit whose default paper_periodic run the time-integration work set out to match
ROOT = Path(__file__).resolve().parent.parent
_BASELINE_RUN = r"""
import json, sys, time
from bench.common import paper
from sphch import run
sc = paper("paper_periodic")
run.simulate(sc.with_overrides({"time.t_end": 100.0}), sys.argv[1])  # numba and FFTW plans of that tree
t = time.perf_counter()
summary, _ = run.simulate(sc, sys.argv[1])
print(json.dumps({"wall": time.perf_counter() - t, "status": summary["status"], "steps": summary["steps"]}))
"""

METHODS = ("spectral", "fd", "fem", "sph")
FORMER = {"time.scheme": "semi-implicit", "time.tolerance": 1e-3}
CONVEX = {"time.scheme": "convex-splitting"}


def _cost(summary: dict, wall: float) -> str:
    return (f"{summary['status']}, {summary['steps']} steps, {summary['newton_iterations']} Newton / "
            f"{summary['krylov_iterations']} Krylov iterations, {wall:.3g} s")


def baseline_tree(where: Path) -> str | None:
    """Extract ``BASELINE``'s tree into ``where``; None, or why it could not be."""
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", BASELINE],
                                 capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        err = getattr(exc, "stderr", b"") or b""
        return f"{BASELINE} is not in this clone's git history ({err.decode().strip() or exc})"
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(where, filter="data")
    return None


def baseline_wall(where: Path, method: str) -> dict:
    """The baseline tree's default paper_periodic run of ``method``, in a subprocess that imports it."""
    env = {**os.environ, "PYTHONPATH": str(where)}
    out = subprocess.run([sys.executable, "-c", _BASELINE_RUN, method], cwd=where, env=env, capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _wall(sc, method: str) -> tuple[dict, float]:
    """A fresh run of this tree (not ``timed``'s kept one) and its wall time."""
    t = time.perf_counter()
    summary, _ = simulate(sc, method)
    return summary, time.perf_counter() - t


def _baseline_rows(sc) -> list[dict]:
    """Default / ``BASELINE``'s default for each method: ``REPEAT`` runs of each, alternating between the
    two trees so that both see the same spells of a shared machine's load, and the ratio of the fastest
    of each (the cost without interference); the note gives every run and the ratio of the medians."""
    with tempfile.TemporaryDirectory(prefix="sphch-baseline-") as tmp:
        why = baseline_tree(Path(tmp))
        rows = []
        for method in METHODS:
            name = f"paper_periodic t=30000 {method}: wall time default / {BASELINE}'s default"
            value, note = math.nan, why
            if why is None:
                new_walls, old_walls = [], []
                try:
                    for _ in range(REPEAT):
                        new, wall = _wall(sc, method)
                        new_walls.append(wall)
                        old = baseline_wall(Path(tmp), method)
                        old_walls.append(old["wall"])
                except subprocess.CalledProcessError as exc:  # one method's failure costs only its own row
                    note = f"{BASELINE}'s run failed: {' '.join((exc.stderr or '').strip().splitlines()[-1:])}"
                else:
                    value = min(new_walls) / min(old_walls)
                    note = (f"fastest of {REPEAT} alternating runs each; default: {_cost(new, min(new_walls))} "
                            f"(all: {_list(new_walls)} s); {BASELINE}: {old['status']}, {old['steps']} steps "
                            f"(all: {_list(old_walls)} s); ratio of the medians "
                            f"{statistics.median(new_walls) / statistics.median(old_walls):.3g}")
            rows.append({"group": "schemes", "name": name, "value": value, "unit": "ratio", "note": note})
    return rows


def _list(walls) -> str:
    return ", ".join(f"{w:.3g}" for w in walls)


def run() -> list[dict]:
    sc = paper("paper_periodic")
    rows = []
    for method in METHODS:
        new, wall_new = timed(sc, method)
        convex, wall_convex = timed(sc.with_overrides(CONVEX), method)
        old, wall_old = timed(sc.with_overrides(FORMER), method)
        former = f"former: {old['status']}, {old['steps']} steps, {wall_old:.3g} s"
        rows.append({"group": "schemes", "name": f"paper_periodic t=30000 {method}: wall time default / former scheme",
                     "value": wall_new / wall_old, "unit": "ratio",
                     "note": f"default: {_cost(new, wall_new)}; {former}"})
        rows.append({"group": "schemes",
                     "name": f"paper_periodic t=30000 {method}: wall time convex-splitting / former scheme",
                     "value": wall_convex / wall_old, "unit": "ratio",
                     "note": f"convex-splitting: {_cost(convex, wall_convex)}; {former}"})
    return rows + _baseline_rows(sc)
