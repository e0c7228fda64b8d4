"""Time schemes shared by every method (DESIGN §2), written once on the Discretization contract.

- ``explicit-euler`` (the seed's, fixed dt):
      c^{n+1} = c^n + dt M Lmu mu(c^n),  mu = f0'(c) - kappa Lc c + g(c).
- ``semi-implicit-euler``: linearly stabilised Euler, energy stable for any dt when
  S >= max f0''/2 (Shen & Yang 2010; DESIGN §2):
      (c^{n+1} - c^n)/dt = M Lmu [f0'(c^n) + g(c^n) + S (c^{n+1} - c^n) - kappa Lc c^{n+1}],
  i.e. (I - dt M S Lmu + dt M kappa Lmu Lc) c^{n+1} = c^n + dt M Lmu (f0'(c^n) + g(c^n) - S c^n),
  one call of the method's resolvent per step.
- ``semi-implicit`` (default): the second-order counterpart, variable-step stabilised
  BDF2 with S >= max f0'' (``BDF2Stepper``).
  For both, the step size is chosen by an error estimate, step doubling: a step of dt
  against two of dt/2, whose max-norm difference estimates the local error; the two
  half steps are kept.
  The error is measured relative to the field's own variation, max|c - mean c|, so
  that a small perturbation growing out of the linear instability (amplitude 5e-4
  in the seed's runs) is followed as accurately as a separated field: an absolute
  tolerance would let the stabilised scheme stride over the instability unseen.
  A trial step that leaves (0, 1) for the log potential is rejected and retried with a
  quarter of the step; one that raises the energy (``energy_check``, on by default) with
  half; below ``dt_min`` the run ends as diverged.

Both end a run that leaves the admissible range, or goes non-finite, with status
``diverged`` at the time it happened; outputs before that are kept, none after.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from .discretization import Discretization
from .thermo import FreeEnergy, WallLaw

SAFETY = 0.9
GROW_MAX = 2.0
SHRINK_MIN = 0.2
LADDER = 4  # steps are rounded down to 2^(k/LADDER) so a method may cache solvers per dt
# An energy rise below this (relative) is not a rise: BDF2 is not monotone at the level of
# its local error (~1e-10 relative at equilibrium on the seed's droplet), which is no instability.
ENERGY_RTOL = 1e-8


@dataclass
class Trajectory:
    """What a run produced: fields on the sample grid and scalars at each output time."""

    times: list = field(default_factory=list)
    fields: list = field(default_factory=list)  # (ny, nx) sampled fields
    energy: list = field(default_factory=list)
    mass: list = field(default_factory=list)
    c_min: list = field(default_factory=list)
    c_max: list = field(default_factory=list)
    status: str = "ok"
    reason: str = ""
    t_fail: float | None = None
    steps: int = 0
    rejected: int = 0
    rejections: dict = field(default_factory=dict)  # why trial steps were rejected: error/energy/inadmissible
    stabilization: float | None = None  # the final S of a semi-implicit run
    solves: int = 0
    dt_history: list = field(default_factory=list)  # (t, dt) of each accepted step

    def fail(self, t: float, reason: str, status: str = "diverged") -> None:
        self.status, self.t_fail, self.reason = status, float(t), reason


@dataclass(frozen=True)
class Model:
    """The pointwise parts of the model on a discretization: mu, energy, mass, admissibility."""

    disc: Discretization
    fe: FreeEnergy
    wall: WallLaw | None

    def wall_term(self, c):
        if self.wall is None:
            return 0.0
        return self.disc.wall_measure * self.wall.dfw(c) / self.disc.weights

    def mu(self, c):
        return self.fe.df0(c) - self.fe.kappa * self.disc.lap_c(c) + self.wall_term(c)

    def energy(self, c) -> float:
        F = float(self.disc.weights @ self.fe.f0(c)) + self.fe.kappa * self.disc.gradient_energy(c)
        if self.wall is not None:
            F += float(self.disc.wall_measure @ self.wall.fw(c))
        return F

    def mass(self, c) -> float:
        return float(self.disc.weights @ c)

    def inadmissible(self, c) -> str | None:
        """Why c cannot be continued from, or None. Comparisons are written so NaN fails them."""
        lo, hi = float(np.min(c)), float(np.max(c))
        if self.fe.singular:
            if not (lo > 0.0 and hi < 1.0):
                return f"c left (0, 1) (min {lo:.6g}, max {hi:.6g}); the log potential is singular there"
        else:
            span = 100 * (self.fe.c_beta - self.fe.c_alpha)
            if not (lo > self.fe.c_alpha - span and hi < self.fe.c_beta + span):
                return f"c blew up (min {lo:.6g}, max {hi:.6g})"
        return None


def output_times(t_end: float, outputs) -> list[float]:
    """0, then a count of log-spaced times in [t_end/1000, t_end], or the given list."""
    if isinstance(outputs, int):
        ts = np.geomspace(t_end / 1000, t_end, outputs) if outputs > 1 else np.array([t_end])
    else:
        ts = np.asarray(outputs, dtype=float)
    return [0.0] + sorted({float(t) for t in ts if t > 0})


def record(traj: Trajectory, model: Model, t: float, c) -> None:
    traj.times.append(float(t))
    traj.fields.append(model.disc.sample(c))
    traj.energy.append(model.energy(c))
    traj.mass.append(model.mass(c))
    traj.c_min.append(float(np.min(c)))
    traj.c_max.append(float(np.max(c)))


def _progress(total: float, enabled: bool | None):
    # disable=None: tqdm shows the bar only on a terminal
    return tqdm(total=total, disable=None if enabled else True, unit="t", leave=False,
                bar_format="{l_bar}{bar}| t={n:.4g}/{total:.4g} [{elapsed}<{remaining}]")


def explicit_euler(model: Model, c, times, dt: float, progress: bool | None = None) -> Trajectory:
    """The seed's scheme at fixed dt; the last step before an output time is shortened to land on it."""
    disc, M = model.disc, model.fe.M
    traj = Trajectory()
    t = 0.0
    record(traj, model, t, c)
    bar = _progress(times[-1], progress)
    with np.errstate(all="ignore"):
        for T in times[1:]:
            while t < T:
                h = min(dt, T - t)
                if T - (t + h) < 1e-9 * dt:
                    h = T - t
                c = c + h * M * disc.lap_mu(model.mu(c))
                t = T if h == T - t else t + h
                traj.steps += 1
                why = model.inadmissible(c)
                if why:
                    traj.fail(t, why)
                    bar.close()
                    return traj
                if traj.steps % 1000 == 0:
                    bar.update(t - bar.n)
            record(traj, model, t, c)
    bar.close()
    return traj


def _relative_error(fine, coarse) -> float:
    scale = float(np.max(np.abs(fine - np.mean(fine))))
    return float(np.max(np.abs(fine - coarse))) / max(scale, 1e-12)


def _ladder(dt: float) -> float:
    return 2.0 ** (math.floor(math.log2(dt) * LADDER + 1e-9) / LADDER)


class _Stabilised:
    """The linear algebra both semi-implicit schemes share: one resolvent call per solve.

    ``S = None`` is 'auto': S follows max f0'' over the range of c reached so far
    (``FreeEnergy.stabilization``), rounded up on the ladder 2^(k/4) and never lowered,
    so that a wall law that pulls c past the binodal, where f0'' is larger than in the
    bulk, keeps the scheme stable without tiny steps, and a method that factorises
    sees few distinct S.
    """

    order = 1

    def __init__(self, model: Model, S: float | None, traj: Trajectory):
        self.model, self.traj, self.auto = model, traj, S is None
        self.S = 0.0 if S is None else S
        self.M, self.kappa = model.fe.M, model.fe.kappa

    def follow(self, c) -> None:
        if self.auto:
            need = self.model.fe.stabilization(self.order, (float(np.min(c)), float(np.max(c))))
            if need > self.S:
                self.S = 2.0 ** (math.ceil(math.log2(need) * LADDER - 1e-9) / LADDER)
        self.traj.stabilization = self.S

    def explicit_part(self, c):
        """Lmu (f0'(c) + g(c) - S c), the part of mu taken at a known (or extrapolated) state."""
        return self.model.disc.lap_mu(self.model.fe.df0(c) + self.model.wall_term(c) - self.S * c)

    def resolve(self, base, Le, h):
        """x of (I - h M S Lmu + h M kappa Lmu Lc) x = base + h M Le."""
        self.traj.solves += 1
        M = self.M
        return self.model.disc.solve(h * M * self.S, h * M * self.kappa, base + h * M * Le)

    def euler_doubling(self, c, h):
        """Stabilised Euler: a step of h against two of h/2 (their difference is the error estimate)."""
        inadmissible = self.model.inadmissible
        Le = self.explicit_part(c)
        full = self.resolve(c, Le, h)
        half = self.resolve(c, Le, h / 2)
        why = inadmissible(half)
        if why:
            return None, math.inf, why
        two = self.resolve(half, self.explicit_part(half), h / 2)
        why = inadmissible(two) or inadmissible(full)
        return (None, math.inf, why) if why else (two, _relative_error(two, full), None)

    trial = euler_doubling

    def accepted(self, t, c):
        self.follow(c)

    def max_step(self) -> float:
        return math.inf


class EulerStepper(_Stabilised):
    """First-order linearly stabilised Euler, error by step doubling (3 solves a step)."""


class BDF2Stepper(_Stabilised):
    """Variable-step linearly stabilised BDF2, error by step doubling (3 solves a step).

    With w = h_n / h_{n-1}, alpha = (1 + 2w)/(1 + w) and the extrapolation
    c* = (1 + w) c^n - w c^{n-1},

        alpha c^{n+1} - (1 + w) c^n + w^2/(1 + w) c^{n-1}
            = h M Lmu [f0'(c*) + g(c*) + S (c^{n+1} - c*) - kappa Lc c^{n+1}],

    one resolvent call with step h/alpha. The error is estimated by doubling
    (one step of h against two of h/2, Richardson: difference / (2^2 - 1)), not by
    extrapolating past states: at large h M S k^2 the stabilised scheme lags the
    dynamics smoothly, which an extrapolation of its own history cannot see but a
    change of step size does. The first step is stabilised Euler (doubled); the step
    ratio w stays <= 2 (< 1 + sqrt 2, the zero-stability bound of variable-step BDF2).
    """

    order = 2

    def __init__(self, model, S, traj):
        super().__init__(model, S, traj)
        self.history: list[tuple[float, np.ndarray]] = []

    def _bdf2(self, prev, cur, h):
        (t1, c1), (t0, c0) = prev, cur
        w = h / (t0 - t1)
        alpha = (1 + 2 * w) / (1 + w)
        star = (1 + w) * c0 - w * c1
        why = self.model.inadmissible(star)
        if why:
            return None, "extrapolated state: " + why
        # = ((1 + w) c0 - w^2/(1 + w) c1) / alpha, written as c0 plus a zero-mass increment
        base = c0 + (w * w / ((1 + w) * alpha)) * (c0 - c1)
        new = self.resolve(base, self.explicit_part(star), h / alpha)
        return new, self.model.inadmissible(new)

    def trial(self, c, h):
        if len(self.history) < 2:
            return self.euler_doubling(c, h)
        prev, cur = self.history
        full, why = self._bdf2(prev, cur, h)
        if why:
            return None, math.inf, why
        half, why = self._bdf2(prev, cur, h / 2)
        if why:
            return None, math.inf, why
        two, why = self._bdf2(cur, (cur[0] + h / 2, half), h / 2)
        if why:
            return None, math.inf, why
        return two, _relative_error(two, full) / 3, None

    def accepted(self, t, c):
        self.follow(c)
        self.history = (self.history + [(t, c)])[-2:]

    def max_step(self) -> float:
        if len(self.history) < 2:
            return math.inf
        return 2.0 * (self.history[1][0] - self.history[0][0])


STEPPERS = {"semi-implicit": BDF2Stepper, "semi-implicit-euler": EulerStepper}


def adaptive(model: Model, c, times, *, scheme: str, dt0: float, tolerance: float, S: float | None,
             dt_min: float = 1e-9, dt_max: float = math.inf, energy_check: bool = True,
             max_steps: int | None = None, progress: bool | None = None) -> Trajectory:
    """Drive a stepper through the output times with error-controlled steps.

    A trial step is accepted when it stays admissible, its estimated relative error
    is within ``tolerance`` and (with ``energy_check``) the energy does not rise.
    The next step is h (tol/err)^(1/(p+1)), safety 0.9, within [0.2 h, 2 h], rounded
    down onto the ladder 2^(k/4) so that methods which factorise can reuse their
    factorisations. Output times are reached exactly, in at most two equal steps.
    A run that has tried ``max_steps`` steps (accepted and rejected) ends as failed.
    """
    traj = Trajectory()
    stepper = STEPPERS[scheme](model, S, traj)
    t = 0.0
    record(traj, model, t, c)
    stepper.accepted(t, c)
    F = traj.energy[0]
    dt = min(_ladder(dt0), dt_max)
    exponent = 1.0 / (stepper.order + 1)
    bar = _progress(times[-1], progress)

    with np.errstate(all="ignore"):
        for T in times[1:]:
            while t < T:
                h_max = min(dt, stepper.max_step())
                remaining = T - t
                last = remaining <= h_max * (1 + 1e-9)
                landing = remaining <= 2 * h_max * (1 + 1e-9)
                h = remaining if last else (remaining / 2 if landing else h_max)
                if max_steps is not None and traj.steps + traj.rejected >= max_steps:
                    traj.fail(t, f"time.max_steps = {max_steps} steps tried by t = {t:.6g} (dt = {h:.3g})", "failed")
                    bar.close()
                    return traj
                new, err, why = stepper.trial(c, h)
                F_new = model.energy(new) if why is None else math.inf
                raised = energy_check and F_new > F + ENERGY_RTOL * max(abs(F), 1.0)
                if why is None and err <= tolerance and not raised:
                    t = T if last else t + h
                    c, F = new, F_new
                    stepper.accepted(t, c)
                    traj.steps += 1
                    traj.dt_history.append((t, h))
                    factor = SAFETY * (tolerance / err) ** exponent if err > 0 else GROW_MAX
                    if not landing:
                        dt = min(_ladder(h * min(GROW_MAX, max(SHRINK_MIN, factor))), dt_max)
                    bar.update(t - bar.n)
                    continue
                traj.rejected += 1
                kind = "inadmissible" if why else ("energy" if raised else "error")
                traj.rejections[kind] = traj.rejections.get(kind, 0) + 1
                if why is not None:
                    shrunk = h / 4
                elif raised:
                    # BDF2 is energy-stable only in a modified energy; at large steps it can raise
                    # F while within tolerance. Halving restores descent at the least cost.
                    shrunk = h / 2
                else:
                    shrunk = h * max(SHRINK_MIN, SAFETY * (tolerance / err) ** exponent)
                if shrunk < dt_min:
                    reason = why or (f"energy rose at dt = {h:.3g}" if raised else
                                     f"error {err:.3g} above tolerance at dt = {h:.3g}")
                    traj.fail(t, f"step fell below time.dt_min = {dt_min:g}: {reason}")
                    bar.close()
                    return traj
                dt = _ladder(shrunk)
            record(traj, model, t, c)
    bar.close()
    return traj


def integrate(disc: Discretization, fe: FreeEnergy, wall: WallLaw | None, c0, times,
              scheme: dict, progress: bool | None = None) -> Trajectory:
    """Run the scheme named in the scene's [time] table from nodal c0 through ``times``."""
    model = Model(disc, fe, wall)
    why = model.inadmissible(c0)
    if why:
        traj = Trajectory()
        traj.fail(0.0, "initial field: " + why)
        return traj
    if scheme["scheme"] == "explicit-euler":
        return explicit_euler(model, np.array(c0, dtype=float), times, scheme["dt"], progress)
    S = None if scheme["stabilization"] == "auto" else float(scheme["stabilization"])
    return adaptive(model, np.array(c0, dtype=float), times, scheme=scheme["scheme"], dt0=scheme["dt"],
                    tolerance=scheme["tolerance"], S=S, dt_min=scheme["dt_min"], dt_max=scheme["dt_max"],
                    energy_check=scheme["energy_check"], max_steps=scheme["max_steps"] or None, progress=progress)
