"""Study specs, task keys, gates and the study analyses' own arithmetic."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from sphch import provenance
from sphch.scene import SceneError
from studies import gates as gate_eval
from studies import spec as specs
from studies.analyses.convergence import orders
from studies.analyses.free_surface import predicted
from studies.page import quantities
from studies.task import Task

from .conftest import operator_spec, write_spec



@pytest.mark.parametrize("path", specs.shipped(), ids=lambda p: p.stem)
def test_every_shipped_spec_loads_in_every_tier(path):
    full, red, large = specs.load(path), specs.load(path, reduced=True), specs.load(path, tier="large")
    assert full.name == path.stem.replace("_", "-") and full.tasks and red.tasks and large.tasks
    assert len({t.key for t in red.tasks}) <= len({t.key for t in full.tasks})
    assert (red.tier, full.tier, large.tier) == ("reduced", "full", "large")
    for t in full.tasks:
        assert t.params["method"] in t.labels["method"]


def test_every_study_the_issue_names_ships():
    names = {specs.load(p).name for p in specs.shipped()}
    assert names >= {"paper-periodic", "paper-free-surface", "paper-contact-angle", "paper-wall-box",
                     "convergence", "work-precision", "stability"}


def test_a_key_is_what_determines_the_result_and_nothing_else(paper_periodic):
    base = {"scene": paper_periodic.data, "method": "spectral"}
    t = Task("studies.tasks.simulation:simulate", base, {"group": "a"})
    same = Task("studies.tasks.simulation:simulate", dict(base), {"group": "other label"})
    other_scene = Task("studies.tasks.simulation:simulate",
                       dict(base, scene=paper_periodic.with_overrides({"time.t_end": 100}).data))
    other_method = Task("studies.tasks.simulation:simulate", dict(base, method="fd"))
    other_task = Task("studies.tasks.operators:operator_error", dict(base, mode=1))
    assert t.key == same.key
    assert len({t.key, other_scene.key, other_method.key, other_task.key}) == 4
    assert len(t.key) == 64 and provenance.source_hash()  # the solver source is part of every key


def good(name="t", extra=""):
    return operator_spec('"domain.spacing" = [2.0, 1.0], "params.mode" = [1, 2]', name, extra)


BAD = [
    ("", "study.name"),
    ("[[gates]]\nname = 'g'\nkind = 'accuracy'\nquantity = 'q'\nop = 'within'\nbound = 1", "gates[0].tol"),
    ("[[gates]]\nname = 'g'\nkind = 'accuracy'\nquantity = 'q'\nop = '=='\nbound = 1", "gates[0].op"),
    ("[[gates]]\nname = 'g'\nquantity = 'mass_leak'\nop = '<='\nbound = 1", "gates[0].kind"),
    ("[[gates]]\nname = 'g'\nkind = 'evidence'\nquantity = 'mass_leak'\nop = '<='\nbound = 1", "gates[0].kind"),
    ("[[gates]]\nname = 'g'\nkind = 'accuracy'\nquantity = 'exponent_contour'\nop = '<='\nbound = 1",
     "gates[0].quantity"),
    ("[reduced]\ndrop = ['nothing']", "reduced.drop"),
    ("[reduced.runs.grid]\nmethods = ['nope']", "reduced.runs.grid.methods"),
    ("[reduced.runs.nothing]\nmethods = ['fd']", "reduced.drop / reduced.runs"),
    ("[reduced]\nset = { 'initial.c0' = 1.5 }", "initial.c0"),
    ("[nonsense]\nx = 1", "[nonsense]"),
    ("[[gates]]\nname = 'g'\nkind = 'accuracy'\nquantity = 'max_error'\nop = '<='\nbound = 1\nmode = ['full', 'huge']",
     "gates[0].mode"),
    ("[[runs]]\nname = 'g2'\nscene = 'paper_periodic'\nmethods = ['fd']\ntiers = ['full', 'full']", "runs[1].tiers"),
    ("[large]\nestimate_s = -5", "large.estimate_s"),
]


@pytest.mark.parametrize("extra,key", BAD, ids=[k for _, k in BAD])
def test_bad_spec_values_name_their_key(tmp_path, extra, key):
    text = good(name="T!") if key == "study.name" else good(extra=extra)
    with pytest.raises(SceneError) as err:
        specs.load(write_spec(tmp_path, text), reduced=True)
    assert key in str(err.value)


def test_a_group_runs_only_in_the_tiers_it_names(tmp_path):
    extra = ('[[runs]]\nname = "big"\ntiers = ["large"]\nscene = "paper_periodic"\nmethods = ["spectral"]\n'
             'task = "studies.tasks.operators:operator_error"\nset = { "domain.size" = [32, 32] }\n')
    p = write_spec(tmp_path, good(extra=extra))
    groups = {tier: {t.labels["group"] for t in specs.load(p, tier=tier).tasks} for tier in specs.TIERS}
    assert groups == {"reduced": {"grid"}, "full": {"grid"}, "large": {"grid", "big"}}


def test_each_tier_carries_its_own_cost_estimate_or_none(tmp_path):
    p = write_spec(tmp_path, good(extra="[reduced]\nestimate_s = 3\n"))
    assert [specs.load(p, tier=tier).estimate_s for tier in specs.TIERS] == [3.0, 1.0, None]


def test_scene_errors_inside_a_sweep_name_the_group_the_point_and_the_key(tmp_path):
    text = good().replace('"domain.spacing" = [2.0, 1.0]', '"domain.spacing" = [2.0, 0.7]')
    with pytest.raises(SceneError) as err:
        specs.load(write_spec(tmp_path, text))
    msg = str(err.value)
    assert "runs[0]" in msg and "'grid'" in msg and "domain.spacing = 0.7" in msg
    text = good().replace('methods = ["spectral"]', 'methods = ["spectral", "sphx"]')
    with pytest.raises(SceneError, match="runs\\[0\\].methods"):
        specs.load(write_spec(tmp_path, text))


def test_the_cli_rejects_a_bad_spec_with_exit_2_and_no_traceback(tmp_path):
    p = write_spec(tmp_path, good().replace("estimate_s = 1", "estimate_s = -1"))
    out = subprocess.run([sys.executable, "-m", "sphch.cli", "study", str(p), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "study.estimate_s" in out.stderr and "Traceback" not in out.stderr
    out = subprocess.run([sys.executable, "-m", "sphch.cli", "study", str(p), "--workers", "0"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--workers" in out.stderr


def test_a_sweep_expands_to_its_cartesian_product(tmp_path):
    study = specs.load(write_spec(tmp_path, good()))
    points = {(t.labels["domain.spacing"], t.params["mode"], t.params["scene"]["domain"]["spacing"])
              for t in study.tasks}
    assert points == {(2.0, 1, 2.0), (2.0, 2, 2.0), (1.0, 1, 1.0), (1.0, 2, 1.0)}


def test_a_zip_takes_its_lists_together_as_one_more_sweep_dimension(tmp_path):
    text = good().replace('sweep = { "domain.spacing" = [2.0, 1.0], "params.mode" = [1, 2] }',
                          'sweep = { "params.mode" = [1, 2] }\n'
                          'zip = { "domain.spacing" = [2.0, 1.0], "domain.size" = [[16, 16], [32, 32]] }')
    study = specs.load(write_spec(tmp_path, text))
    points = {(t.params["mode"], t.params["scene"]["domain"]["spacing"], t.params["scene"]["domain"]["size"][0],
               t.labels["domain.spacing"]) for t in study.tasks}
    assert points == {(1, 2.0, 16, 2.0), (2, 2.0, 16, 2.0), (1, 1.0, 32, 1.0), (2, 1.0, 32, 1.0)}
    red = text + '\n[reduced.runs.grid]\nzip = { "domain.spacing" = [2.0], "domain.size" = [[16, 16]] }\n'
    reduced = specs.load(write_spec(tmp_path, red), reduced=True)
    assert {t.params["scene"]["domain"]["size"][0] for t in reduced.tasks} == {16}
    for bad, key in (('"domain.size" = [[16, 16]]', "one length"),
                     ('"domain.size" = [[16, 16], [32, 32]], "params.mode" = [1, 2]', "both sweep and zip")):
        wrong = text.replace('"domain.size" = [[16, 16], [32, 32]]', bad)
        with pytest.raises(SceneError, match=key):
            specs.load(write_spec(tmp_path, wrong))


def _gate(**kw):
    base = dict(name="g", kind="accuracy", quantity="q", where={}, reduce="max", op="<=", bound=1.0, tol=None,
                mode="both")
    kw = dict(base, **kw)
    return specs.Gate(**dict(kw, mode=specs.gate_tiers(kw["mode"])))


def test_gates_pass_fail_pend_and_report_their_margin():
    q = quantities([
        {"quantity": "q", "value": 0.25, "method": "a"},
        {"quantity": "q", "value": 0.75, "method": "b"},
        {"quantity": "q", "value": math.nan, "method": "c", "note": "diverged at t = 3"},
        {"quantity": "q", "value": math.nan, "method": "d", "pending": True, "note": "not loadable"},
    ])
    (g,) = gate_eval.evaluate([_gate(where={"method": "b"})], q, tier="full")
    assert g["status"] == "pass" and g["value"] == 0.75 and g["margin"] == pytest.approx(0.25)
    (g,) = gate_eval.evaluate([_gate(where={"method": "b"}, op=">=")], q, tier="full")
    assert g["status"] == "fail" and g["margin"] == pytest.approx(-0.25)
    (g,) = gate_eval.evaluate([_gate(op="within", bound=0.5, tol=0.2, reduce="mean",
                                     where={"method": "a"})], q, tier="full")
    assert g["status"] == "fail" and g["margin"] == pytest.approx(0.2 - 0.25)
    two = q[q["method"].isin(["a", "b"])]
    (g,) = gate_eval.evaluate([_gate(op="within", bound=0.4, tol=0.2, reduce="worst")], two, tier="full")
    assert g["status"] == "fail" and g["value"] == 0.75 and g["margin"] == pytest.approx(0.2 - 0.35)
    (g,) = gate_eval.evaluate([_gate(op=">=", bound=0.2, reduce="worst")], two, tier="full")
    assert g["status"] == "pass" and g["value"] == 0.25 and g["margin"] == pytest.approx(0.05)
    (g,) = gate_eval.evaluate([_gate()], q, tier="full")  # c has no value: the gate fails, saying why
    assert g["status"] == "fail" and "diverged at t = 3" in g["note"]
    (g,) = gate_eval.evaluate([_gate(where={"method": "d"})], q, tier="full")
    assert g["status"] == "pending" and "not loadable" in g["note"]
    assert gate_eval.evaluate([_gate(mode="full")], q, tier="reduced") == []
    assert gate_eval.evaluate([_gate(mode="large")], q, tier="full") == []
    assert len(gate_eval.evaluate([_gate(mode="large")], q, tier="large")) == 1
    assert len(gate_eval.evaluate([_gate(mode="both")], q, tier="large")) == 1
    assert len(gate_eval.evaluate([_gate(mode=["full", "large"])], q, tier="large")) == 1
    assert gate_eval.evaluate([_gate(mode=["full", "large"])], q, tier="reduced") == []
    (g,) = gate_eval.evaluate([_gate(quantity="nothing")], q, tier="full")
    assert g["status"] == "fail" and "no rows" in g["note"]


def test_observed_orders_of_a_known_power_law():
    h = np.array([2.0, 1.0, 0.5, 0.25])
    o = orders(h, 3 * h**2, tol=0.1, floor=1e-14)
    assert o["fit"] == pytest.approx(2.0) and all(p == pytest.approx(2.0) for p in o["pairwise"])
    assert o["asymptotic"]
    o = orders(h, 3 * h**2 + 0.5, tol=0.1, floor=1e-14)  # an error floor: not asymptotic
    assert o["pairwise"][-1] < 1.0 and not o["asymptotic"]


def test_the_seed_layer_criterion():
    # seed eq. (30): layers for 1/(4 pi) < c0 < 1 - 1/(4 pi)
    thr = [1 / (4 * math.pi), 1 - 1 / (4 * math.pi)]
    assert thr[0] == pytest.approx(0.0796, abs=5e-5) and thr[1] == pytest.approx(0.9204, abs=5e-5)
    assert [predicted(c, thr) for c in (0.07, 0.08, 0.5, 0.92, 0.93)] == ["disc", "layers", "layers", "layers",
                                                                         "disc"]


def test_results_table_is_parquet_ready_with_mixed_labels():
    from studies.results import _uniform

    df = _uniform(pd.DataFrame([{"a": 1, "b": "x"}, {"a": 2.5, "b": 3}, {"a": None, "b": None}]))
    assert df["b"].tolist()[:2] == ["x", "3"] and pd.isna(df["b"].iloc[2])
    import io

    df.to_parquet(io.BytesIO())


def test_a_method_that_cannot_run_its_scene_is_refused_at_load_naming_the_key(tmp_path):
    text = good().replace('scene = "paper_periodic"', 'scene = "paper_wall_box"').replace(
        'sweep = { "domain.spacing" = [2.0, 1.0], "params.mode" = [1, 2] }', "")
    text = text.replace('task = "studies.tasks.operators:operator_error"\n', "")
    with pytest.raises(SceneError) as err:
        specs.load(write_spec(tmp_path, text))
    msg = str(err.value)
    assert "runs[0]" in msg and ".methods" in msg and "'spectral'" in msg and "wall" in msg, msg


def test_every_gate_quantity_of_the_shipped_specs_is_declared_by_its_analysis():
    for p in specs.shipped():
        study = specs.load(p)
        known = specs.analysis_quantities(study.analysis)
        assert {g.quantity for g in study.gates} <= known, p.stem
        assert {g.kind for g in study.gates} <= {"accuracy", "invariant"}


COMMIT = re.compile(r"\b[0-9a-f]{7,40}\b")


def _is_commit(token: str) -> bool:
    return subprocess.run(["git", "cat-file", "-e", f"{token}^{{commit}}"], cwd=specs.SPECS,
                          capture_output=True).returncode == 0


def test_every_shipped_gate_says_where_its_bound_comes_from_and_an_accuracy_bound_names_its_commit():
    """A bound is the measured value and its spread, or a closed form or invariant (docs/spec-keys.md): the
    spec's ``basis`` says which, and an accuracy gate's names the commit it was measured at."""
    has_git = shutil.which("git") is not None and _is_commit("HEAD")
    for p in specs.shipped():
        for g in specs.load(p, tier="large").gates + specs.load(p).gates + specs.load(p, reduced=True).gates:
            assert g.basis, f"{p.stem}: {g.name}"
            if g.kind == "accuracy":
                tokens = COMMIT.findall(g.basis)
                assert tokens, f"{p.stem}: {g.name}: no commit in {g.basis!r}"
                assert not has_git or any(_is_commit(t) for t in tokens), f"{p.stem}: {g.name}: {tokens}"


def test_a_failed_gate_makes_the_study_command_exit_1_and_print_it_last(tmp_path):
    gate = ("[[gates]]\nname = 'an impossible bound'\nkind = 'accuracy'\nquantity = 'max_error_laplacian'\n"
            "op = '<='\nbound = -1\nbasis = 'below any error: measured 1e-3 at abc1234'\n")
    p = write_spec(tmp_path, operator_spec('"domain.spacing" = [2.0, 1.0]', extra=gate))
    out = subprocess.run([sys.executable, "-m", "sphch.cli", "study", str(p), "--out", str(tmp_path / "o"),
                          "--workers", "1", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 1, out.stdout + out.stderr
    tail = out.stdout.strip().splitlines()[-2:]
    assert tail[0] == "1 gate(s) failed:" and "an impossible bound" in tail[1] and "<= -1" in tail[1], tail
    assert "bound: below any error: measured 1e-3 at abc1234" in tail[1], tail
    check = subprocess.run([sys.executable, "-m", "sphch.cli", "check", str(tmp_path / "o")], capture_output=True,
                           text=True, timeout=120)
    failed = [line for line in check.stdout.splitlines() if line.lstrip().startswith("fail")]
    assert check.returncode == 1 and len(failed) == 1 and "bound: below any error" in failed[0], check.stdout
    ok = write_spec(tmp_path, operator_spec('"domain.spacing" = [2.0, 1.0]', name="u",
                                            extra=gate.replace("bound = -1", "bound = 1")), "ok.toml")
    out = subprocess.run([sys.executable, "-m", "sphch.cli", "study", str(ok), "--out", str(tmp_path / "o"),
                          "--workers", "1", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_large_tier_applies_its_section_and_its_gates(tmp_path):
    large = ("[large]\nset = { 'domain.size' = [32, 32] }\nsweep = { 'domain.spacing' = [1.0] }\n"
             "[[gates]]\nname = 'large only'\nkind = 'accuracy'\nquantity = 'max_error_laplacian'\n"
             "op = '<='\nbound = -1\nmode = 'large'\n")
    p = write_spec(tmp_path, operator_spec('"domain.spacing" = [2.0, 1.0]', extra=large))
    study = specs.load(p, tier="large")
    assert [t.params["scene"]["domain"]["size"] for t in study.tasks] == [[32, 32]]
    assert len(specs.load(p).tasks) == 2
    cmd = [sys.executable, "-m", "sphch.cli", "study", str(p), "--workers", "1", "--no-progress"]
    out = subprocess.run([*cmd, "--out", str(tmp_path / "f")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr  # the large tier's gate does not apply
    out = subprocess.run([*cmd, "--tier", "large", "--out", str(tmp_path / "l")], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 1 and "large only" in out.stdout, out.stdout + out.stderr
    page = (tmp_path / "l" / "t.html").read_text()
    assert "(large)" in page and "no estimate for this tier" in page  # not the full tier's estimate
    with pytest.raises(specs.SpecError, match="tier 'huge'"):
        specs.load(p, tier="huge")
    assert specs.has_section(p, "large") and not specs.has_section(p, "reduced")


def test_the_large_tier_holds_the_full_tier_of_the_studies_it_enlarges():
    """Stability, time accuracy and work precision: the large tier runs every task of the full one and more."""
    for name in ("stability", "time-accuracy", "work-precision"):
        full, large = ({t.key for t in specs.load(name, tier=tier).tasks} for tier in ("full", "large"))
        assert full < large, name


def test_the_large_paper_periodic_ensembles_are_the_big_boxes():
    """fd and spectral on at least 512^2, fem and SPH on at least 256^2 (fd there too, as their reference from
    the same fields), to t = 30000, at least 4 seeds each."""
    study = specs.load("paper-periodic", tier="large")
    members, largest = {}, {}
    for t in study.tasks:
        sc = t.params["scene"]
        side = min(sc["domain"]["size"])
        assert sc["time"]["t_end"] == 30000 and side >= 256, t.labels
        largest[t.method] = max(largest.get(t.method, 0), side)
        members.setdefault((t.labels["group"], t.method), set()).add(t.key)
    assert set(largest) == {"fd", "spectral", "fem", "sph"}
    assert min(largest["fd"], largest["spectral"]) >= 512 and min(largest["fem"], largest["sph"]) >= 256
    assert min(len(k) for k in members.values()) >= 4


def test_a_key_changes_with_the_version_of_a_numerical_library(paper_periodic, monkeypatch):
    from studies import task as task_mod

    t = Task("studies.tasks.simulation:simulate", {"scene": paper_periodic.data, "method": "fem"})
    before = t.key
    real = provenance.versions()
    assert set(provenance.NUMERICAL) <= set(real)
    for lib in provenance.NUMERICAL:
        monkeypatch.setattr(provenance, "versions", lambda lib=lib: dict(real, **{lib: real[lib] + ".post1"}))
        task_mod._key.cache_clear()
        assert t.key != before, lib
    monkeypatch.setattr(provenance, "versions", lambda: dict(real, pandas="0.0"))  # not numerical
    task_mod._key.cache_clear()
    assert t.key == before
    task_mod._key.cache_clear()


def test_the_operator_task_takes_the_cosine_mode_along_free_sides():
    """Spectral's cosine basis holds cos(pi x/L) cos(pi y/L) exactly: errors at round-off, no leak."""
    from studies.tasks.operators import operator_error

    sc = scenes_load("paper_free_surface", {"domain.size": [16, 16]})
    summary, _ = operator_error.run(scene=sc.data, method="spectral", mode=1)
    assert summary["status"] == "ok"
    assert max(summary["errors"].values()) < 1e-11 and summary["mass_leak"] < 1e-15, summary
    sc = scenes_load("paper_free_surface", {"domain.size": [16, 16], "domain.spacing": 0.5})
    summary, _ = operator_error.run(scene=sc.data, method="fd", mode=1)
    k = math.pi / 16
    # the 5-point stencil's eigenvalue of this mode: 2 (2 - 2 cos(k h)) / h^2 against 2 k^2
    expected = abs((2 - 2 * math.cos(k * 0.5)) / 0.25 / k**2 - 1)
    assert math.isclose(summary["errors"]["laplacian_max"], expected, rel_tol=1e-6), summary["errors"]


def scenes_load(name, overrides):
    from sphch import scene as scenes

    return scenes.load(specs.SCENES / f"{name}.toml", overrides)


GRID_SPEC = operator_spec('"domain.spacing" = [2.0, 1.0, 0.5, 0.25, 0.125]', methods='["fd", "spectral"]', size=32)


def test_a_spectral_operator_at_round_off_is_exact_not_of_negative_order(tmp_path):
    from studies.analyses import convergence
    from studies.results import Results
    from studies.store import Store
    from studies.task import execute

    study = specs.load(write_spec(tmp_path, GRID_SPEC))
    done = {t.key: execute(t.func, t.params)[0] for t in study.tasks}
    spectral = sorted((t for t in study.tasks if t.method == "spectral"),
                      key=lambda t: -t.params["scene"]["domain"]["spacing"])
    eps = np.finfo(float).eps
    for t in spectral:
        # lap_bound = 2 (pi/h)^2 and k^2 = 2 (2 pi/32)^2 on the diagonal mode, so the scale is eps (N/2)^4
        n = 32 / t.params["scene"]["domain"]["spacing"]
        assert done[t.key]["roundoff"]["biharmonic"] == pytest.approx(eps * (n / 2) ** 4, rel=1e-9)
    errors = [done[t.key]["errors"]["biharmonic_rms"] for t in spectral]
    # the premise: the exact operator's error grows with N, past any fixed floor (an order fit reads about -4)
    assert errors[-1] > 1e-9 and orders([2.0, 1.0, 0.5, 0.25, 0.125], errors, 0.1)["fit"] < -3
    page = convergence.build(study, Results(study.tasks, Store(tmp_path / "store"), done))
    q = page.quantities.set_index(["quantity", "method"])
    assert math.isnan(q.loc[("order_biharmonic", "spectral"), "value"])
    assert q.loc[("order_biharmonic", "spectral"), "note"].startswith("exact to round-off")
    assert q.loc[("order_biharmonic", "fd"), "value"] == pytest.approx(2.0, abs=0.05)  # (k h)^2 / 12: second order
    bih = next(c.text for c in page.conclusions if "biharmonic" in c.text)
    assert "spectral exact to round-off" in bih and "fd at order 2.00" in bih and "order -" not in bih


def test_an_error_above_its_round_off_scale_still_gives_its_order():
    h = np.array([2.0, 1.0, 0.5, 0.25])
    scale = 1e-16 * (32 / h) ** 4  # a round-off scale growing like N^4, as a biharmonic's does
    o = orders(h, 1e-4 * h**2, 0.1, 10 * scale)
    assert o["fit"] == pytest.approx(2.0) and o["roundoff"] == 0
    o = orders(h, 5 * scale, 0.1, 10 * scale)
    assert math.isnan(o["fit"]) and o["roundoff"] == 4 and o["points"] == 0


def test_a_stability_window_outside_the_run_is_refused_naming_its_key(tmp_path):
    text = """
[study]
name = "s"
title = "t"
analysis = "stability"
estimate_s = 1
[study.options]
window_fraction = {f}
[[runs]]
name = "case"
scene = "paper_periodic"
methods = ["spectral"]
set = {{ "domain.size" = [16, 16] }}
"""
    assert specs.load(write_spec(tmp_path, text.format(f=0.5))).options["window_fraction"] == 0.5
    for bad in (1.5, 1, -0.1):  # [f t_end, t_end] must be a window inside the run
        with pytest.raises(SceneError, match="study.options.window_fraction"):
            specs.load(write_spec(tmp_path, text.format(f=bad)))
