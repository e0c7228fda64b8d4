"""One run: a scene, a method, a scheme -> a result directory (docs/metrics.md, energy, mass and health).

``simulate`` checks the request (method known, boundary supported, explicit dt
within the method's stability limit), evaluates the shared initial field at the
method's nodes, integrates, and takes the measurements the scene calls for
(``sphch.observables``: Omega, its exponents, contact angles, the final shape).
``write_result`` stores ``fields.npz`` and then ``summary.json``, each atomically
(temporary file + rename), so a directory with a summary is always complete; the
summary records the SHA-256 of the fields file it belongs to.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from . import initial, observables, provenance, schemes
from .methods import MethodError, check_supported, get
from .scene import Scene, SceneError
from .thermo import FreeEnergy, WallLaw


def default_window(t_end: float) -> tuple[float, float]:
    """Fit window of the coarsening exponent: [t_end/60, t_end] ([500, 30000] for the seed's run)."""
    return t_end / 60, t_end


def explicit_limit(scene: Scene, method) -> float:
    return FreeEnergy.from_scene(scene).explicit_dt_limit(method.lap_bound(scene))


def check_request(scene: Scene, method_name: str):
    """The method, after every check that can be made before running; raises Scene/MethodError."""
    method = get(method_name)
    check_supported(method, scene)
    tm = scene["time"]
    if tm["scheme"] == "explicit-euler" and not tm["allow_unstable"] and method.integrate is None:
        limit = explicit_limit(scene, method)
        if tm["dt"] > limit:
            raise SceneError(f"time.dt = {tm['dt']!r}: allowed is dt <= {limit:.6g}, the explicit-Euler "
                             f"stability limit of {method_name} at spacing {scene.spacing} (sphch info); "
                             f"set time.allow_unstable = true to run past it")
    return method


def simulate(scene: Scene, method_name: str, progress: bool | None = None,
             window: tuple[float, float] | None = None) -> tuple[dict, dict]:
    """Run and measure. Returns (summary, fields); a method that raises is status 'failed'."""
    method = check_request(scene, method_name)
    times = schemes.output_times(scene["time"]["t_end"], scene["time"]["outputs"])
    fe = FreeEnergy.from_scene(scene)
    wall = WallLaw.from_scene(scene, fe)
    t0 = time.perf_counter()
    stats: dict = {}
    try:
        if method.integrate is not None:
            traj = method.integrate(scene, times, progress)
        else:
            disc = method.discretize(scene)
            t_setup = time.perf_counter() - t0
            c0 = initial.evaluate(scene, disc.points[:, 0], disc.points[:, 1])
            traj = schemes.integrate(disc, fe, wall, c0, times, scene["time"], progress)
            stats = dict(disc.stats, setup_s=t_setup, nodes=disc.n)
        status, reason, error = traj.status, traj.reason, None
    except (MemoryError, ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        traj = schemes.Trajectory()
        status, reason, error = "failed", f"{type(exc).__name__}: {exc}", traceback.format_exc()
    wall_time = time.perf_counter() - t0

    s = scene.sample_spacing
    window = window or default_window(scene["time"]["t_end"])
    summary = {
        "method": method_name,
        "status": status,
        "reason": reason,
        "t_fail": traj.t_fail,
        "times": traj.times,
        **observables.measure(scene, traj.times, traj.fields, window),
        "energy": traj.energy,
        "mass": traj.mass,
        "c_min": traj.c_min,
        "c_max": traj.c_max,
        "mass_drift": _drift(traj.mass),
        "energy_increases": _increases(traj),
        "wall_time_s": wall_time,
        "steps": traj.steps,
        "rejected_steps": traj.rejected,
        "rejections": traj.rejections,
        "stabilization": traj.stabilization,
        "solves": traj.solves,
        "newton_iterations": traj.newton,
        "krylov_iterations": traj.krylov,
        "newton_max": traj.newton_max,
        "jacobian_factorisations": traj.factorisations,
        "stabilisation_lag": traj.lag_max,
        "dt_range": _dt_range(traj),
        "solver_stats": _jsonable(stats),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "scene": scene.data,
        "scene_digest": scene.digest(),
        "seed": {"initial": scene["initial"].get("seed"), "sph": scene["sph"]["seed"]},
        "code": {"source_hash": provenance.source_hash(), "git": provenance.git_commit()},
        "versions": provenance.versions(),
    }
    if error:
        summary["traceback"] = error
    xs = (np.arange(scene.shape(s)[1]) + 0.5) * s
    ys = (np.arange(scene.shape(s)[0]) + 0.5) * s
    c = np.array(traj.fields) if traj.fields else np.zeros((0, len(ys), len(xs)))
    fields = {"times": np.array(traj.times), "x": xs, "y": ys, "c": c}
    return summary, fields


def _drift(mass: list) -> float:
    if not mass:
        return math.nan
    return float(max(abs(m - mass[0]) for m in mass) / max(abs(mass[0]), 1e-300))


def _increases(traj) -> int:
    """Number of output intervals over which the energy rose beyond what the scheme admits.

    The adaptive schemes accept a step whose energy rise is below ENERGY_RTOL relative (round-off
    and BDF2's modified energy near equilibrium); an interval of n accepted steps may so rise by
    n ENERGY_RTOL. Explicit Euler admits nothing beyond one ENERGY_RTOL.
    """
    e = np.asarray(traj.energy, dtype=float)
    if len(e) < 2:
        return 0
    step_times = np.array([t for t, _ in traj.dt_history])
    n = np.maximum(np.diff(np.searchsorted(step_times, traj.times, side="right")), 1)
    return int(np.sum(np.diff(e) > n * schemes.ENERGY_RTOL * np.maximum(np.abs(e[:-1]), 1.0)))


def _dt_range(traj) -> list:
    if not traj.dt_history:
        return []
    dts = [d for _, d in traj.dt_history]
    return [float(min(dts)), float(max(dts))]


def _jsonable(d: dict) -> dict:
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in d.items()}


def atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_result(out: Path, summary: dict, fields: dict) -> None:
    """fields.npz first, then summary.json naming its hash: a summary is written last, or not at all."""
    import io

    buf = io.BytesIO()
    # uncompressed: deflate shrinks float64 fields by about a tenth, and in a study it runs in the main
    # process, on the cores the workers use (docs/known-limits.md has the numbers)
    np.savez(buf, **fields)
    blob = buf.getvalue()
    atomic_write(out / "fields.npz", blob)
    summary = dict(summary, fields_sha256=hashlib.sha256(blob).hexdigest())
    atomic_write(out / "summary.json", json.dumps(summary, indent=1, allow_nan=True).encode())


def read_summary(out: Path) -> dict | None:
    """The summary.json of a result directory, or None if there is none that parses."""
    try:
        return json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def read_result(out: Path) -> tuple[dict, dict] | None:
    """A stored result, or None if it is missing, truncated or does not match its hash."""
    summary = read_summary(out)
    if summary is None:
        return None
    try:
        blob = (out / "fields.npz").read_bytes()
    except OSError:
        return None
    if summary.get("fields_sha256") != hashlib.sha256(blob).hexdigest():
        return None
    import io

    try:
        with np.load(io.BytesIO(blob)) as z:
            fields = {k: z[k] for k in z.files}
    except (OSError, ValueError):
        return None
    return summary, fields


__all__ = ["simulate", "write_result", "read_result", "check_request", "SceneError", "MethodError"]
