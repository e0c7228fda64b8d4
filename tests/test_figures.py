"""Every figure the analyses build, inspected as a reviewer would (studies.figcheck): axes with
something drawn and labelled, every grid row and column labelled, no text past the figure's
edge, no legend over the data; and the checker itself catches each of those faults."""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from studies import figcheck, figures
from studies import spec as specs

plt = figures.plt


def test_every_figure_of_every_reduced_study_passes_inspection(reduced, capsys):
    """The check as `python -m studies.figcheck REPORTS --reduced` runs it on a report folder."""
    out, _ = reduced
    assert figcheck.main([str(out), "--reduced"]) == 0
    printed = capsys.readouterr().out
    for p in specs.shipped():
        name = specs.load(p, reduced=True).name
        counts = re.search(rf"^{re.escape(name)}: (\d+) figures, (\d+) problems$", printed, re.M)
        assert counts and int(counts[1]) >= 1 and counts[2] == "0", (name, printed)


def _good():
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.plot([1, 2, 3], [1, 4, 9], label="a")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return fig, ax


def test_a_labelled_figure_passes_and_each_fault_is_caught():
    fig, _ = _good()
    assert figcheck.problems(fig) == []

    fig, ax = _good()
    ax.set_ylabel("")
    assert any("without a label" in p for p in figcheck.problems(fig))

    fig, ax = plt.subplots()
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    assert any("nothing drawn" in p for p in figcheck.problems(fig))

    fig, ax = _good()
    fig.text(0.9, 0.5, "a failure reason far too long to fit in what is left of the figure")
    assert any("past the figure's edge" in p for p in figcheck.problems(fig))

    fig, ax = _good()
    for i in range(16):
        ax.plot([1, 3], [i, i], label=f"series number {i}")
    ax.legend(loc="center", fontsize=9)
    assert any("legend covers" in p for p in figcheck.problems(fig))


def test_a_grid_row_or_column_without_a_label_is_caught():
    fig, axes = plt.subplots(2, 2, squeeze=False)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
        ax.imshow(np.zeros((4, 4)))
    axes[0, 0].set_title("col 0")
    axes[0, 0].set_ylabel("row 0")
    axes[1, 0].set_ylabel("row 1")
    got = figcheck.problems(fig)
    assert got == ["grid column 1 has no label"] * 2, got


def test_line_plot_keeps_a_long_legend_and_long_notes_off_the_data():
    series = [{"label": f"method {i}, scheme semi-implicit", "x": [1, 2, 4], "y": [i + 1, i + 2, i + 4]}
              for i in range(16)]
    reason = "failed: " + " ".join(f"word{i}" for i in range(80))
    with figcheck.inspecting() as found:
        figures.line_plot(series, xlabel="x", ylabel="y", logx=True, notes=[reason])
    assert found == [(0, [])]


def test_coinciding_curves_are_named_in_the_legend():
    a = {"label": "fd", "x": [1, 2], "y": [0.1, 0.025]}
    b = {"label": "fem", "x": [1, 2], "y": [0.1 * (1 + 1e-12), 0.025]}
    c = {"label": "sph", "x": [1, 2], "y": [0.1, 0.03]}
    assert figures.coinciding([a, b, c]) == {"fem": "fd"}
    labels = []
    figures.INSPECTORS.append(lambda fig: labels.extend(t.get_text() for t in fig.legends[0].get_texts()))
    try:
        figures.line_plot([a, b, c], xlabel="x", ylabel="y")
    finally:
        figures.INSPECTORS.pop()
    assert labels == ["fd", "fem (coincides with fd)", "sph"]


def test_a_failure_reason_is_shown_in_full_inside_its_cell():
    reason = "failed: GMRES did not converge in 500 iterations (residual 3.2e-04 > 1e-08) at t = 12.5"
    fig, axes = plt.subplots(1, 3, figsize=(5.7, 1.9), squeeze=False)
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
        figures.cell_text(ax, reason)
        ax.set_title("t")
    axes[0, 0].set_ylabel("run")
    fig.tight_layout()
    shown = axes[0, 1].texts[0].get_text()
    assert shown.split() == reason.split()
    assert figcheck.problems(fig) == []
    # the same reason at a fixed size overflows its cell, and the checker says so
    axes[0, 2].texts[0].set_fontsize(16)
    assert any("spills out of its cell" in p for p in figcheck.problems(fig))


def _run(status="ok", reason="", c=None):
    r = SimpleNamespace(summary={"times": [0.0, 10.0] if c is not None else [], "status": status},
                        arrays={"c": c} if c is not None else {}, has_data=c is not None, ok=status == "ok",
                        pending=False)
    r.status_text = lambda: "ok" if r.ok else f"failed: {reason}"
    return r


def test_a_snapshot_grid_shows_a_failed_run_with_its_whole_reason():
    reason = ("ArithmeticError: the trial step left (0, 1) at every retry down to time.dt_min = 1e-09 "
              "after 4096 rejected steps; the last attempted step was 3.1e-09 at t = 12.5")
    good = _run(c=np.full((2, 8, 8), 0.5))
    bad = _run("failed", reason)
    with figcheck.inspecting() as found:
        figures.snapshot_grid([("fd", good), ("sph disorder=0.45", bad)], [0.0, 10.0, math.inf])
    assert found == [(0, [])]
    fig, axes = plt.subplots(1, 1)
    figures.final_field(axes, bad)
    assert axes.texts[0].get_text().split() == f"failed: {reason}".split()


def test_wrap_drops_nothing():
    text = "a " * 30 + "averyveryverylongwordthatcannotfit end"
    lines = figures.wrap(text, 12).split("\n")
    assert all(len(x) <= 12 for x in lines)
    assert "".join(lines).replace(" ", "") == text.replace(" ", "")


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_a_grid_labels_every_row_and_column_and_marks_a_cell_without_a_run():
    fig, axes = plt.subplots(2, 3, squeeze=False)
    filled = {(0, 0), (0, 1), (0, 2), (1, 1)}  # the second row starts later, as the paper law does
    for i, j in filled:
        axes[i, j].set_xticks([])
        axes[i, j].set_yticks([])
        axes[i, j].imshow(np.zeros((4, 4)))
    figures.label_grid(axes, ["sph\ncubic law", "fd\npaper law"], ["a = 0", "a = 60", "a = 180"], filled)
    fig.tight_layout()
    assert figcheck.problems(fig) == []
    assert axes[1, 0].get_ylabel() == "fd\npaper law" and [t.get_text() for t in axes[1, 2].texts] == ["no run"]
