"""Which measurements a scene calls for, and taking them on a run's sampled fields.

- ``interface``: Omega by the length of the c = 1/2 contour at every output, for every scene
  (an interface, or its absence, is what every comparison of runs starts from);
- ``coarsening``: Omega by Canny edges (the seed's measure), the structure factor's length
  2 pi / k_1, and the power-law fits of all three, for scenes that start from noise: spinodal
  decomposition is what coarsens;
- ``contact_angle``: the angle on each wall side at every output, for scenes with walls;
- ``shape``: the equilibrium shape of the final field, layers or disc, for scenes with free
  surfaces on every side (where seed eqs. 29-30 predict which).

A measurement a scene does not call for is left out of the summary, and ``observables`` lists
those that were taken (docs/metrics.md).
"""

from __future__ import annotations

from . import metrics, wetting
from .scene import Scene

ALL = ("interface", "coarsening", "contact_angle", "shape")
# the power-law fits the coarsening observable adds to a summary
FITS = ("exponent_canny", "exponent_contour", "exponent_length")


def called_for(scene: Scene) -> tuple[str, ...]:
    wanted = {"interface"}
    if scene["initial"]["kind"] == "noise":
        wanted.add("coarsening")
    if scene.has_wall:
        wanted.add("contact_angle")
    if set(scene.boundary.values()) == {"free"}:
        wanted.add("shape")
    return tuple(o for o in ALL if o in wanted)


def measure(scene: Scene, times: list, fields: list, window: tuple[float, float]) -> dict:
    """The summary entries of the observables ``scene`` calls for, on ``fields`` at ``times``."""
    s, per = scene.sample_spacing, scene.periodic
    wanted = called_for(scene)
    out: dict = {"observables": list(wanted)}
    out["omega_contour"] = [metrics.omega_contour(f, s, per) for f in fields]
    if "coarsening" in wanted:
        out["omega_canny"] = [metrics.omega_canny(f, s, per) for f in fields]
        out["exponent_canny"] = metrics.power_law(times, out["omega_canny"], window)
        out["exponent_contour"] = metrics.power_law(times, out["omega_contour"], window)
        out["length_sk"] = [metrics.structure_length(f, s, per) for f in fields]
        out["exponent_length"] = metrics.power_law(times, out["length_sk"], window)
    if "contact_angle" in wanted:
        out["contact_angle"] = wetting.wall_angles(fields, s, per, scene.boundary)
    if "shape" in wanted:
        out["shape"] = metrics.interface_shape(fields[-1], s, per) if len(fields) else None
    return out
