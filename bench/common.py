"""Helpers shared by the benchmark modules: the seed's scenes and timed runs."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from sphch import run, scene

SCENES = Path(__file__).resolve().parent.parent / "studies" / "scenes"


def paper(name: str, **overrides) -> scene.Scene:
    return scene.load(SCENES / f"{name}.toml", overrides)


_RUNS: dict = {}


def timed(sc: scene.Scene, method: str) -> tuple[dict, float]:
    """A run and its wall time; each (scene, method) runs once per `make bench`, so modules
    that compare against the same run (fd and spectral, say) share it."""
    key = (sc.digest(), method)
    if key not in _RUNS:
        t0 = time.perf_counter()
        summary, _ = run.simulate(sc, method)
        _RUNS[key] = (summary, time.perf_counter() - t0)
    return _RUNS[key]


def explicit_ratio(sc: scene.Scene, method: str, horizon: float, full: dict) -> list[dict]:
    """The adaptive run's cost per unit simulated time against the seed's explicit dt = 0.001.

    The explicit run is timed over a short horizon and extrapolated linearly (its cost
    per step is constant); both runs are made here, side by side, on the same machine.
    """
    short = sc.with_overrides({"time.scheme": "explicit-euler", "time.dt": 0.001, "time.t_end": horizon,
                               "time.outputs": [horizon]})
    s, wall = timed(short, method)
    per_unit_explicit = wall / horizon
    per_unit_adaptive = full["wall_time_s"] / sc["time"]["t_end"]
    g = method
    return [
        {"group": g, "name": f"explicit Euler dt=0.001, wall time per unit time (t<{horizon:g})",
         "value": per_unit_explicit, "unit": "s", "note": f"status {s['status']}, {s['steps']} steps"},
        {"group": g, "name": "explicit Euler extrapolated to the full horizon", "value":
         per_unit_explicit * sc["time"]["t_end"], "unit": "s", "note": ""},
        {"group": g, "name": "speed-up of the adaptive scheme per unit simulated time",
         "value": per_unit_explicit / per_unit_adaptive, "unit": "x", "note": ""},
    ]


def tolerance_check(sc: scene.Scene, method: str, first: dict) -> list[dict]:
    """Omega(t) of the adaptive run against one at a 4x tighter tolerance, from t = 500 on."""
    tight, _ = timed(sc.with_overrides({"time.tolerance": sc["time"]["tolerance"] / 4}), method)
    t = np.array(first["times"])
    rows = []
    for key in ("omega_contour", "omega_canny"):
        a, b = np.array(first[key]), np.array(tight[key])
        m = (t >= 500) & (b > 0)
        rows.append({"group": method, "name": f"max |{key} - tol/4 run| / tol/4 run, t >= 500",
                     "value": float(np.max(np.abs(a[m] - b[m]) / b[m])) if m.any() else float("nan"),
                     "unit": "", "note": f"steps {first['steps']} vs {tight['steps']} at tol/4"})
    return rows


def run_rows(method: str, summary: dict, wall: float, label: str) -> list[dict]:
    fit = summary["exponent_contour"]
    return [
        {"group": method, "name": f"{label}: wall time", "value": wall, "unit": "s",
         "note": f"status {summary['status']}, {summary['steps']} steps ({summary['rejected_steps']} rejected)"},
        {"group": method, "name": f"{label}: Omega_contour exponent over [500, 30000]", "value": fit["exponent"],
         "unit": "", "note": f"95% CI [{fit['ci_low']:.3f}, {fit['ci_high']:.3f}]"},
        {"group": method, "name": f"{label}: mass drift", "value": summary["mass_drift"], "unit": "rel",
         "note": f"energy increases between outputs: {summary['energy_increases']}"},
    ]
