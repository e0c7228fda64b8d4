"""Conclusions are sentences computed from a page's own numbers: the values they quote are the
ones given, a missing value reads "not measured", and the report links each to its figure and
gates, above the gate table."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd

from studies import conclusions as say
from studies import report
from studies.analyses import coarsening, contact_angle
from studies.analyses.common import row
from studies.page import Conclusion, Figure, Page, Section, Table, quantities

from .test_report import _runs, _study


def fake_run(method, cpu=1.0, status="ok", **labels):
    summary = {"status": status, "cpu_time_s": cpu, "reason": "GMRES did not converge", "mass_drift": 1e-13,
               "energy_increases": 0, "t_fail": 3.0}
    r = SimpleNamespace(labels={"group": "g", "method": method, **labels}, method=method, summary=summary,
                        task=SimpleNamespace(key=f"{method}{sorted(labels.items())}"), ok=status == "ok",
                        pending=False, has_data=status == "ok")
    r.status_text = lambda: "ok" if r.ok else f"failed: {summary['reason']}"
    return r


def epsilon_rows(values: dict, runs) -> list[dict]:
    rows = []
    for r in runs:
        for q in ("max_epsilon_contour", "max_epsilon_canny", "exponent_contour", "exponent_length"):
            rows.append(row(q, values.get((q, r.method), math.nan), None, **r.labels))
    return rows


OPTS = {"reference": "fd", "theory": -1 / 3}


def test_the_closest_method_its_margin_and_cost_are_the_given_numbers():
    runs = [fake_run("fd", 3.0), fake_run("spectral", 2.0), fake_run("sph", 7.5)]
    vals = {("max_epsilon_contour", "spectral"): 0.0123, ("max_epsilon_contour", "sph"): 0.21,
            ("max_epsilon_canny", "spectral"): 0.05, ("exponent_contour", "fd"): -0.31,
            ("exponent_contour", "spectral"): -0.35, ("exponent_contour", "sph"): -0.33,
            ("exponent_length", "fd"): 0.36, ("exponent_length", "spectral"): 0.31}
    got = coarsening._conclusions(runs, OPTS, (1.0, 10.0), (1.0, 10.0), epsilon_rows(vals, runs))
    assert got[0].text == ("Closest to fd over t in [1, 10]: spectral, max epsilon 0.012 by the contour length "
                           "(0.05 by Canny edges), at 2 CPU-s against fd's 3 CPU-s; farthest: sph, max epsilon "
                           "0.21 at 7.5 CPU-s.")
    assert "max_epsilon_contour" in got[0].quantities and got[0].figure.startswith("epsilon(t) against fd")
    assert "from -0.350 (spectral) to -0.310 (fd), mean -0.330 over 3 runs" in got[1].text
    assert got[2].text == ("Growth exponent of the structure factor's length l over t in [1, 10]: from 0.310 "
                           "(spectral) to 0.360 (fd), mean 0.335 over 2 runs, against 0.333. Not measured for sph.")
    assert got[3].text.startswith("All 3 computed runs ended ok.")


def test_the_local_exponent_of_a_power_law_is_its_exponent_at_the_geometric_mean_times():
    t = np.array([0.0, 10.0, 40.0, 90.0, 1000.0])
    v = 3.0 * t ** 0.4
    v[-1] = 0.0  # an output without a length (none resolved) is left out, with its time
    tm, p = coarsening.local_exponent(t, v)
    assert np.allclose(p, 0.4) and np.allclose(tm, [20.0, 60.0])


def test_a_missing_number_reads_not_measured_and_a_failure_gives_its_reason():
    runs = [fake_run("fd"), fake_run("spectral"), fake_run("sph", status="failed")]
    vals = {("max_epsilon_contour", "spectral"): 0.01}
    got = coarsening._conclusions(runs, OPTS, (1.0, 10.0), (1.0, 10.0), epsilon_rows(vals, runs))
    assert got[0].text.endswith("Not measured for sph.")
    assert "Canny edges" in got[0].text and "(not measured by Canny edges)" in got[0].text
    assert got[1].text == "Coarsening exponent of the contour length over t in [1, 10]: not measured."
    assert got[2].text == "Growth exponent of the structure factor's length l over t in [1, 10]: not measured."
    assert "1 of 3 runs did not end ok: sph (failed: GMRES did not converge)." in got[3].text
    none = coarsening._conclusions([fake_run("spectral")], OPTS, (1.0, 10.0), (1.0, 10.0), [])
    assert "not measured" in none[0].text
    assert say.num(math.nan) == "not measured" and say.num(None) == "not measured" and say.num(0.5) == "0.5"


def test_contact_angle_conclusions_rank_methods_by_their_worst_error():
    df = pd.DataFrame([
        {"method": "fd", "law": "cubic", "prescribed": 60.0, "measured": 61.0, "error": 1.0, "note": ""},
        {"method": "fd", "law": "cubic", "prescribed": 120.0, "measured": 117.5, "error": -2.5, "note": ""},
        {"method": "sph", "law": "cubic", "prescribed": 60.0, "measured": 56.0, "error": -4.0, "note": ""},
        {"method": "sph", "law": "cubic", "prescribed": 120.0, "measured": 121.0, "error": 1.0, "note": ""},
        {"method": "fem", "law": "cubic", "prescribed": 60.0, "measured": math.nan, "error": math.nan,
         "note": "failed: out of memory"}])
    runs = [fake_run(m, law="cubic") for m in ("fd", "sph", "fem")]
    for r in runs:
        r.scene = {"wall": {"law": "cubic"}}
    got = contact_angle._conclusions(runs, df)
    assert got[0].text.startswith("Cubic law, 2 prescribed angles strictly between 0 and 180 deg: fd within 2.5 deg "
                                  "(worst at 120 deg; 1 CPU-s), the closest; sph within 4.0 deg (worst at 60 deg")
    assert "fem not measured at every angle (failed: out of memory)" in got[0].text


def test_the_page_opens_with_its_conclusions_linked_to_figure_and_gate(tmp_path):
    from studies.figures import line_plot

    data = pd.DataFrame({"t": [1, 10, 100], "Omega": [100.0, 46.0, 21.5]})
    png = line_plot([{"label": "run", "x": data.t, "y": data.Omega}], xlabel="t", ylabel="Omega")
    long = pd.DataFrame({"i": range(30)})
    page = Page((Section("Results", "", figures=(Figure("Omega(t)", png, data),), tables=(Table("Long", long),)),),
                quantities([{"quantity": "exponent", "value": -0.3}]),
                (Conclusion("Omega falls as t^-0.3.", "Omega(t)", ("exponent",)),
                 Conclusion("A sentence without a figure.", "no such figure")))
    gates = [{"name": "exponent near -1/3", "quantity": "exponent", "where": {}, "op": "<=", "bound": 0,
              "tol": 0, "value": -0.3, "margin": 0.3, "status": "pass", "note": ""}]
    with_cubic = gates + [dict(gates[0], name="cubic", where={"law": "cubic"})]
    linked = report.linked_conclusions(page, with_cubic)
    assert [g["name"] for g in linked[0]["gates"]] == ["exponent near -1/3", "cubic"]
    about_paper = Page(page.sections, page.quantities, (Conclusion("Paper law.", "Omega(t)", ("exponent",),
                                                                   labels=(("law", "paper"),)),))
    linked = report.linked_conclusions(about_paper, with_cubic)
    assert [g["name"] for g in linked[0]["gates"]] == ["exponent near -1/3"]
    meta = report.write_study(tmp_path, _study(tmp_path), page, gates, _runs(), digest="d")
    html = (tmp_path / "demo.html").read_text()
    assert html.index("Omega falls as t^-0.3.") < html.index("<h2>Gates</h2>")
    assert 'href="#fig-omega-t"' in html and 'id="fig-omega-t"' in html
    assert 'href="#gate-exponent-near-1-3">gate exponent near -1/3</a>: pass' in html
    assert 'id="gate-exponent-near-1-3"' in html
    assert "A sentence without a figure." in html and 'href="#fig-no-such-figure"' not in html
    assert "<details><summary>30 rows</summary>" in html
    assert meta["conclusions"] == ["Omega falls as t^-0.3.", "A sentence without a figure."]
    index = report.write_index(tmp_path).read_text()
    assert "Omega falls as t^-0.3." in index and 'href="demo.html#conclusions"' in index
    assert 'href="bench.html"' not in index  # linked once `make bench` has written it
    (tmp_path / "bench.html").write_text("<html></html>")
    assert 'href="bench.html"' in report.write_index(tmp_path).read_text()


def field_run(method, c0, field, energy=(30.0, 20.0)):
    """A finished free-surface run whose last field is ``field`` (50 x 50 cells of side 1)."""
    from sphch import scene as scenes

    from .conftest import SCENES

    r = fake_run(method, **{"initial.c0": c0})
    r.scene = scenes.load(SCENES / "paper_free_surface.toml", {"initial.c0": c0, "time.t_end": 5000}).data
    r.summary.update(times=[4000.0, 5000.0], energy=list(energy))
    r.arrays = {"c": np.array([field, field])}
    return r


def drops(*centres, radius=12.0, n=50):
    """c = 1 in discs of ``radius`` about the centres (a centre on a corner draws a quarter disc)."""
    y, x = np.mgrid[0:n, 0:n] + 0.5
    inside = np.zeros((n, n), dtype=bool)
    for cx, cy in centres:
        inside |= np.hypot(x - cx, y - cy) < radius
    return np.where(inside, 0.98, 0.02)


def test_several_drops_at_the_end_are_a_run_not_finished_not_a_shape():
    from studies.analyses import free_surface

    two = field_run("fd", 0.2, drops((0, 0), (50, 50)), energy=(27.41, 20.93))
    one = field_run("fd", 0.13, drops((0, 0)))
    assert free_surface.final_shape(two) == "other" and free_surface.final_shape(one) == "disc"
    assert free_surface.unfinished(two) == "2 interfaces, F 27.41 at t = 4000 -> 20.93 at 5000"
    assert free_surface.unfinished(one) == ""
    opts = {"thresholds": [1 / (4 * math.pi), 1 - 1 / (4 * math.pi)], "reference": "fd"}
    got = free_surface._conclusions([two, one], [two, one], opts)
    # 0.13 lies between the thresholds: layers predicted, a disc reached; 0.2 is not counted
    assert "fd at 0 of 1 finished c0 (off: 0.13: disc)" in got[0].text
    assert got[1].text.startswith("Not finished by t = 5000, so not compared with eq. (30): fd at c0 = 0.2 (2 "
                                  "interfaces")
    assert "Uniform" not in got[0].text
    flat = field_run("fd", 0.1, np.full((50, 50), 0.1))
    got = free_surface._conclusions([flat], [flat], opts)
    # the paper's free energy (kT = 0.21, omega = 1): f0'' = 0 at c = 1/2 -+ sqrt(1/4 - kT/(2 omega))
    half = math.sqrt(0.25 - 0.21 / 2)
    assert f"outside the spinodal {0.5 - half:.4f} < c0 < {0.5 + half:.4f}" in got[0].text


def ladder_run(method, spacing, tol, wall, group="ladder"):
    r = fake_run(method, scene="paper_periodic", **{"domain.spacing": spacing, "time.tolerance": tol})
    r.labels["group"] = group
    r.summary["cpu_time_s"] = wall
    return r


def test_work_precision_names_the_cheapest_method_at_the_error_every_method_reaches():
    from studies.analyses import work_precision

    points = {("spectral", 1.0, 1e-3): (0.05, 1.0), ("spectral", 1.0, 1e-4): (0.01, 3.0),
              ("fd", 1.0, 1e-3): (0.2, 0.5), ("fd", 0.5, 1e-4): (0.04, 2.0),
              ("sph", 1.0, 1e-3): (0.3, 4.0), ("sph", 0.5, 1e-4): (0.08, 10.0), ("sph", 2.0, 1e-2): (1.5, 0.1)}
    ladder = [ladder_run(m, h, tol, w) for (m, h, tol), (_, w) in points.items()]
    errors = {r.task.key: e for r, (e, _) in zip(ladder, points.values())}
    ref = ladder_run("spectral", 0.5, 1e-5, 30.0, group="reference")
    got = work_precision.cheapest(ladder, [ref], "T", errors)
    # no run beats fd at 0.5 s, spectral at 1 s, fd at 2 s, spectral at 3 s on both cost and error; sph's
    # 0.1 s run is cheaper still but as far off as the field's own spread (error 1.5), so it is no contender
    assert len(got) == 1 and got[0].scene == "paper_periodic"
    assert got[0].text.startswith("T, field error against spectral spacing=0.5 tolerance=1e-05: most accurate for "
                                  "the cost fd from 0.5 s, then spectral from 1 s, then fd from 2 s, then spectral "
                                  "from 3 s (the runs no other run beats on both CPU time and error: fd 0.5 s, "
                                  "spacing=1.0 tolerance=0.001, error 0.2; spectral 1 s,")
    # the error every method reaches is sph's best, 0.08: spectral meets it at 1 s, fd at 2 s, sph at 10 s
    assert got[0].text.endswith("To reach 0.08, the smallest error every line reaches, spectral is the cheapest, "
                                "2 times cheaper than fd; the cheapest run of each there: spectral 1 s (spacing=1.0 "
                                "tolerance=0.001); fd 2 s (spacing=0.5 tolerance=0.0001); sph 10 s (spacing=0.5 "
                                "tolerance=0.0001).")
    assert got[0].figure == "T: field error against CPU time"
    errors[ladder[-2].task.key] = math.nan  # sph's better run lost: its best is now 0.3
    assert "To reach 0.3, " in work_precision.cheapest(ladder, [ref], "T", errors)[0].text


def test_work_precision_interpolates_the_cheapest_line_to_the_common_error():
    from studies.analyses import work_precision

    # fd's runs at errors 0.1 and 0.001 bracket fd-pypde's 0.01; a straight line in log-log through
    # (0.1, 1 s) and (0.001, 100 s) costs sqrt(1 x 100) = 10 s there: 20 times less than 200 s, where the
    # cheapest fd run that meets 0.01 (100 s) is only 2 times cheaper
    points = {("fd", 1e-2): (0.1, 1.0), ("fd", 1e-4): (0.001, 100.0), ("fd-pypde", 1e-4): (0.01, 200.0)}
    ladder = [ladder_run(m, 1.0, tol, w) for (m, tol), (_, w) in points.items()]
    errors = {r.task.key: e for r, (e, _) in zip(ladder, points.values())}
    got = work_precision.cheapest(ladder, [ladder_run("fd", 1.0, 1e-5, 300.0, group="reference")], "T", errors)
    assert "To reach 0.01, the smallest error every line reaches, fd is the cheapest, 2 times cheaper than " \
           "fd-pypde" in got[0].text
    assert got[0].text.endswith("Interpolated between its runs (log-log) to exactly that error, fd needs 10 s, "
                                "20 times less than fd-pypde.")


def stability_run(method, scheme, spacing, status="ok", group="limit", **summary):
    r = fake_run(method, status=status, **{"domain.spacing": spacing})
    r.labels["group"] = group
    r.scene = {"time": {"scheme": scheme}, "domain": {"spacing": spacing}}
    r.task.params = {"high": 1e4}
    r.summary.update(summary)
    return r


def test_stability_conclusions_quote_the_ratios_verdicts_and_breakages_given():
    from studies.analyses import stability
    from studies.analyses.common import row

    limit = [stability_run("fd", "explicit-euler", 1.0, ratio=0.99), stability_run("fd", "explicit-euler", 0.5,
                                                                                     ratio=1.01),
             stability_run("sph", "explicit-euler", 1.0, ratio=0.8),
             stability_run("sph", "explicit-euler", 0.5, status="failed"),
             stability_run("fd", "semi-implicit", 1.0, verdict="stable at every step tried"),
             stability_run("sph", "semi-implicit", 1.0, verdict="unstable", ratio=64.0)]
    got = stability._limit_conclusions(limit)
    assert got[0].text == ("Explicit Euler's largest stable dt over the limit `sphch info` predicts, at spacing 1 "
                           "and 0.5: fd 0.99 to 1.01; sph 0.8 (1 of 2 not measured) (1: the prediction is the "
                           "limit).")
    assert got[1].text == ("semi-implicit: stable at every step tried (up to 10000 times the explicit limit) for fd; "
                           "sph up to 64 times the explicit limit.")
    assert got[0].figure == "Largest stable dt against spacing" and got[0].quantities == ("dt_ratio",)
    case = [stability_run("fd", "semi-implicit", 1.0, group="deep"),
            stability_run("sph", "semi-implicit", 1.0, group="deep", status="failed"),
            stability_run("spectral", "semi-implicit", 1.0, group="deep")]
    rows = [row("lagging_dynamics", 1.0 if r.method == "spectral" else 0.0, r) for r in case]
    results = SimpleNamespace(select=lambda group: [r for r in case if r.labels["group"] == group])
    got = stability._hard_conclusions(results, ["deep"], rows, {"binodal_cases": []})
    assert got[0].text == ("deep: breaks sph spacing=1.0 (failed: GMRES did not converge); 2 runs ended ok; lagging "
                           "(ended ok, yet not separated five separation times in) in spectral spacing=1.0.")
    assert got[0].figure == "deep: Omega(t)"
    rows += [row(q, v, r) for r in case if r.ok
             for q, v in (("binodal_gap", 0.3 if r.method == "fd" else 0.7),
                          ("binodal_mean_gap", 0.25 if r.method == "fd" else 0.1))]
    got = stability._hard_conclusions(results, ["deep"], rows, {"binodal_cases": ["deep"]})
    assert got[0].text.endswith("spectral spacing=1.0; each bulk phase at the end within 0.70 decades of the "
                                "binodal (spectral spacing=1.0 the farthest); the two phases' mean at the late "
                                "outputs within 0.25 (fd spacing=1.0 the farthest).")


def test_the_index_answers_per_scene_or_says_there_is_no_answer(tmp_path):
    from studies.spec import Study
    from studies.task import Task

    from .test_report import _page

    tasks = tuple(Task("studies.tasks.simulation:simulate", {"method": "fd", "scene": {}},
                       {"group": "g", "method": "fd", "scene": s}) for s in ("paper_periodic", "paper_wall_box"))
    study = Study("demo", "Demo", "A page.", "coarsening", 1.0, {}, tasks, (), "full", str(tmp_path / "demo.toml"), {})
    page = _page()
    page = Page(page.sections, page.quantities, (Conclusion("spectral is the cheapest.", "Omega(t)", (),
                                                            scene="paper_periodic"),
                                                 Conclusion("A sentence on no scene.")))
    report.write_study(tmp_path, study, page, [], _runs(), digest="d")
    index = report.write_index(tmp_path).read_text()
    part = " ".join(index[index.index('id="per-scene"'):index.index("<h2>Conclusions</h2>")].split())
    assert '<b>paper_periodic</b>: spectral is the cheapest. <span class="meta">(<a href="demo.html#fig-omega-t">Demo' \
           in part
    assert "<b>paper_wall_box</b>: no study measures an error against a reference with its cost on this scene " \
           "(run by Demo)" in part
    assert "A sentence on no scene." not in part and "A sentence on no scene." in index
