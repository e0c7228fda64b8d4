"""The convergence study's solution level (studies/analyses/solution.py): its three errors against a
reference run, the mean over seeds and the time error a tight rerun gives it, and the orders.

Every expected value is a closed form: a Fourier mode and its scaled copy, crossings of straight lines,
errors that fall as h^2 exactly.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from studies import time_error
from studies.analyses import solution

SCENES = Path(__file__).resolve().parent.parent / "studies" / "scenes"
OPTS = {"solution_level": 0.5, "linear_time": 20.0, "energy_times": [60.0, 200.0]}
L = 16.0


def _mode(spacing: float):
    x = (np.arange(round(L / spacing)) + 0.5) * spacing
    X, Y = np.meshgrid(x, x)
    return x, np.sin(2 * np.pi * X / L) * np.cos(4 * np.pi * Y / L)


def _run(spacing=1.0, t_sep=44.0, F=(20.0, 15.0), gain=1.0, disorder=0.0, seed=1, group="solution-n"):
    """A finished run c = 0.4 + s(t)/2 mode(x, y) (gain times that at t = 20), s piecewise linear in time,
    0.5 + (t - t_sep)/20 between t_sep -+ 5, with F at the energy times; c_max and c_min from its nodes."""
    times = [20.0, t_sep - 5, t_sep + 5, 60.0, 200.0]
    spread = [0.01 * gain, 0.25, 0.75, 0.99, 0.99]
    energy = [30.0, 25.0, 24.0, F[0], F[1]]
    x, mode = _mode(spacing)
    c = np.array([0.4 + 0.5 * s * mode for s in spread])
    return SimpleNamespace(
        has_data=True, ok=True, pending=False, method="sph", status_text=lambda: "ok",
        labels={"group": group, "method": "sph", "sph.seed": seed},
        summary={"times": times, "c_max": list(c.max(axis=(1, 2))), "c_min": list(c.min(axis=(1, 2))),
                 "energy": energy},
        arrays={"times": np.array(times), "x": x, "y": x, "c": c},
        scene={"domain": {"size": [L, L], "spacing": spacing, "boundary": "periodic"},
               "sph": {"laplacian": "brookshaw", "disorder": disorder, "support_radius": 3.1},
               "time": {"tolerance": 1e-4}})


def _crossing(t_sep: float, spacing: float) -> float:
    """Where 0.5 + (t - t_sep)/20 times the mode's largest value on the grid reaches the level 0.5 / 2 each way."""
    m = np.abs(_mode(spacing)[1]).max()
    return t_sep + 20 * (0.5 / m - 0.5)


@pytest.fixture
def on_grid(monkeypatch):
    """The fake runs' nodes are their sample grid and their sampling the identity (as for fd, spectral and
    SPH on the lattice; the real discretization is taken in the last tests)."""
    def view(run):
        X, Y = np.meshgrid(run.arrays["x"], run.arrays["y"])
        return np.column_stack([X.ravel(), Y.ravel()]), lambda v: v.reshape(X.shape)

    monkeypatch.setattr(solution, "_view", view)


def test_the_three_errors_against_the_reference_are_their_closed_forms(on_grid):
    ref = _run(spacing=0.25)
    got = solution.errors(_run(spacing=1.0, t_sep=44.44, F=(20.2, 14.7), gain=1.03), ref, OPTS)
    # both crossings seen at the run's nodes, where the mode peaks at about 0.906 of its maximum
    want = (_crossing(44.44, 1.0) - _crossing(44.0, 1.0)) / _crossing(44.0, 1.0)
    assert got["separation"] == pytest.approx(want, rel=1e-3)
    assert got["energy"] == pytest.approx(max(0.2 / 20.0, 0.3 / 15.0), rel=1e-9)
    # the same mode 3 % larger: ||0.03 u|| / ||u||, the reference brought to the coarse grid by its spline
    assert got["field"] == pytest.approx(0.03, abs=1e-5)
    same = solution.errors(_run(spacing=1.0), ref, OPTS)
    assert same["separation"] < 1e-5 and same["energy"] == 0 and same["field"] < 1e-4


def test_the_reference_separation_is_seen_through_the_runs_nodes(on_grid):
    # the same field sampled coarser peaks lower and crosses later: against the reference's own nodes a
    # perfect coarse run would read an error of about 0.4 %
    ref, run = _run(spacing=0.25), _run(spacing=1.0)
    own = (_crossing(44.0, 1.0) - _crossing(44.0, 0.25)) / _crossing(44.0, 0.25)
    assert own > 3e-3
    # the reference reaches the run's nodes by its cubic spline, exact to a few 1e-6
    assert solution.reference_separation(ref, run, 0.5) == pytest.approx(_crossing(44.0, 1.0), rel=1e-5)


def test_the_reference_separation_reads_the_outputs_up_to_its_first_crossing(on_grid):
    """Stopping at the first output at the level gives the crossing of the whole series: s m (the spread at
    the run's nodes) is linear from 0.25 m to 0.75 m between t_sep -+ 5, so a level l crosses at
    t_sep + 20 (l / m - 0.5); at l = 0.3 an output (0.23) lies above half the level but below it."""
    ref, run = _run(spacing=0.25), _run(spacing=1.0)
    m = np.abs(_mode(1.0)[1]).max()
    for level in (0.3, 0.5, 0.6):
        want = 44.0 + 20 * (level / m - 0.5)
        assert solution.reference_separation(ref, run, level) == pytest.approx(want, rel=1e-5)
    assert math.isnan(solution.reference_separation(ref, run, 0.995))  # never reached


def test_a_run_without_the_linear_time_has_no_field_error(on_grid):
    ref = _run(spacing=0.25)
    got = solution.errors(_run(), ref, dict(OPTS, linear_time=21.0))
    assert math.isnan(got["field"]) and got["separation"] < 1e-5


class _Results:
    def __init__(self, runs, reruns):
        self.runs, self._reruns = runs, reruns

    def rerun(self, run):
        return self._reruns.get(id(run))

    def select(self, **labels):
        return [r for r in self.runs if all(r.labels.get(k) == v for k, v in labels.items())]


def test_a_mean_over_seeds_takes_its_time_error_from_the_member_with_a_rerun(on_grid):
    ref = _run(spacing=0.25, group="solution-reference")
    base = _crossing(44.0, 1.0)
    a = _run(t_sep=44.0 + 0.01 * base, seed=1)           # separation error 0.01
    b = _run(t_sep=44.0 + 0.02 * base, seed=2)           # 0.02
    tight_a = _run(t_sep=44.0 + 0.011 * base, seed=1)    # its rerun at a quarter of the tolerance: 0.011
    tight_a.labels[time_error.LABEL] = 0.25
    results = _Results([ref, a, b], {id(a): tight_a})
    s = solution.Series("disorder", "sph", "brookshaw", 0.1, (a, b))
    (point,) = solution._points(results, s, ref, OPTS, solution._n)
    assert point["seeds"] == 2 and point["separation"] == pytest.approx(0.015, rel=1e-3)
    # the difference 0.001, extrapolated for the rerun's own time error
    assert point["separation_shift"] == pytest.approx(0.001 / (1 - 0.25 ** time_error.SLOPE_MIN), rel=1e-3)
    # without any rerun a series carries no time error at all (the study did not ask for one)
    (bare,) = solution._points(_Results([ref, a, b], {}), s, ref, OPTS, solution._n)
    assert bare["separation_shift"] is None


def test_the_section_fits_second_order_where_the_errors_fall_as_h_squared(on_grid):
    ref = _run(spacing=0.125, group="solution-reference")
    runs = [_run(spacing=h, t_sep=44.0 + 0.01 * h * h * _crossing(44.0, h), F=(20.0 * (1 + 0.01 * h * h), 15.0),
                 gain=1 + 0.1 * h * h) for h in (1.0, 0.5, 0.25)]
    rows = []
    section, said = solution.section(_Results([ref, *runs], {}), OPTS, 0.1, rows)
    got = {r["quantity"]: r["value"] for r in rows}
    assert got["solution_order_separation"] == pytest.approx(2.0, abs=1e-2)
    assert got["solution_order_energy"] == pytest.approx(2.0, abs=1e-6)
    assert got["solution_order_field"] == pytest.approx(2.0, abs=2e-3)  # the spline's own error is below 1e-5
    assert got["solution_error_separation"] == pytest.approx(0.01 * 0.25 ** 2, rel=1e-3)
    assert section is not None and "order 2.00" in said[-1].text


def test_a_run_that_did_not_finish_is_named_in_its_rows_not_drawn_as_a_number(on_grid):
    ref = _run(spacing=0.125, group="solution-reference")
    runs = [_run(spacing=h) for h in (1.0, 0.5)]
    bad = _run(spacing=0.25)
    bad.ok = bad.has_data = False
    bad.status_text = lambda: "diverged at t = 3: c left (0, 1)"
    rows = []
    solution.section(_Results([ref, *runs, bad], {}), OPTS, 0.1, rows)
    finest = next(r for r in rows if r["quantity"] == "solution_error_field")
    assert math.isnan(finest["value"]) and "64 per side: diverged at t = 3" in finest["note"]


def test_the_lead_conclusion_says_which_measure_converges_at_which_disorder(on_grid):
    ref = _run(spacing=0.125, group="solution-reference")
    falling = [_run(spacing=h, t_sep=44.0 + 0.01 * h * _crossing(44.0, h), disorder=0.1, group="solution-disorder",
                    F=(20.0 * (1 + 0.01 * h), 15.0), gain=1 + 0.1 * h) for h in (1.0, 0.5, 0.25)]
    flat = [_run(spacing=h, t_sep=44.0 + 0.01 * _crossing(44.0, h), disorder=0.25, group="solution-disorder",
                 F=(20.0 * (1 + 0.01 * h), 15.0), gain=1 + 0.1 * h) for h in (1.0, 0.5, 0.25)]
    _, said = solution.section(_Results([ref, *falling, *flat], {}), OPTS, 0.1, [])
    lead = said[0].text
    assert "the separation time converges at +-0.1 L0 and not at +-0.25 L0" in lead
    assert "the energy F at fixed times converges (order 1.00 at +-0.1 L0, 1.00 at +-0.25 L0)" in lead
    assert "holds for the energy F at fixed times, the linear-regime field and the separation time (up to +-0.1 L0)" in lead


@pytest.mark.parametrize("method,overrides,sampling", [
    ("sph", {"sph.disorder": 0.25}, 0.02),  # Shepard's interpolant from disordered particles
    ("fem", {}, 0.01),                      # P1 from the vertices to the cell centres
    ("fd", {}, 0.0),                        # nodes on the sample grid: the identity
], ids=["sph-disordered", "fem", "fd"])
def test_the_reference_goes_through_the_runs_own_nodes_and_sampling(method, overrides, sampling):
    # a run whose nodes hold the exact field: its sampled field is sample(c(x_nodes)), which differs from c
    # on the grid by the sampling's own error; the reference seen the same way gives 0, the reference on
    # the grid would charge the sampling to the run
    from sphch import scene as scenes
    from sphch.methods import get

    sc = scenes.load(SCENES / "paper_periodic.toml", {"domain.size": [16, 16], **overrides})
    disc = get(method).discretize(sc)
    x, mode = _mode(1.0)
    X, Y = disc.points[:, 0], disc.points[:, 1]
    exact = 0.4 + 0.005 * np.sin(2 * np.pi * X / L) * np.cos(4 * np.pi * Y / L)
    run = _run(spacing=1.0)
    run.method, run.scene = method, sc.data
    run.arrays = {"times": np.array([20.0]), "x": x, "y": x, "c": disc.sample(exact)[None]}
    ref = _run(spacing=0.125)
    assert solution.field_error(run, ref, 20.0) < 1e-4
    on_grid = np.linalg.norm(run.arrays["c"][0] - (0.4 + 0.005 * mode)) / np.linalg.norm(0.005 * mode)
    assert on_grid > sampling if sampling else on_grid < 1e-12
