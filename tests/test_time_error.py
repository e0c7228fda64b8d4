"""The time error of a compared quantity (studies/time_error.py): tight reruns added by the spec, each
compared quantity measured against them, and a quantity whose time error is not below a third of it
marked time-dominated, on the page and by its gate."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from sphch.scene import SceneError
from studies import gates as gate_eval
from studies import spec as specs
from studies import time_error
from studies.analyses import coarsening
from studies.analyses.common import distance_time_error
from studies.page import quantities
from studies.spec import Gate

from .conftest import write_spec

TIMES = [0.0, 100.0, 200.0, 300.0, 400.0]
# a rerun at a tenth keeps 0.1^p of the run's time error: its difference is divided by 1 - 0.1^p
AT_A_TENTH = 1.0 / (1.0 - 0.1 ** time_error.SLOPE_MIN)
REF_OMEGA = np.array([0.0, 400.0, 300.0, 250.0, 200.0])


def fake_run(method, omega, **labels):
    """A run with only what the epsilon section reads: labels, status and the two Omega series."""
    summary = {"status": "ok", "times": TIMES, "omega_contour": list(omega), "omega_canny": list(omega)}
    return SimpleNamespace(labels={"group": "g", "method": method, "scene": "paper_periodic", **labels},
                           method=method, summary=summary, task=SimpleNamespace(key=f"{method}{labels}"), ok=True,
                           pending=False, has_data=True, status_text=lambda: "ok")


def fake_results(rel: float, tight_rel: float):
    """spectral a relative ``rel`` off fd, and its tight rerun ``tight_rel`` off fd's tight rerun (fd's
    tight rerun is fd itself): the time error of max epsilon is |rel^2 - tight_rel^2|."""
    fd, spectral = fake_run("fd", REF_OMEGA), fake_run("spectral", REF_OMEGA * (1 + rel))
    tight = {id(fd): fake_run("fd", REF_OMEGA, time_rerun=0.1),
             id(spectral): fake_run("spectral", REF_OMEGA * (1 + tight_rel), time_rerun=0.1)}
    return SimpleNamespace(runs=[fd, spectral], rerun=lambda r: tight.get(id(r)))


GATE = Gate("max epsilon against fd, spectral", "accuracy", "max_epsilon_contour", {"method": "spectral"}, "max",
            "<=", 0.05, None, ("reduced", "full", "large"))


def epsilon_page(rel, tight_rel):
    rows = []
    results = fake_results(rel, tight_rel)
    section = coarsening._epsilon_section(results, results.runs, "fd", (100, 400), (100, 400), rows)
    q = next(r for r in rows if r["quantity"] == "max_epsilon_contour")
    return q, rows, section


def test_an_epsilon_the_time_error_dominates_is_marked_and_fails_its_gate_though_inside_the_bound():
    # epsilon 1e-4 against fd; the tight reruns give 4e-6: the time error, 9.6e-5 extrapolated, is all of it
    q, rows, section = epsilon_page(0.01, 0.002)
    assert q["value"] == pytest.approx(1e-4) and q["time_error"] == pytest.approx((1e-4 - 4e-6) * AT_A_TENTH)
    assert q["time_verdict"] == time_error.DOMINATED
    [g] = gate_eval.evaluate([GATE], quantities(rows), tier="full")
    assert g["margin"] > 0 and g["status"] == "fail" and g["note"].startswith(time_error.DOMINATED)
    assert g["time_error"] == pytest.approx(q["time_error"])
    assert "time_error" in section.figures[0].data.columns
    study = SimpleNamespace(options={"reference": "fd", "theory": -1 / 3})
    text = coarsening._conclusions(fake_results(0.01, 0.002).runs, study.options, (100, 400), (100, 400), rows)[0].text
    assert "Time-dominated, not a method difference" in text and "Closest to fd" not in text


def test_an_epsilon_above_its_time_error_is_a_method_difference_and_its_gate_passes():
    # the tight reruns give (0.0099)^2 = 9.8e-5: the time error, 2e-6 extrapolated, is far below a third of 1e-4
    q, rows, _ = epsilon_page(0.01, 0.0099)
    assert q["time_error"] == pytest.approx((1e-4 - 0.0099 ** 2) * AT_A_TENTH)
    assert q["time_verdict"] == time_error.RESOLVED
    [g] = gate_eval.evaluate([GATE], quantities(rows), tier="full")
    assert g["status"] == "pass" and g["note"] == ""


def test_a_rerun_without_data_leaves_the_time_error_not_measured_and_the_gate_failed():
    results = fake_results(0.01, 0.0099)
    tight = results.rerun(results.runs[1])
    tight.has_data, tight.ok = False, False
    rows = []
    coarsening._epsilon_section(results, results.runs, "fd", (100, 400), (100, 400), rows)
    q = next(r for r in rows if r["quantity"] == "max_epsilon_contour")
    assert math.isnan(q["time_error"]) and q["time_verdict"] == time_error.NOT_MEASURED
    [g] = gate_eval.evaluate([GATE], quantities(rows), tier="full")
    assert g["status"] == "fail"


def test_rows_without_a_time_error_are_gated_on_their_value_alone():
    rows = quantities([{"quantity": "max_epsilon_contour", "value": 0.01, "method": "spectral"}])
    [g] = gate_eval.evaluate([GATE], rows, tier="full")
    assert g["status"] == "pass"


@pytest.mark.parametrize("slope", [time_error.SLOPE_MIN, 1.0, 1.2])
@pytest.mark.parametrize("factor", [0.1, 0.25])
def test_the_extrapolated_time_error_is_the_true_one_at_the_least_slope_and_not_below_it_at_steeper_ones(
        slope, factor):
    # a global error C tol^p: the run at tol is C tol^p off, its rerun C (f tol)^p
    C, tol = 3.0, 1e-3
    true, difference = C * tol ** slope, C * tol ** slope * (1.0 - factor ** slope)
    got = time_error.extrapolated(difference, SimpleNamespace(labels={time_error.LABEL: factor}))
    if slope == time_error.SLOPE_MIN:
        assert got == pytest.approx(true)
    else:
        assert true <= got <= true / (1.0 - factor ** time_error.SLOPE_MIN)


def test_the_verdict_is_a_third_of_the_value():
    assert time_error.verdict(0.3, 0.0999) == time_error.RESOLVED
    assert time_error.verdict(0.3, 0.1) == time_error.DOMINATED
    assert time_error.verdict(-0.3, 0.05) == time_error.RESOLVED  # a signed difference: its size counts
    assert time_error.verdict(0.0, 0.0) == time_error.RESOLVED    # no time stepping at all
    assert time_error.verdict(0.3, math.nan) == time_error.NOT_MEASURED


def test_the_time_error_of_a_distance_sums_each_runs_distance_to_its_rerun():
    a, ref = SimpleNamespace(name="a", has_data=True), SimpleNamespace(name="ref", has_data=True)
    tight = {n: SimpleNamespace(name=f"{n}'", has_data=True, labels={time_error.LABEL: 0.1}) for n in ("a", "ref")}
    results = SimpleNamespace(rerun=lambda r: tight.get(r.name))
    dist = {("a", "a'"): 0.015, ("ref", "ref'"): 0.004}
    got = distance_time_error(results, [a, ref], 0.1, lambda x, y: dist[(x.name, y.name)])
    assert got == {"time_error": pytest.approx(0.019 * AT_A_TENTH), "time_verdict": time_error.RESOLVED}
    assert distance_time_error(results, [a, ref], 0.06, lambda x, y: dist[(x.name, y.name)])["time_verdict"] \
        == time_error.DOMINATED
    assert distance_time_error(SimpleNamespace(rerun=lambda r: None), [a, ref], 0.1, None) == {}


SIM_SPEC = """
[study]
name = "t"
title = "t"
analysis = "coarsening"
estimate_s = 1
[study.options]
{option}
[[runs]]
name = "grid"
scene = "paper_periodic"
methods = ["fd", "spectral"]
set = {{ "domain.size" = [16, 16], "time.t_end" = 10 }}
[[runs]]
name = "explicit"
scene = "paper_periodic"
methods = ["spectral"]
set = {{ "domain.size" = [16, 16], "time.t_end" = 10, "time.scheme" = "explicit-euler" }}
"""


def test_the_spec_adds_one_tight_rerun_per_simulation_of_the_groups_asked(tmp_path):
    study = specs.load(write_spec(tmp_path, SIM_SPEC.format(option="time_error = { factor = 0.1 }")))
    reruns = [t for t in study.tasks if time_error.is_rerun(t)]
    assert len(study.tasks) == 6 and len(reruns) == 3
    for t in reruns:
        base = next(b for b in study.tasks if not time_error.is_rerun(b)
                    and time_error.pair_key(b.labels) == time_error.pair_key(t.labels))
        tb, tt = base.params["scene"]["time"], t.params["scene"]["time"]
        key = "dt" if tb["scheme"] == "explicit-euler" else "tolerance"
        assert tt[key] == pytest.approx(0.1 * tb[key]) and t.labels[time_error.LABEL] == 0.1 and t.key != base.key
    only = specs.load(write_spec(tmp_path, SIM_SPEC.format(option='time_error = { factor = 0.5, groups = ["grid"] }')))
    assert {t.labels["group"] for t in only.tasks if time_error.is_rerun(t)} == {"grid"}
    none = specs.load(write_spec(tmp_path, SIM_SPEC.format(option="")))
    assert not any(time_error.is_rerun(t) for t in none.tasks)


@pytest.mark.parametrize("option", ["time_error = { factor = 1.5 }", "time_error = { groups = ['grid'] }",
                                    "time_error = { factor = 0.1, groups = ['nothing'] }"])
def test_a_bad_time_error_option_names_its_key(tmp_path, option):
    with pytest.raises(SceneError) as err:
        specs.load(write_spec(tmp_path, SIM_SPEC.format(option=option)))
    assert "time_error" in str(err.value)


def test_results_keep_the_reruns_apart_and_pair_each_with_its_run(tmp_path):
    from studies.results import Results
    from studies.store import Store

    study = specs.load(write_spec(tmp_path, SIM_SPEC.format(option="time_error = { factor = 0.1 }")))
    res = Results(study.tasks, Store(tmp_path / "store"), {})
    assert len(res.runs) == 3 and len(res.all_runs) == 6
    for r in res.runs:
        assert res.rerun(r).labels[time_error.LABEL] == 0.1 and res.rerun(r).method == r.method
    assert len(res.table()) == 6 and "time_rerun" in res.table().columns
    assert isinstance(res.table(), pd.DataFrame)


def test_a_rerun_that_is_another_ladder_point_is_that_run(tmp_path):
    text = SIM_SPEC.format(option='time_error = { factor = 0.1, groups = ["grid"] }').replace(
        '"time.t_end" = 10 }', '"time.t_end" = 10 }\nsweep = { "time.tolerance" = [1e-5, 1e-6] }', 1)
    study = specs.load(write_spec(tmp_path, text))
    runs = {(t.method, t.params["scene"]["time"]["tolerance"]): t.key for t in study.tasks
            if not time_error.is_rerun(t) and t.labels["group"] == "grid"}
    reruns = {(t.method, t.labels["time.tolerance"]): t.key for t in study.tasks if time_error.is_rerun(t)}
    # 1e-5 x 0.1 is 1.0000000000000002e-06 in floating point: rounded, it is the 1e-6 run
    assert reruns[("fd", 1e-5)] == runs[("fd", 1e-6)] and reruns[("spectral", 1e-5)] == runs[("spectral", 1e-6)]
    assert reruns[("fd", 1e-6)] not in runs.values()


def test_the_field_distance_is_the_largest_relative_l2_over_the_window_and_nothing_outside_it():
    """``common.field_error`` (time-accuracy's path, work-precision's field error): a run that is the
    reference plus e_k times the reference's own deviation at output k is e_k away there, exactly;
    outputs outside [t_from, t_to], or that the reference lacks, do not count."""
    from studies.analyses.common import field_error

    x = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    ref_c = np.array([0.4 + 0.3 * np.cos(k * x) for k in (1, 2, 3, 4, 5)])
    scale = np.array([0.5, 0.02, 0.03, 0.9, 2.0])
    run_c = ref_c + scale[:, None] * (ref_c - ref_c.mean(axis=1, keepdims=True))
    ref = SimpleNamespace(has_data=True, summary={"times": [10.0, 20.0, 30.0, 40.0]}, arrays={"c": ref_c[:4]})
    run = SimpleNamespace(has_data=True, summary={"times": [10.0, 20.0, 30.0, 40.0, 45.0]}, arrays={"c": run_c})
    assert field_error(run, ref, 15.0, 35.0) == pytest.approx(0.03, rel=1e-12)
    assert field_error(run, ref, 0.0) == pytest.approx(0.9, rel=1e-12)  # 45 has no reference output
    assert math.isnan(field_error(run, ref, 31.0, 39.0))


def test_the_epsilon_band_is_the_extrapolated_difference_to_the_reruns_at_every_time():
    # spectral (1 + 0.01) fd at every output, its rerun (1 + 0.002) fd's: epsilon 1e-4 against 4e-6 throughout
    _, _, section = epsilon_page(0.01, 0.002)
    data = section.figures[0].data
    assert list(data["t"]) == [100.0, 200.0, 300.0, 400.0]
    assert np.allclose(data["epsilon"], 1e-4, rtol=1e-12)
    assert np.allclose(data["time_error"], (1e-4 - 4e-6) * AT_A_TENTH, rtol=1e-12)


OUTPUTS = np.geomspace(20.0, 30000.0, 25)


def coarsening_member(method, seed, exponent, t_sep, key=None, **labels):
    """An ensemble member with exact laws: Omega = 1e4 t^exponent both ways, l = 2 t^-exponent, and a spread
    max c - min c = t / (2 t_sep), linear, so that it reaches 0.5 at t_sep exactly."""
    spread = OUTPUTS / (2.0 * t_sep)
    summary = {"status": "ok", "times": list(OUTPUTS), "omega_contour": list(1e4 * OUTPUTS ** exponent),
               "omega_canny": list(1e4 * OUTPUTS ** exponent), "length_sk": list(2.0 * OUTPUTS ** -exponent),
               "c_max": list(0.5 + spread / 2), "c_min": list(0.5 - spread / 2)}
    return SimpleNamespace(labels={"group": "ensemble", "method": method, "scene": "paper_periodic",
                                   "initial.seed": seed, **labels},
                           method=method, summary=summary,
                           scene={"initial": {"seed": seed}, "domain": {"size": [100, 100]}},
                           task=SimpleNamespace(key=key or f"{method}{seed}"), ok=True, pending=False, has_data=True)


def test_an_ensembles_time_error_is_its_twins_difference_to_the_rerun_extrapolated():
    """The member of seed 1 is also the study's single run, rerun at a quarter: the ensemble's time error is the
    twin's quantity against its rerun's (fd's paired quantities against fd's rerun), extrapolated."""
    from studies.ensemble import Ensemble

    fd = [coarsening_member("fd", s, -0.29, 1000.0) for s in (1, 2)]
    spectral = [coarsening_member("spectral", 1, -0.30, 1000.0), coarsening_member("spectral", 2, -0.31, 990.0)]
    tight = {id(fd[0]): coarsening_member("fd", 1, -0.29, 1000.0, key="fd1'", time_rerun=0.25),
             id(spectral[0]): coarsening_member("spectral", 1, -0.302, 1002.0, key="spectral1'", time_rerun=0.25)}
    results = SimpleNamespace(runs=fd + spectral, rerun=lambda r: tight.get(id(r)))
    refs = {coarsening._noise(r): r for r in fd}
    e = Ensemble({"group": "ensemble", "method": "spectral", "scene": "paper_periodic"}, tuple(spectral))
    got = coarsening._ensemble_time_error(results, e, refs, (500.0, 30000.0), (500.0, 6000.0))
    at_a_quarter = 1.0 / (1.0 - 0.25 ** time_error.SLOPE_MIN)
    for q in ("exponent_contour", "exponent_canny", "exponent_length"):
        assert got[q]["time_error"] == pytest.approx(0.002 * at_a_quarter, rel=1e-9)
    assert got["t_sep"]["time_error"] == pytest.approx(2.0 * at_a_quarter, rel=1e-6)
    assert got["t_sep_difference"]["time_error"] == pytest.approx(0.002 * at_a_quarter, rel=1e-6)
    # epsilon against fd is (t^-0.01 - 1)^2, the rerun's (t^-0.012 - 1)^2: both largest at the window's last output
    last = OUTPUTS[OUTPUTS <= 6000.0].max()
    eps, eps_rerun = (last ** -0.01 - 1.0) ** 2, (last ** -0.012 - 1.0) ** 2
    assert got["max_epsilon_contour"]["time_error"] == pytest.approx((eps_rerun - eps) * at_a_quarter, rel=1e-9)
    without = SimpleNamespace(runs=results.runs, rerun=lambda r: None)
    assert coarsening._ensemble_time_error(without, e, refs, (500.0, 30000.0), (500.0, 6000.0)) == {}
