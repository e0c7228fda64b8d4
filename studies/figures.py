"""Figure helpers shared by the analyses: matplotlib on the Agg backend, inlined as base64 PNG.

The layout rules every figure follows live here: legends outside the data, every row and column of
a grid labelled, a cell without a run saying so, failure reasons in full (wrapped, never cut), and
curves that coincide named as such in the legend. ``INSPECTORS`` lets a test look at every figure
before it is rendered.
"""

from __future__ import annotations

import base64
import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - the backend is chosen first
import numpy as np  # noqa: E402

from sphch.plot import short_log_labels  # noqa: E402

from .results import Run  # noqa: E402

DPI = 90
GRAY = "gray_r"  # dark is c = 1, as in the seed's figures
NOTE_WIDTH = 110  # characters of a 7 pt note line across a 6.4 in figure
INSPECTORS: list = []  # callables fig -> None, run on every figure before it is rendered (tests)
COINCIDE_RTOL = 1e-9  # two curves closer than this everywhere are drawn one over the other


def png(fig) -> str:
    for inspect in INSPECTORS:
        inspect(fig)
    buf = io.BytesIO()
    # the layout keeps every text inside the figure (figcheck checks it), so the figure is saved as laid
    # out: bbox_inches="tight" would draw it once more to measure what it holds
    fig.savefig(buf, format="png", dpi=DPI)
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
                cell_text(ax, run.status_text() if not run.ok else "no output here")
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
        cell_text(ax, run.status_text())


def no_run(ax) -> None:
    """A grid cell of a combination the study does not run."""
    ax.set_xticks([])
    ax.set_yticks([])
    ax.text(0.5, 0.5, "no run", ha="center", va="center", fontsize=7, color="0.4", transform=ax.transAxes)


def label_grid(axes, rows: list[str], columns: list[str], filled: set[tuple[int, int]], row_size: float = 7) -> None:
    """Label every row (left column) and column (top row) of a grid; a cell not in ``filled`` says "no run"."""
    for i, row in enumerate(rows):
        for j, col in enumerate(columns):
            ax = axes[i, j]
            if (i, j) not in filled:
                no_run(ax)
            if i == 0:
                ax.set_title(col, fontsize=7)
            if j == 0:
                ax.set_ylabel(row, fontsize=row_size)


def cell_text(ax, text: str) -> None:
    """A status in a grid cell, in full: wrapped to the cell and shrunk until it fits inside it."""
    fig = ax.figure
    box = ax.get_position()  # in figure fractions; layout shrinks it a little, hence the margins below
    width_pt = 0.9 * box.width * fig.get_figwidth() * 72
    height_pt = 0.85 * box.height * fig.get_figheight() * 72
    for size in (6, 5, 4, 3):
        chars = max(8, int(width_pt / (0.6 * size)))  # a character is at most about 0.6 em wide
        lines = wrap(text, chars)
        if (lines.count("\n") + 1) * 1.25 * size <= height_pt:
            break
    ax.text(0.5, 0.5, lines, ha="center", va="center", fontsize=size, transform=ax.transAxes)


def wrap(text: str, width: int = 28) -> str:
    """``text`` broken into lines of at most ``width`` characters (a longer word is split); nothing is dropped."""
    out, cur = [], ""
    for w in text.split():
        while len(w) > width:
            if cur:
                out.append(cur)
                cur = ""
            out.append(w[:width])
            w = w[width:]
        if cur and len(cur) + len(w) + 1 > width:
            out.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}".strip()
    out.append(cur)
    return "\n".join(out)


def coinciding(series: list[dict], rtol: float = COINCIDE_RTOL) -> dict[str, str]:
    """For each series drawn exactly over an earlier one (same x, y within rtol everywhere): that one's label."""
    out = {}
    for i, s in enumerate(series):
        x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
        if not np.isfinite(y).any():
            continue
        for t in series[:i]:
            u, v = np.asarray(t["x"], dtype=float), np.asarray(t["y"], dtype=float)
            if u.shape == x.shape and np.array_equal(u, x) and np.array_equal(np.isfinite(v), np.isfinite(y)) \
                    and np.allclose(v[np.isfinite(v)], y[np.isfinite(y)], rtol=rtol, atol=0):
                out[s["label"]] = out.get(t["label"], t["label"])
                break
    return out


def line_plot(series: list[dict], *, xlabel: str, ylabel: str, logx=False, logy=False, title: str = "",
              lines: list[dict] = (), notes: list[str] = ()) -> str:
    """series: {label, x, y, [style], [band = (lo, hi)], [yerr = half-widths]}; lines: {label, x, y, style} reference lines; notes: lines of text
    under the plot, in full.

    The legend sits to the right of the axes, outside the data; a series that lies exactly on an
    earlier one is drawn dashed and says so in its label.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    same = coinciding(series)
    for s in series:
        x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
        keep = np.isfinite(x) & np.isfinite(y) & ((x > 0) if logx else True) & ((y > 0) if logy else True)
        if keep.any():
            name, style = s["label"], s.get("style", "o-")
            if name in same:
                name, style = f"{name} (coincides with {same[name]})", "x--"
            ax.plot(x[keep], y[keep], style, label=name, ms=3.5, lw=1.2)
            if "band" in s:
                lo, hi = (np.asarray(b, dtype=float)[keep] for b in s["band"])
                ax.fill_between(x[keep], lo, hi, alpha=0.2, color=ax.get_lines()[-1].get_color())
            if "yerr" in s:
                err = np.nan_to_num(np.asarray(s["yerr"], dtype=float)[keep], nan=0.0)
                # on a log axis a bar reaching zero or below is drawn down to a thousandth of the value
                low = np.minimum(err, 0.999 * y[keep]) if logy else err
                ax.errorbar(x[keep], y[keep], yerr=[low, err], fmt="none", ecolor=ax.get_lines()[-1].get_color(),
                            elinewidth=0.8, capsize=2)
    for ln in lines:
        ax.plot(ln["x"], ln["y"], ln.get("style", "k--"), label=ln["label"], lw=1)
    if logx:
        ax.set_xscale("log")
        short_log_labels(ax.xaxis, ax.get_xlim())
    if logy:
        ax.set_yscale("log")
        short_log_labels(ax.yaxis, ax.get_ylim())
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    if notes:
        # under the axes, where constrained layout keeps room for it: never over the data, never cut
        fig.supxlabel("\n".join(wrap(n, NOTE_WIDTH) for n in notes), fontsize=7, color="0.3", x=0.01, ha="left")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside right upper", fontsize=7, ncols=1 if len(handles) <= 18 else 2)
    ax.grid(True, which="both", alpha=0.3)
    if not any(ax.get_lines()):
        # an axes without a curve still says why: nothing to draw is a result, not a blank
        ax.text(0.5, 0.5, "no data to draw", ha="center", va="center", transform=ax.transAxes, color="0.4")
    return png(fig)
