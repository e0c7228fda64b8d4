"""Finite differences: fd next to spectral on the seed's periodic scene, fd against py-pde's own
adaptive explicit solver per unit simulated time, and the fd resolvent against a sparse LU.

- ``paper_periodic.toml`` to t = 30000 with ``fd`` and ``spectral`` (the shared default
  scheme, the scene's tolerance): wall time, steps, their ratio.
- Speed per unit simulated time, ``fd`` (the shared default scheme) against ``fd-pypde`` (py-pde's
  adaptive Euler, numba backend, its default tolerance), on the same scene cut to t = 200.
  CPU time (the machine is shared) of the time loop alone on both sides: fd's
  ``schemes.integrate`` (min of repeated runs; set-up and metrics excluded), py-pde's stepping
  and trackers from its own profiler, without the numba compilation it redoes at every run
  (reported apart).
  How far apart the two fields end up is reported with it: speed at unequal accuracy.
- The resolvent (I - a L + b L^2) x = r on the 100 x 100 grid: fd's FFT solve against
  scipy's sparse LU of the same matrix, which would be refactorised at every new dt.
"""

from __future__ import annotations

import statistics
import time
import timeit
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from reference_solvers import fd, fd_pypde
from sphch import metrics, schemes
from sphch import scene as scenes
from sphch.run import simulate

from .common import REPEAT, loop_times, timed

SCENE = Path(__file__).resolve().parent.parent / "studies" / "scenes" / "paper_periodic.toml"
HORIZON = 200.0  # the shortened horizon of the fd / fd-pypde comparison
REPS = 20  # resolvent calls per timing


def _run(scene, method):
    summary, _ = timed(scene, method)
    if summary["status"] != "ok":
        raise RuntimeError(f"{method}: {summary['status']} {summary['reason']}")
    return summary


def _full_horizon() -> list[dict]:
    sc = scenes.load(SCENE)
    rows, walls = [], {}
    for method in ("fd", "spectral"):
        s = _run(sc, method)
        walls[method] = s["wall_time_s"]
        per_trial = 1e3 * s["wall_time_s"] / (s["steps"] + s["rejected_steps"])
        rows.append({"group": "fd", "name": f"paper_periodic t=30000 {method}: wall time", "value": s["wall_time_s"],
                     "unit": "s", "note": f"{s['steps']} steps, {s['rejected_steps']} rejected, "
                                          f"{per_trial:.2f} ms a trial step, status {s['status']}"})
    rows.append({"group": "fd", "name": "paper_periodic t=30000 wall time fd / spectral",
                 "value": walls["fd"] / walls["spectral"], "unit": "ratio",
                 "note": "same scheme and tolerance; the step counts differ with the coarsening history"})
    return rows


def _per_unit_time() -> list[dict]:
    sc = scenes.load(SCENE).with_overrides({"time.t_end": HORIZON, "time.outputs": [HORIZON / 4, HORIZON / 2, HORIZON]})
    s_fd, f_fd = simulate(sc, "fd")
    cpu_fd, cpu_fd_median, _ = loop_times(sc, "fd", clock=time.process_time)
    traj, info = fd_pypde.run(sc, schemes.output_times(HORIZON, sc["time"]["outputs"]))
    if s_fd["status"] != "ok" or traj.status != "ok":
        raise RuntimeError(f"fd: {s_fd['status']} {s_fd['reason']}; fd-pypde: {traj.status} {traj.reason}")
    prof = info["controller"]["profiler"]
    cpu_pypde = prof["solver"] + prof["tracker"]
    diff = np.max(np.abs(np.array(traj.fields) - f_fd["c"]), axis=(1, 2))
    omega = [metrics.omega_contour(f[-1], sc.sample_spacing, sc.periodic) for f in (f_fd["c"], traj.fields)]
    where = f"paper_periodic to t = {HORIZON:g}, CPU time"
    return [
        {"group": "fd", "name": "fd (shared default scheme): CPU per unit simulated time", "value": cpu_fd / HORIZON,
         "unit": "s/t", "note": f"{where}, time loop, min of {REPEAT} (median {cpu_fd_median / HORIZON:.3g}); "
                                f"{s_fd['steps']} steps, tolerance {sc['time']['tolerance']:g}"},
        {"group": "fd", "name": "fd-pypde (py-pde adaptive Euler, numba): CPU per unit simulated time",
         "value": cpu_pypde / HORIZON, "unit": "s/t",
         "note": f"{where}, stepping + trackers; {traj.steps} steps, tolerance {sc['fd']['pypde_tolerance']:g}"},
        {"group": "fd", "name": "fd-pypde: numba compilation (once per run)", "value": prof["compilation"],
         "unit": "s", "note": "py-pde's profiler, CPU time"},
        {"group": "fd", "name": "speed ratio fd / fd-pypde per unit simulated time", "value": cpu_pypde / cpu_fd,
         "unit": "x", "note": f"{where}, compilation excluded"},
        {"group": "fd", "name": "fd-pypde vs fd: max |c| difference at the last output", "value": float(diff[-1]),
         "unit": "", "note": f"at t = {', '.join(f'{t:g}' for t in traj.times[1:])}: "
                             f"{', '.join(f'{d:.2g}' for d in diff[1:])}; contour Omega {omega[0]:.1f} (fd) vs "
                             f"{omega[1]:.1f} (fd-pypde)"},
    ]


def _resolvent() -> list[dict]:
    sc = scenes.load(SCENE)
    disc = fd.discretize(sc)
    L = fd.laplacian(sc)
    a, b = 0.05 * 10.0, 0.05 * 2.0  # dt = 0.05, S = 10, kappa = 2
    r = np.random.default_rng(0).normal(size=disc.n)
    fft = timeit.repeat(lambda: disc.solve(a, b, r), number=REPS, repeat=REPEAT)
    x = disc.solve(a, b, r)
    A = (sparse.identity(disc.n) - a * L + b * (L @ L)).tocsc()
    factor = timeit.repeat(lambda: splu(A), number=1, repeat=REPEAT)
    lu = splu(A)
    solves = timeit.repeat(lambda: lu.solve(r), number=REPS, repeat=REPEAT)
    y = lu.solve(r)
    t_fft, t_factor, t_lu = min(fft) / REPS, min(factor), min(solves) / REPS
    medians = (statistics.median(fft) / REPS, statistics.median(factor), statistics.median(solves) / REPS)
    note = f"100 x 100 periodic, |x_fft - x_lu| = {np.max(np.abs(x - y)):.1e}"
    return [
        {"group": "fd", "name": "resolvent: fft solve", "value": 1e3 * t_fft, "unit": "ms",
         "note": f"min of {REPEAT}, median {1e3 * medians[0]:.3g} ms; {note}"},
        {"group": "fd", "name": "resolvent: sparse LU factorisation (each new dt)", "value": 1e3 * t_factor,
         "unit": "ms", "note": f"min of {REPEAT}, median {1e3 * medians[1]:.3g} ms; fill {lu.L.nnz + lu.U.nnz} "
                               f"non-zeros"},
        {"group": "fd", "name": "resolvent: sparse LU solve", "value": 1e3 * t_lu, "unit": "ms",
         "note": f"min of {REPEAT}, median {1e3 * medians[2]:.3g} ms; {note}"},
    ]


def run() -> list[dict]:
    return _resolvent() + _per_unit_time() + _full_horizon()
