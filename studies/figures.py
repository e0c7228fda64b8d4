"""Figure helpers shared by the analyses: matplotlib on the Agg backend, inlined as base64 PNG."""

from __future__ import annotations

import base64
import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - the backend is chosen first
import numpy as np  # noqa: E402

from .results import Run  # noqa: E402

DPI = 90
GRAY = "gray_r"  # dark is c = 1, as in the seed's figures


def png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def nearest(times, t: float) -> int | None:
    """Index of the output time closest to t (relative 2 %), or None."""
    times = np.asarray(times, dtype=float)
    if times.size == 0:
        return None
    i = int(np.argmin(np.abs(times - t)))
    return i if abs(times[i] - t) <= 0.02 * max(t, 1.0) else None


def snapshot_grid(rows: list[tuple[str, Run]], times: list[float]) -> tuple[str, list[dict]]:
    """Fields of each run at each time (or its status where there is none); the figure and its rows.

    ``times`` may end with ``math.inf`` for "the final state".
    """
    ncol = len(times)
    fig, axes = plt.subplots(len(rows), ncol, figsize=(1.9 * ncol, 1.9 * len(rows)), squeeze=False)
    data = []
    for i, (label, run) in enumerate(rows):
        ts = run.summary.get("times", [])
        c = run.arrays.get("c") if run.has_data else None
        for j, t in enumerate(times):
            ax = axes[i, j]
            ax.set_xticks([])
            ax.set_yticks([])
            k = (len(ts) - 1 if ts else None) if math.isinf(t) else nearest(ts, t)
            if c is not None and k is not None and k < len(c):
                ax.imshow(c[k], origin="lower", cmap=GRAY, vmin=0, vmax=1, interpolation="nearest")
                shown = ts[k]
                data.append({"run": label, "t": shown, "c_min": float(c[k].min()), "c_max": float(c[k].max()),
                             "c_mean": float(c[k].mean())})
            else:
                ax.text(0.5, 0.5, wrap(run.status_text() if not run.ok else "no output here"),
                        ha="center", va="center", fontsize=6, transform=ax.transAxes)
                shown = t
                data.append({"run": label, "t": t, "c_min": math.nan, "c_max": math.nan, "c_mean": math.nan,
                             "note": run.status_text()})
            if i == 0:
                ax.set_title("end" if math.isinf(t) else f"t = {shown:g}", fontsize=8)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
    fig.tight_layout()
    return png(fig), data


def final_field(ax, run: Run, caption: str | None = None) -> None:
    """The run's last field on ``ax`` (``caption`` under it), or its status where it has none."""
    ax.set_xticks([])
    ax.set_yticks([])
    if run.has_data and len(run.arrays.get("c", [])):
        ax.imshow(run.arrays["c"][-1], origin="lower", cmap=GRAY, vmin=0, vmax=1)
        if caption:
            ax.set_xlabel(caption, fontsize=7)
    else:
        ax.text(0.5, 0.5, wrap(run.status_text(), 18), ha="center", va="center", fontsize=5,
                transform=ax.transAxes)


def wrap(text: str, width: int = 28, lines: int = 5) -> str:
    words, out, cur = text.split(), [], ""
    for w in words:
        if len(cur) + len(w) + 1 > width:
            out.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}".strip()
    out.append(cur)
    return "\n".join(out[:lines]) + ("…" if len(out) > lines else "")


def line_plot(series: list[dict], *, xlabel: str, ylabel: str, logx=False, logy=False, title: str = "",
              lines: list[dict] = (), notes: list[str] = ()) -> str:
    """series: {label, x, y, [style]}; lines: {label, x, y, style} reference lines; notes: text in a corner."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for s in series:
        x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
        keep = np.isfinite(x) & np.isfinite(y) & ((x > 0) if logx else True) & ((y > 0) if logy else True)
        if keep.any():
            ax.plot(x[keep], y[keep], s.get("style", "o-"), label=s["label"], ms=3.5, lw=1.2)
            if "band" in s:
                lo, hi = (np.asarray(b, dtype=float)[keep] for b in s["band"])
                ax.fill_between(x[keep], lo, hi, alpha=0.2)
    for ln in lines:
        ax.plot(ln["x"], ln["y"], ln.get("style", "k--"), label=ln["label"], lw=1)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    if notes:
        ax.text(0.01, 0.01, "\n".join(notes), transform=ax.transAxes, fontsize=7, va="bottom", color="0.3")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return png(fig)
