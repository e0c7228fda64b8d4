"""``sphch plot RUN``: one run on one page — snapshots of c, Omega(t) both ways, F(t), the range
of c, and the contact angle against t on every wall side."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib import ticker
import numpy as np
import pandas as pd
import xarray as xr

from . import observables, page
from .dataset import load
from .scene import SIDES

SNAPSHOTS = 6


def snapshot_indices(n: int, count: int = SNAPSHOTS) -> list[int]:
    """Up to ``count`` output indices spread evenly from the first output to the last."""
    return sorted({round(i) for i in np.linspace(0, n - 1, min(count, n))}) if n else []


def snapshots(ds: xr.Dataset, label: str = "") -> str:
    idx = snapshot_indices(ds.sizes["time"])
    fig, axes = plt.subplots(1, max(len(idx), 1), figsize=(2.1 * max(len(idx), 1), 2.4), squeeze=False)
    for ax, k in zip(axes[0], idx):
        ds["c"].isel(time=k).plot.imshow(ax=ax, cmap=page.GRAY, vmin=0, vmax=1, add_colorbar=False)
        ax.set_title(f"{label}t = {float(ds.time[k]):.6g}", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("x", fontsize=8)
        ax.set_ylabel("y" if k == idx[0] else "", fontsize=8)
        ax.tick_params(labelsize=7)
    if not idx:
        axes[0, 0].text(0.5, 0.5, "no output", ha="center", va="center", transform=axes[0, 0].transAxes)
        axes[0, 0].set_axis_off()
    fig.tight_layout()
    return page.png(fig)


def short_log_labels(axis, limits) -> None:
    """Label a log axis that spans less than two decades with plain numbers at 1, 2 and 5 times
    powers of ten, or at 1-6 and 8 times them below one decade (here and on the study pages).

    matplotlib labels every minor tick of such an axis in scientific notation, and at these figure
    sizes the labels run into each other."""
    lo, hi = sorted(limits)
    if not (lo > 0 and hi / lo < 100):
        return
    shown = (1.0, 2.0, 5.0) if hi / lo >= 10 else (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)

    def label(v, _):
        mantissa = round(v / 10 ** math.floor(math.log10(v) + 1e-9), 6)
        return f"{v:g}" if mantissa in shown else ""

    axis.set_major_formatter(ticker.FuncFormatter(label))
    axis.set_minor_formatter(ticker.FuncFormatter(label))


def series_plot(lines: list[tuple[str, np.ndarray, np.ndarray]], ylabel: str, *, logx: bool = False,
                logy: bool = False, hlines: list[tuple[str, float]] = ()) -> str:
    """lines: (label, t, y); points that a log axis cannot show (<= 0, NaN) are left out."""
    fig, ax = plt.subplots(figsize=(6.2, 3.8))
    drawn = False
    for label, t, y in lines:
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        keep = np.isfinite(t) & np.isfinite(y) & ((t > 0) if logx else True) & ((y > 0) if logy else True)
        if keep.any():
            ax.plot(t[keep], y[keep], "o-", ms=3, lw=1.2, label=label)
            drawn = True
    for label, value in hlines:
        ax.axhline(value, color="k", ls="--", lw=1, label=label)
    if drawn and logx:
        ax.set_xscale("log")
        short_log_labels(ax.xaxis, ax.get_xlim())
    if drawn and logy:
        ax.set_yscale("log")
        short_log_labels(ax.yaxis, ax.get_ylim())
    if not drawn:
        ax.text(0.5, 0.5, "nothing to draw on these axes (no positive finite values)", ha="center",
                va="center", transform=ax.transAxes, fontsize=9)
    ax.set_xlabel("t")
    ax.set_ylabel(ylabel)
    if drawn or hlines:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return page.png(fig)


def wall_sides(ds: xr.Dataset) -> list[str]:
    return [s for s in SIDES if f"contact_angle_{s}" in ds]


def figures(ds: xr.Dataset) -> list[page.Figure]:
    t = ds.time.values
    out = [
        page.Figure("Snapshots of c", snapshots(ds), "c on the sampled grid at outputs spread over the run "
                    "(dark is c = 1)."),
        page.Figure("Interface size Omega(t)", series_plot(
            [("Canny", t, ds.omega_canny.values), ("c = 1/2 contour", t, ds.omega_contour.values)],
            "Omega", logx=True, logy=True), "Omega by Canny edge pixels and by the length of the c = 1/2 "
                                            "contour; zero (no interface yet) is not drawn on the log axes."),
        page.Figure("Free energy F(t)", series_plot([("F", t, ds.energy.values)], "F", logx=True),
                    "The total free energy; it must not rise."),
        page.Figure("Range of c", series_plot([("c_max", t, ds.c_max.values), ("c_min", t, ds.c_min.values)],
                                              "c", logx=True), "The extremes of c over the nodes at each output."),
    ]
    if np.isfinite(ds.length_sk.values).any():  # measured where the scene coarsens (sphch.observables)
        out.insert(2, page.Figure("Length scale l(t) of the structure factor", series_plot(
            [("2 pi / k_1", t, ds.length_sk.values)], "l", logx=True, logy=True),
            "l = 2 pi / k_1, k_1 the first moment of the circularly averaged structure factor (docs/metrics.md); "
            "coarsening grows it as t^(1/3)."))
    sides = wall_sides(ds)
    if sides:
        prescribed = _prescribed_angle(ds)
        out.append(page.Figure("Contact angle", series_plot(
            [(f"{s} wall", t, ds[f"contact_angle_{s}"].values) for s in sides], "angle (degrees, through c = 1)",
            logx=True, hlines=[("prescribed", prescribed)] if prescribed is not None else []),
            "The angle of the c = 1/2 contour fitted by a circle away from the wall (sphch.wetting); missing "
            "where no contour touches the wall."))
    return out


def _prescribed_angle(ds: xr.Dataset) -> float | None:
    wall = tomllib.loads(ds.attrs.get("scene", "")).get("wall", {})
    return wall.get("contact_angle")


def facts(ds: xr.Dataset) -> pd.DataFrame:
    a = ds.attrs
    rows = [("method", a.get("method")), ("status", a.get("status")), ("reason", a.get("reason") or "—"),
            ("outputs", ds.sizes["time"]), ("grid (ny, nx)", f"{ds.sizes['y']} x {ds.sizes['x']}"),
            ("steps (rejected)", f"{a.get('steps')} ({a.get('rejected_steps')})"),
            ("wall time (s)", a.get("wall_time_s")), ("mass drift", a.get("mass_drift")),
            ("energy increases", a.get("energy_increases"))]
    for key in observables.FITS:
        p = a.get(f"{key}.exponent", math.nan)
        rows.append((key, "—" if math.isnan(p) else f"{p:.4f} [{a.get(f'{key}.ci_low'):.4f}, "
                                                     f"{a.get(f'{key}.ci_high'):.4f}]"))
    for s in wall_sides(ds):
        rows.append((f"final contact angle, {s} wall", float(ds[f"contact_angle_{s}"].values[-1])
                     if ds.sizes["time"] else math.nan))
    return pd.DataFrame({"quantity": [r[0] for r in rows], "value": [str(r[1]) for r in rows]})


def plot_run(run: Path, out: Path | None = None) -> Path:
    run = Path(run)
    ds = load(run)
    out = Path(out) if out is not None else run / "plot.html"
    intro = [f"The run in {run}: {ds.attrs.get('method')}, {ds.attrs.get('status')}."]
    return page.write(out, f"sphch run {run.name}", intro, figures(ds),
                      [page.Table("Summary", facts(ds)), page.Table("Scene", _scene_table(ds))])


def _scene_table(ds: xr.Dataset) -> pd.DataFrame:
    scene = tomllib.loads(ds.attrs.get("scene", ""))
    return pd.DataFrame([{"key": f"{sec}.{k}", "value": str(v)} for sec, keys in scene.items() for k, v in keys.items()])
