"""The pointwise parts of the model on a discretization, and what a run records.

``Model`` evaluates, on a ``Discretization`` (docs/schemes.md, "the contract"), the
chemical potential mu = f0'(c) - kappa Lc c + g(c) with the wall term
g_i = Gamma_i f_w'(c_i) / W_i, the discrete free energy F(c), the mass W.c and the
admissible range of c. ``Trajectory`` is what a run produced.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..discretization import Discretization
from ..thermo import FreeEnergy, WallLaw

# An energy rise below this (relative) is not a rise: BDF2 decreases a modified energy, not F
# itself, and near equilibrium F moves at the level of round-off.
ENERGY_RTOL = 1e-8


@dataclass
class Trajectory:
    """Fields on the sample grid and scalars at each output time, with the cost of getting them."""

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
    rejections: dict = field(default_factory=dict)  # why trial steps were rejected
    stabilization: float | None = None  # the final S of a linearly stabilised run
    solves: int = 0                    # resolvent calls, all purposes
    newton: int = 0                    # Newton iterations (convex splitting)
    krylov: int = 0                    # Krylov iterations inside them
    newton_max: int = 0                # most Newton iterations in one step
    factorisations: int = 0            # sparse LUs of Newton's Jacobian (where the resolvent fell short)
    lag_max: float = 0.0               # stabilised schemes: largest stabilisation defect / tolerance
    dt_history: list = field(default_factory=list)  # (t, dt) of each accepted step

    def fail(self, t: float, reason: str, status: str = "diverged") -> None:
        self.status, self.t_fail, self.reason = status, float(t), reason


@dataclass(frozen=True)
class Model:
    disc: Discretization
    fe: FreeEnergy
    wall: WallLaw | None

    def wall_term(self, c):
        if self.wall is None:
            return 0.0
        return self.disc.wall_measure * self.wall.dfw(c) / self.disc.weights

    def mu(self, c):
        return self.fe.df0(c) - self.fe.kappa * self.disc.lap_c(c) + self.wall_term(c)

    def rate(self, c):
        """dc/dt = M Lmu mu(c), the semi-discrete right-hand side."""
        return self.fe.M * self.disc.lap_mu(self.mu(c))

    def energy(self, c) -> float:
        F = float(self.disc.weights @ self.fe.f0(c)) + self.fe.kappa * self.disc.gradient_energy(c)
        if self.wall is not None:
            F += float(self.disc.wall_measure @ self.wall.fw(c))
        return F

    def mass(self, c) -> float:
        return float(self.disc.weights @ c)

    def inadmissible(self, c) -> str | None:
        """Why c cannot be continued from, or None. Comparisons are written so NaN fails them."""
        lo, hi = float(c.min()), float(c.max())
        if self.fe.singular:
            if not (lo > 0.0 and hi < 1.0):
                return f"c left (0, 1) (min {lo:.6g}, max {hi:.6g}); the log potential is singular there"
        else:
            span = 100 * (self.fe.c_beta - self.fe.c_alpha)
            if not (lo > self.fe.c_alpha - span and hi < self.fe.c_beta + span):
                return f"c blew up (min {lo:.6g}, max {hi:.6g})"
        return None


def implicit_inverse(disc: Discretization, r, h: float, M: float, S: float, kappa: float, alpha: float = 1.0,
                     approximate: bool = False):
    """(alpha - h M Lmu (S - kappa Lc))^-1 r by the method's resolvent: the implicit part of a step
    with f'' frozen at S, which every scheme here inverts (as its step, preconditioner or filter).
    ``approximate``: by the method's preconditioner where it has one (for use inside a Krylov method)."""
    solve = disc.approximate_solve if approximate else disc.solve
    return solve(h * M * S / alpha, h * M * kappa / alpha, r / alpha)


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


def relative_scale(c) -> float:
    """max|c - mean c|: errors are measured against the field's own variation, so that a small
    perturbation growing out of the linear instability is followed as closely as a separated field."""
    return max(float(np.abs(c - c.mean()).max()), 1e-12)
