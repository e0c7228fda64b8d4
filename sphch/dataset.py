"""A result directory of ``sphch run`` as an xarray Dataset (``sphch.load``).

``c`` over (time, y, x) with the output times and the cell centres as coordinates; the
per-output scalars of the summary (energy, mass, c_min, c_max, omega_canny, omega_contour,
length_sk, and contact_angle_SIDE for each wall side) as variables on ``time``; the summary's other
scalars as attributes, a table's entries flattened to ``table.key`` (``exponent_canny.exponent``),
and the resolved scene as TOML text in ``attrs["scene"]``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from .run import read_result
from .scene import to_toml

SERIES = ("energy", "mass", "c_min", "c_max", "omega_canny", "omega_contour", "length_sk")
SCALARS = (str, int, float, bool)


class ResultError(ValueError):
    """A directory that does not hold a complete result of ``sphch run``."""


def load(path: str | Path) -> xr.Dataset:
    path = Path(path)
    got = read_result(path)
    if got is None:
        raise ResultError(f"{str(path)!r}: not a complete result of `sphch run` (allowed is a directory "
                          f"with summary.json and the fields.npz it names)")
    summary, fields = got
    times = np.asarray(fields["times"], dtype=float)
    data = {"c": (("time", "y", "x"), np.asarray(fields["c"], dtype=float))}
    for name in SERIES:
        data[name] = ("time", _series(summary.get(name, []), len(times)))
    for side, angles in (summary.get("contact_angle") or {}).items():
        data[f"contact_angle_{side}"] = ("time", _series(angles, len(times)))
    ds = xr.Dataset(data, coords={"time": times, "y": np.asarray(fields["y"]), "x": np.asarray(fields["x"])},
                    attrs=attributes(summary))
    ds["c"].attrs["long_name"] = "concentration"
    return ds


def _series(values, n: int) -> np.ndarray:
    # a run that fails between outputs may leave a series shorter than its fields
    out = np.full(n, math.nan)
    v = np.asarray(values, dtype=float)[:n]
    out[:len(v)] = v
    return out


def attributes(summary: dict) -> dict:
    attrs = {}
    for key, value in summary.items():
        if key in SERIES or key in ("times", "contact_angle", "scene"):
            continue
        if isinstance(value, SCALARS):
            attrs[key] = value
        elif isinstance(value, dict):
            attrs.update({f"{key}.{k}": v for k, v in value.items() if isinstance(v, SCALARS)})
    if "scene" in summary:
        attrs["scene"] = to_toml(summary["scene"])
    return attrs
