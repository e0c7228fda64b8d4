"""The adaptive driver: steps a stepper through the output times under its error estimate.

A stepper offers ``trial(c, h) -> (new, err, why)`` (err: its error estimate in units
of the tolerance's definition, why: a reason the trial cannot be used, or None),
``accepted(t, c)``, ``max_step()`` and either ``step_factor(h, tol)`` (its own model of the
next step) or ``exponent`` (the controller exponent of its last trial). A trial is accepted when ``why`` is None and err <= tolerance (and, for
the schemes that ask for it, the energy does not rise). The next step is
h min(2, max(0.2, 0.9 (tol/err)^exponent)), or what the stepper's own error model
(``step_factor``) proposes in that range, rounded onto the ladder 2^(k/4) (down, or to the
nearest rung for ``round_nearest``, whose error estimate follows the step closely enough) so
that a method which factorises sees few distinct steps. Output times are reached
exactly, in at most two equal steps. A run that has tried ``max_steps`` steps
(accepted and rejected) ends as failed; a step below ``dt_min`` ends it as diverged.
"""

from __future__ import annotations

import math

import numpy as np

from .model import ENERGY_RTOL, Model, Trajectory, record
from .progress import progress_bar

SAFETY = 0.9
GROW_MAX = 2.0
SHRINK_MIN = 0.2
LADDER = 4  # steps are rounded down to 2^(k/LADDER)


def ladder_up(x: float) -> float:
    """x rounded up onto 2^(k/LADDER) (S values, so that a method that factorises sees few of them)."""
    if x <= 0:
        return 0.0
    return 2.0 ** (math.ceil(math.log2(x) * LADDER - 1e-9) / LADDER)


def ladder_down(dt: float) -> float:
    return 2.0 ** (math.floor(math.log2(dt) * LADDER + 1e-9) / LADDER)


def ladder_nearest(dt: float) -> float:
    return 2.0 ** (round(math.log2(dt) * LADDER) / LADDER)


def _factor(stepper, h: float, err: float, tolerance: float) -> float:
    """h_next / h: the stepper's own error model if it has one, else SAFETY (tol/err)^exponent."""
    if not 0 < err < math.inf:
        return GROW_MAX
    model = getattr(stepper, "step_factor", None)
    if model is not None:
        return model(h, tolerance)
    return SAFETY * (tolerance / err) ** stepper.exponent


def adaptive(model: Model, stepper, traj: Trajectory, c, times, *, dt0: float, tolerance: float,
             dt_min: float = 1e-9, dt_max: float = math.inf, energy_check: bool = False,
             max_steps: int | None = None, lag_limit: float | None = None, round_nearest: bool = False,
             progress: bool | None = None) -> Trajectory:
    t = 0.0
    record(traj, model, t, c)
    stepper.accepted(t, c)
    F = traj.energy[0]
    dt = min(ladder_down(dt0), dt_max)
    bar = progress_bar(times[-1], progress)

    def stop(status_t, reason, status="diverged"):
        traj.fail(status_t, reason, status)
        bar.close()
        return traj

    with np.errstate(all="ignore"):
        for T in times[1:]:
            while t < T:
                h_max = min(dt, stepper.max_step())
                remaining = T - t
                last = remaining <= h_max * (1 + 1e-9)
                landing = remaining <= 2 * h_max * (1 + 1e-9)
                h = remaining if last else (remaining / 2 if landing else h_max)
                if max_steps is not None and traj.steps + traj.rejected >= max_steps:
                    return stop(t, f"time.max_steps = {max_steps} steps tried by t = {t:.6g} (dt = {h:.3g})",
                                "failed")
                new, err, why = stepper.trial(c, h)
                if why is None:
                    why = model.inadmissible(new)
                # the energy is evaluated only where a rise rejects the step: it costs a Laplacian
                F_new = model.energy(new) if energy_check and why is None else math.inf
                raised = energy_check and F_new > F + ENERGY_RTOL * max(abs(F), 1.0)
                factor = _factor(stepper, h, err, tolerance)
                if why is None and err <= tolerance and not raised:
                    t = T if last else t + h
                    c = new
                    if energy_check:
                        F = F_new
                    stepper.accepted(t, c)
                    traj.steps += 1
                    traj.dt_history.append((t, h))
                    if lag_limit is not None and traj.lag_max > lag_limit:
                        return stop(t, f"stabilisation lag: the stabilisation term's local error reached "
                                       f"{traj.lag_max:.3g} x time.tolerance (S = {traj.stabilization:.3g}); "
                                       f"the dynamics is slowed, not followed", "failed")
                    if not landing:
                        grown = h * min(GROW_MAX, max(SHRINK_MIN, factor))
                        dt = min(ladder_nearest(grown) if round_nearest else ladder_down(grown), dt_max)
                    bar.update(t - bar.n)
                    continue
                traj.rejected += 1
                kind = ("nonlinear" if why.startswith("nonlinear") else "inadmissible") if why else \
                    ("energy" if raised else "error")
                traj.rejections[kind] = traj.rejections.get(kind, 0) + 1
                if why is not None:
                    shrunk = h / 4
                elif raised:
                    shrunk = h / 2  # BDF2 decreases a modified energy; halving restores descent cheaply
                else:
                    shrunk = h * max(SHRINK_MIN, factor)
                if shrunk < dt_min:
                    reason = why or (f"energy rose at dt = {h:.3g}" if raised else
                                     f"error {err:.3g} above tolerance at dt = {h:.3g}")
                    return stop(t, f"step fell below time.dt_min = {dt_min:g}: {reason}")
                dt = ladder_down(shrunk)
            record(traj, model, t, c)
    bar.close()
    return traj
