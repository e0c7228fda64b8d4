"""Time schemes shared by every method, written once on the Discretization contract (docs/schemes.md).

- ``implicit`` (the default): variable-step BDF2 with all of mu at the new level, Newton-GMRES
  preconditioned by the method's resolvent, and an error estimate from the step's own
  truncation error (no extra nonlinear solve);
- ``convex-splitting``: the same BDF2 with the log (or quartic) part and the gradient term
  implicit and the concave part implicit as far as the step stays convex, with an optional
  Douglas-Dupont term; ``convex-splitting-euler``, its first-order sibling (all in ``convex``).
- ``semi-implicit``, ``semi-implicit-euler``: the linearly stabilised BDF2 and Euler, with
  step doubling and a measured stabilisation lag (``stabilised``).
- ``explicit-euler``: the seed's scheme at a fixed dt (``explicit``).

A run that leaves the admissible range, or goes non-finite, ends with status
``diverged`` at the time it happened; outputs before that are kept, none after.
"""

from __future__ import annotations

import numpy as np

from ..discretization import Discretization
from ..thermo import FreeEnergy, WallLaw
from .control import LADDER, adaptive
from .convex import ConvexBDF2, ConvexEuler, ImplicitBDF2
from .explicit import explicit_euler
from .model import ENERGY_RTOL, Model, Trajectory, output_times, record
from .stabilised import BDF2Stepper, EulerStepper

CONVEX = {"implicit": ImplicitBDF2, "convex-splitting": ConvexBDF2, "convex-splitting-euler": ConvexEuler}
STABILISED = {"semi-implicit": BDF2Stepper, "semi-implicit-euler": EulerStepper}
SCHEMES = ("implicit", "convex-splitting", "convex-splitting-euler", "semi-implicit", "semi-implicit-euler",
           "explicit-euler")


def integrate(disc: Discretization, fe: FreeEnergy, wall: WallLaw | None, c0, times,
              scheme: dict, progress: bool | None = None) -> Trajectory:
    """Run the scheme named in the scene's [time] table from nodal c0 through ``times``."""
    model = Model(disc, fe, wall)
    why = model.inadmissible(c0)
    if why:
        traj = Trajectory()
        traj.fail(0.0, "initial field: " + why)
        return traj
    c0 = np.array(c0, dtype=float)
    name = scheme["scheme"]
    if name == "explicit-euler":
        return explicit_euler(model, c0, times, scheme["dt"], progress)
    traj = Trajectory()
    tol = scheme["tolerance"]
    common = dict(dt0=scheme["dt"], tolerance=tol, dt_min=scheme["dt_min"], dt_max=scheme["dt_max"],
                  max_steps=scheme["max_steps"] or None, progress=progress)
    if name in CONVEX:
        A = None if scheme.get("douglas_dupont", 0.0) == "auto" else float(scheme.get("douglas_dupont", 0.0))
        stepper = CONVEX[name](model, traj, tol, A)
        return adaptive(model, stepper, traj, c0, times, energy_check=False, round_nearest=True, **common)
    S = None if scheme["stabilization"] == "auto" else float(scheme["stabilization"])
    stepper = STABILISED[name](model, traj, tol, S)
    lag = scheme.get("lag_limit", 1.0)
    return adaptive(model, stepper, traj, c0, times, energy_check=scheme["energy_check"],
                    lag_limit=None if lag == 0 else lag, **common)


__all__ = ["integrate", "SCHEMES", "Trajectory", "Model", "record", "output_times", "ENERGY_RTOL", "LADDER"]
