"""Cost profile of every method: time per step and memory against problem size.

For each method and n in 64..1024 (n^2 nodes, the seed's periodic scene scaled to n x n at
spacing L0 = 1), in a fresh subprocess so that its peak memory is its own:
- set-up time (``discretize``: operator assembly, neighbour search, FFTW plans, factorisations),
- CPU time per step of the shared semi-implicit scheme at a fixed dt (one BDF2 step with
  its step-doubling error estimate: three resolvent calls), timed without a profiler, as the
  difference of a 16-step and a 4-step run (so that start-up cancels), repeated: min and median,
- the share of that time spent inside the library kernels (FFTW plans, scipy's sparse
  products and SuperLU solves), from the profiler's own-time of those calls in a separate,
  untimed pass (the profiler slows the Python around them, so the share is a lower bound),
- peak resident memory.
The growth exponent p of cost ~ N^p (N = nodes) is fitted over n >= 128: near 1 is
linear (sparse products), slightly above 1 is N log N (FFT).
"""

from __future__ import annotations

import base64
import io
import json
import math
import subprocess
import sys

import numpy as np

SIZES = (64, 128, 256, 512, 1024)
METHODS = ("spectral", "fd", "fem", "sph")
# Own-time of these counts as library kernels. pyfftw's Cython methods are invisible to the
# profiler, so FFTW is counted through the two thin wrappers that call it (a copy and a scale
# besides the transform).
SHORT, LONG = 1.0, 4.0  # simulated spans at dt = 0.25: 4 and 16 steps; per step from their difference
REPEAT = 3
LIBRARY = ("_sparsetools", "SuperLU", "_superlu", "transforms.py:forward", "transforms.py:backward")

_PROBE = r"""
import cProfile, json, pstats, resource, statistics, sys, time, timeit
import sphch
from sphch import initial, methods, schemes
from sphch import scene as scenes
from sphch.thermo import FreeEnergy
method, n = sys.argv[1], int(sys.argv[2])
SHORT, LONG, REPEAT = %r, %r, %r
sc = scenes.validate({"domain": {"size": [n, n]}, "initial": {"c0": 0.4, "amplitude": 0.05, "seed": 1},
                      "time": {"t_end": LONG, "dt": 0.25, "dt_max": 0.25, "tolerance": 0.99,
                               "outputs": [LONG], "energy_check": False}})
m = methods.get(method)
t, c = time.perf_counter(), time.process_time()
disc = m.discretize(sc)
setup_wall, setup_cpu = time.perf_counter() - t, time.process_time() - c
fe = FreeEnergy.from_scene(sc)
c0 = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
got = {}

def loop(t_end):
    got[t_end] = schemes.integrate(disc, fe, None, c0, schemes.output_times(t_end, [t_end]), sc["time"],
                                   progress=False)

loop(SHORT)  # warm caches (numba, plans, factorisations)
# timed without a profiler; the start-up steps (first-order start, first solves) cancel in the
# difference of a long and a short run, so what is left is the cost of a step in steady stepping
cpu = {}
for t_end in (SHORT, LONG):
    def one(t_end=t_end):
        c = time.process_time()
        loop(t_end)
        return time.process_time() - c
    cpu[t_end] = [one() for _ in range(REPEAT)]
trials = {k: v.steps + v.rejected for k, v in got.items()}
extra = trials[LONG] - trials[SHORT]
per_step = [(b - a) / extra for a, b in zip(sorted(cpu[SHORT]), sorted(cpu[LONG]))]
# a separate pass under the profiler, for the library share only
prof = cProfile.Profile()
prof.enable()
loop(LONG)
prof.disable()
stats = pstats.Stats(prof).stats
total = sum(v[2] for v in stats.values())
lib = sum(v[2] for (f, _, name), v in stats.items() if any(k in f + ":" + name for k in %r))
traj = got[LONG]
print(json.dumps({"setup_wall": setup_wall, "setup_cpu": setup_cpu, "step_cpu": min(per_step),
                  "step_cpu_median": statistics.median(per_step), "steps_timed": extra,
                  "library_share": lib / total, "solves_per_step": traj.solves / trials[LONG],
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "nodes": disc.n}))
""" % (SHORT, LONG, REPEAT, LIBRARY)


def probe(method: str, n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _PROBE, method, str(n)], capture_output=True, text=True,
                         timeout=1800)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def growth(nodes, cost) -> float:
    keep = [(n, c) for n, c in zip(nodes, cost) if n >= 128 * 128]
    if len(keep) < 2:
        return math.nan
    x, y = np.log([k[0] for k in keep]), np.log([k[1] for k in keep])
    return float(np.polyfit(x, y, 1)[0])


def figure(results: dict) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for method, rows in results.items():
        ok = [r for r in rows if "error" not in r]
        if not ok:
            continue
        N = [r["nodes"] for r in ok]
        axes[0].loglog(N, [r["step_cpu"] * 1e3 for r in ok], "o-", label=f"{method} (p = {growth(N, [r['step_cpu'] for r in ok]):.2f})")
        axes[1].loglog(N, [r["peak_mb"] for r in ok], "o-", label=method)
    N = np.array([64**2, 1024**2], dtype=float)
    axes[0].loglog(N, 1e-3 * N, "k:", label="~ N")
    axes[0].set(xlabel="nodes N", ylabel="CPU ms per semi-implicit step", title="time per step")
    axes[1].set(xlabel="nodes N", ylabel="peak memory (MB)", title="peak resident memory")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def run() -> list[dict]:
    rows, results = [], {}
    for method in METHODS:
        results[method] = []
        for n in SIZES:
            r = probe(method, n)
            results[method].append(r)
            if "error" in r:
                rows.append({"group": "cost", "name": f"{method} {n}^2: failed", "value": math.nan, "unit": "",
                             "note": r["error"][:120]})
                continue
            rows.append({"group": "cost", "name": f"{method} {n}^2: CPU per step", "value": r["step_cpu"] * 1e3,
                         "unit": "ms", "note": f"min of {REPEAT}, median {r['step_cpu_median'] * 1e3:.3g} ms over "
                                               f"{r['steps_timed']} steps; {r['library_share']:.0%} in FFTW / sparse / SuperLU kernels, "
                                               f"{r['solves_per_step']:.0f} solves a step, peak {r['peak_mb']:.0f} MB, "
                                               f"set-up {r['setup_wall']:.2f} s"})
        ok = [r for r in results[method] if "error" not in r]
        rows.append({"group": "cost", "name": f"{method}: growth exponent of step cost ~ N^p (n >= 128)",
                     "value": growth([r["nodes"] for r in ok], [r["step_cpu"] for r in ok]), "unit": "p",
                     "note": "1 = linear; slightly above 1 = N log N"})
        rows.append({"group": "cost", "name": f"{method}: growth exponent of set-up cost",
                     "value": growth([r["nodes"] for r in ok], [r["setup_cpu"] for r in ok]), "unit": "p",
                     "note": "operator assembly, plans, factorisations"})
    rows.append({"group": "cost", "name": "cost and memory against size", "value": math.nan, "unit": "",
                 "image": figure(results)})
    return rows
