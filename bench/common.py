"""Helpers shared by the benchmark modules: the seed's scenes and timed runs."""

from __future__ import annotations

import statistics
import time
import timeit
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


EXPLICIT_SPAN = 2.0  # simulated time over which explicit Euler and the adaptive scheme are timed
REPEAT = 3  # timings are repeated: min (the cost without interference) and median are reported


def loop_times(sc: scene.Scene, method: str, repeat: int = REPEAT, clock=time.perf_counter
               ) -> tuple[float, float, object]:
    """(min, median) time by ``clock`` (wall by default) of the time loop alone (``schemes.integrate``: no set-up, no metrics)
    over the scene's [0, t_end], after one warm-up run (numba, FFTW plans, factorisations), and the
    trajectory. No profiler runs while it is timed."""
    from sphch import initial, schemes
    from sphch.methods import get
    from sphch.thermo import FreeEnergy, WallLaw

    disc = get(method).discretize(sc)
    fe = FreeEnergy.from_scene(sc)
    wall = WallLaw.from_scene(sc, fe)
    c0 = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
    times = schemes.output_times(sc["time"]["t_end"], sc["time"]["outputs"])
    box = {}

    def loop():
        box["traj"] = schemes.integrate(disc, fe, wall, c0, times, sc["time"], progress=False)

    loop()
    walls = timeit.repeat(loop, number=1, repeat=repeat, timer=clock)
    return min(walls), statistics.median(walls), box["traj"]


def explicit_ratio(sc: scene.Scene, method: str, horizon: float) -> list[dict]:
    """The seed's explicit Euler (dt = 0.001) against the scene's adaptive scheme over the same span
    [0, horizon]: time loop against time loop, both measured here, side by side, on one machine."""
    span = {"time.t_end": horizon, "time.outputs": [horizon]}
    e_min, e_med, e = loop_times(sc.with_overrides({**span, "time.scheme": "explicit-euler", "time.dt": 0.001}),
                                 method)
    a_min, a_med, a = loop_times(sc.with_overrides(span), method)
    g, where = method, f"time loop over t in [0, {horizon:g}], min / median of {REPEAT}"
    return [
        {"group": g, "name": f"explicit Euler dt=0.001: time loop, t in [0, {horizon:g}]", "value": e_min,
         "unit": "s", "note": f"min; median {e_med:.4g} s; status {e.status}, {e.steps} steps"},
        {"group": g, "name": f"adaptive ({sc['time']['scheme']}): time loop, t in [0, {horizon:g}]",
         "value": a_min, "unit": "s", "note": f"min; median {a_med:.4g} s; status {a.status}, {a.steps} steps, "
                                              f"{a.rejected} rejected"},
        {"group": g, "name": "speed-up of the adaptive scheme over the same span", "value": e_min / a_min,
         "unit": "x", "note": f"{where}; ratio of medians {e_med / a_med:.4g}"},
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
