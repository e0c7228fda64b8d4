"""Operator accuracy of a method against closed forms (docs/studies.md, convergence).

The method's own discretization (``Method.discretize``, the contract every method
implements) is applied to

    u = sin(2 pi m x / Lx) sin(2 pi m y / Ly),   lap u = -k^2 u,   lap^2 u = k^4 u,

with k^2 = (2 pi m)^2 (1/Lx^2 + 1/Ly^2) on a periodic box; along a free or wall axis the
factor is cos(pi m x / L) instead (k = pi m / L), which satisfies n.grad u = 0 there, the
homogeneous condition both Laplacians carry. u is evaluated at the method's own nodes (the
displaced particles of a disordered SPH lattice included). Measured: the relative
max-norm and rms errors of the Laplacian ``lap_c``, of the biharmonic as the nested
Laplacian ``lap_mu(lap_c(u))`` (for SPH the seed's eqs. 11-13), and of a *solved*
problem, the resolvent (I + tau lap^2) x = (1 + tau k^4) u with tau = 1/k^4, whose
exact solution is u: an operator that is inconsistent pointwise can still converge
in a solve, and this shows whether it does.

Also measured: the mass leak of the method's Lmu *as assembled* (``Discretization.raw_lap_mu``:
for SPH before ``lap`` removes the weighted mean), max over random fields v of
|sum_i W_i (Lmu v)_i| / sum_i W_i |(Lmu v)_i|. A conservative operator has zero column sums of
W Lmu, so this is round-off; a projection would hide any leak from the mass of a run.

Each operator's round-off scale is recorded beside its error (``roundoff``): a relative error
of one ulp in u reaches the highest mode the method resolves and is amplified there by the
operator's symbol, so applying the p-th power of the Laplacian leaves eps (lap_bound / k^2)^p
relative to the exact k^(2p) u (p = 1 Laplacian, 2 biharmonic). The resolvent damps high modes
instead of amplifying them, so its scale is eps. An exact operator's error grows with N like this
scale; fitted as an order it reads as a negative one.
"""

from __future__ import annotations

import math
import time

import numpy as np

from sphch import scene as scenes
from sphch.methods import check_supported, get
from sphch.validation import Key, in_range

from ..task import TaskFunction


def _errors(approx: np.ndarray, exact: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    scale_max = float(np.max(np.abs(exact)))
    scale_rms = math.sqrt(float(weights @ exact**2))
    diff = approx - exact
    return float(np.max(np.abs(diff))) / scale_max, math.sqrt(float(weights @ diff**2)) / scale_rms


LEAK_FIELDS = 3
LEAK_SEED = 20240601


def mass_leak(disc) -> float:
    """max over random v of |W.(Lmu v)| / W.|Lmu v| on the unprojected operator (zero: conservative)."""
    rng = np.random.default_rng(LEAK_SEED)
    W = disc.weights
    out = 0.0
    for _ in range(LEAK_FIELDS):
        y = disc.raw_lap_mu(rng.standard_normal(disc.n))
        out = max(out, abs(float(np.sum(W * y))) / float(np.sum(W * np.abs(y))))
    return out


def _operator_error(scene: dict, method: str, mode: int) -> tuple[dict, dict]:
    sc = scenes.validate(scene, "<study>")
    m = get(method)
    check_supported(m, sc)
    t0 = time.perf_counter()
    disc = m.discretize(sc)
    setup = time.perf_counter() - t0
    u, k2 = np.ones(disc.n), 0.0
    for axis, (L, periodic) in enumerate(zip(sc.size, sc.periodic)):
        k = (2 if periodic else 1) * np.pi * mode / L
        u = u * (np.sin if periodic else np.cos)(k * disc.points[:, axis])
        k2 += k * k
    tau = 1 / k2**2
    lap = disc.lap_c(u)
    bih = disc.lap_mu(lap)
    sol = disc.solve(0.0, tau, (1 + tau * k2**2) * u)
    W = disc.weights / disc.weights.sum()
    out = {}
    for name, approx, exact in (("laplacian", lap, -k2 * u), ("biharmonic", bih, k2**2 * u), ("solution", sol, u)):
        out[f"{name}_max"], out[f"{name}_rms"] = _errors(approx, exact, W)
    eps = float(np.finfo(float).eps)
    roundoff = {"laplacian": eps * disc.lap_bound / k2, "biharmonic": eps * (disc.lap_bound / k2) ** 2,
                "solution": eps}
    finite = all(math.isfinite(v) for v in out.values())
    summary = {"status": "ok" if finite else "failed", "reason": "" if finite else "non-finite operator values",
               "errors": out, "roundoff": roundoff, "mass_leak": mass_leak(disc), "nodes": disc.n,
               "spacing": sc.spacing, "setup_s": setup,
               "solver_stats": {k: v for k, v in disc.stats.items() if isinstance(v, (int, float, str))},
               "scene_digest": sc.digest()}
    return summary, {}


operator_error = TaskFunction(
    run=_operator_error,
    params={"mode": Key(int, 1, "wavenumber m of the test function, in periods per side", in_range(1, 64))},
)
