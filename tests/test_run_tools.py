"""sphch plot, sphch compare, sphch.load and studies.load, checked against numbers computed
directly from the files a run writes."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pandas as pd
import pytest

import sphch
import studies
from sphch import cli, compare, metrics, wetting
from sphch import scene as scenes
from sphch.run import simulate

PERIODIC = """
[domain]
size = [24, 24]
boundary = "periodic"

[initial]
c0 = 0.4
amplitude = 0.05

[time]
t_end = 30.0
outputs = [5.0, 10.0, 20.0]
"""

DROPLET = """
[domain]
size = [32, 24]
boundary = { left = "periodic", right = "periodic", bottom = "wall", top = "free" }

[wall]
contact_angle = 90.0

[initial]
kind = "box"
lower = [8.0, 0.0]
upper = [24.0, 10.0]
edge = 1.0

[time]
t_end = 1000.0
outputs = [10.0, 100.0, 400.0]
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """fd and spectral on the periodic scene, fd on the droplet, and their printed reports."""
    base = tmp_path_factory.mktemp("runs")
    (base / "p.toml").write_text(PERIODIC)
    (base / "d.toml").write_text(DROPLET)
    printed = {}
    for name, scene, method in (("fd", "p", "fd"), ("spectral", "p", "spectral"), ("drop", "d", "fd")):
        assert cli.main(["run", str(base / f"{scene}.toml"), "--method", method, "--out", str(base / name)]) == 0
    return base


def npz(run):
    with np.load(run / "fields.npz") as z:
        return {k: z[k] for k in z.files}


def summary(run):
    return json.loads((run / "summary.json").read_text())


def test_load_gives_the_fields_and_series_of_the_files(runs):
    ds = sphch.load(runs / "fd")
    f, s = npz(runs / "fd"), summary(runs / "fd")
    assert ds["c"].dims == ("time", "y", "x")
    np.testing.assert_array_equal(ds["c"].values, f["c"])
    np.testing.assert_array_equal(ds["time"].values, f["times"])
    np.testing.assert_array_equal(ds["x"].values, f["x"])
    np.testing.assert_array_equal(ds["y"].values, f["y"])
    for name in ("energy", "mass", "c_min", "c_max", "omega_canny", "omega_contour"):
        np.testing.assert_array_equal(ds[name].values, s[name])
    assert ds.attrs["method"] == "fd" and ds.attrs["steps"] == s["steps"]
    assert ds.attrs["exponent_contour.exponent"] == s["exponent_contour"]["exponent"] or \
        np.isnan(s["exponent_contour"]["exponent"])
    assert "contact_angle_bottom" not in ds


def test_load_refuses_a_directory_without_a_result(tmp_path):
    with pytest.raises(sphch.dataset.ResultError, match="not a complete result"):
        sphch.load(tmp_path)


def test_a_wall_run_records_and_prints_the_contact_angle_of_each_wall_side(runs, capsys):
    s, f = summary(runs / "drop"), npz(runs / "drop")
    assert list(s["contact_angle"]) == ["bottom"]
    angles = s["contact_angle"]["bottom"]
    assert len(angles) == len(s["times"])
    # measured again from the stored field, independently of the run
    again = wetting.contact_angle(f["c"][-1], 1.0, (True, False), "bottom")
    assert angles[-1] == pytest.approx(np.mean(again), abs=1e-9)
    assert abs(angles[-1] - 90.0) < 5.0
    assert sphch.load(runs / "drop")["contact_angle_bottom"].values[-1] == angles[-1]
    assert cli.main(["run", str(runs / "d.toml"), "--method", "fd", "--out", str(runs / "drop")]) == 0
    assert f"contact angle (bottom wall) at t = 1000: {angles[-1]:.2f} degrees" in capsys.readouterr().out


def images(html: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', html)]


def self_contained(html: str) -> bool:
    """No source or link outside the page: every src is inlined, no address anywhere in the text."""
    text = re.sub(r'src="data:image/png;base64,[^"]+"', "", html)
    return not re.search(r'(src|href)=', text) and not re.search(r"https?:|www\.", text)


@pytest.mark.parametrize("name,figures", [("fd", 5), ("drop", 5)])
def test_plot_writes_a_self_contained_page(runs, name, figures):
    assert cli.main(["plot", str(runs / name)]) == 0
    html = (runs / name / "plot.html").read_text()
    pngs = images(html)
    assert len(pngs) == figures and all(p.startswith(b"\x89PNG") for p in pngs)
    assert self_contained(html)
    assert ("Contact angle" in html) == (name == "drop")
    assert ("structure factor" in html) == (name == "fd")
    out = runs / "elsewhere.html"
    assert cli.main(["plot", str(runs / name), "--out", str(out)]) == 0 and out.is_file()


def test_epsilon_and_distance_of_a_run_against_itself_are_zero(runs):
    ds = sphch.load(runs / "fd")
    got = compare.compare(ds, ds, "a", "b")
    assert np.all(got.l2 == 0.0)
    ok = ds.omega_contour.values > 0
    assert ok.any() and np.all(got.epsilon_contour[ok] == 0.0)


def test_compare_gives_the_distance_computed_from_the_files(runs, tmp_path, monkeypatch):
    a, b = npz(runs / "spectral"), npz(runs / "fd")
    got = compare.compare(sphch.load(runs / "spectral"), sphch.load(runs / "fd"), "spectral", "fd")
    np.testing.assert_array_equal(got.times, b["times"])
    direct = [np.sqrt(np.sum((a["c"][k] - b["c"][k]) ** 2)) / np.sqrt(np.sum((b["c"][k] - b["c"][k].mean()) ** 2))
              for k in range(len(b["times"]))]
    np.testing.assert_allclose(got.l2, direct, rtol=1e-12)
    assert np.all(np.array(direct)[1:] > 0)
    sa, sb = summary(runs / "spectral"), summary(runs / "fd")
    om_a, om_b = np.array(sa["omega_contour"]), np.array(sb["omega_contour"])
    ok = om_b > 0
    np.testing.assert_allclose(got.epsilon_contour[ok], (om_a[ok] - om_b[ok]) ** 2 / om_b[ok] ** 2, rtol=1e-12)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["compare", str(runs / "fd"), str(runs / "spectral")]) == 0
    html = (tmp_path / "compare.html").read_text()
    assert len(images(html)) == 5 and self_contained(html)
    # the reference given apart from the runs is compared against, and shown, too
    assert cli.main(["compare", str(runs / "spectral"), "--reference", str(runs / "fd"), "--out", "c.html"]) == 0
    html = (tmp_path / "c.html").read_text()
    rows = re.findall(r"<tr>\s*<td>([^<]*)</td>", html)
    assert rows[:2] == ["fd", "spectral"]  # the runs table: the reference first
    assert rows[2:] == ["spectral"] * len(direct)  # one row per common output time


def test_compare_refuses_runs_on_different_grids_or_without_common_times(runs, tmp_path, capsys):
    code = cli.main(["compare", str(runs / "fd"), str(runs / "drop"), "--out", str(tmp_path / "x.html")])
    assert code == 2 and "different grids" in capsys.readouterr().err
    other = tmp_path / "other"
    assert cli.main(["run", str(runs / "p.toml"), "--method", "fd", "--out", str(other), "--set", "time.t_end=7",
                     "--set", "time.outputs=[3.0]"]) == 0
    capsys.readouterr()
    code = cli.main(["compare", str(runs / "fd"), str(other), "--out", str(tmp_path / "x.html")])
    assert code == 2 and "share no output time" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_relative_l2_is_nan_for_a_uniform_reference():
    assert np.isnan(metrics.relative_l2(np.ones((4, 4)), np.ones((4, 4))))


def test_the_study_loader_returns_the_parquet_tables(tmp_path):
    results = pd.DataFrame({"method": ["fd", "sph"], "wall_time_s": [0.5, 2.0]})
    quantities = pd.DataFrame({"quantity": ["epsilon"], "value": [1e-3]})
    (tmp_path / "demo").mkdir()
    results.to_parquet(tmp_path / "demo" / "results.parquet", index=False)
    quantities.to_parquet(tmp_path / "demo" / "quantities.parquet", index=False)
    got = studies.load(tmp_path, "demo")
    pd.testing.assert_frame_equal(got.results, results)
    pd.testing.assert_frame_equal(got.quantities, quantities)
    with pytest.raises(FileNotFoundError, match="allowed are the studies written there: demo"):
        studies.load(tmp_path, "nothere")


def test_a_run_takes_the_measurements_its_scene_calls_for(runs):
    noise, drop = summary(runs / "fd"), summary(runs / "drop")
    # the periodic noise run coarsens: Omega both ways, the structure factor's length and their
    # exponents, no wall, no free side
    assert noise["observables"] == ["interface", "coarsening"]
    assert len(noise["omega_canny"]) == len(noise["times"]) and "exponent_canny" in noise
    assert len(noise["length_sk"]) == len(noise["times"]) and "exponent_length" in noise
    assert noise["length_sk"][-1] == pytest.approx(metrics.structure_length(npz(runs / "fd")["c"][-1], 1.0,
                                                                            (True, True)))
    assert "contact_angle" not in noise and "shape" not in noise
    # the droplet on a wall: the contact angle and the interface, no coarsening fit
    assert drop["observables"] == ["interface", "contact_angle"]
    assert "omega_canny" not in drop and "exponent_contour" not in drop and "length_sk" not in drop
    f = npz(runs / "drop")
    assert drop["omega_contour"][-1] == pytest.approx(metrics.omega_contour(f["c"][-1], 1.0, (True, False)))
    # what is not measured loads as NaN, and plotting the run still works
    assert np.isnan(sphch.load(runs / "drop")["omega_canny"].values).all()


def test_a_scene_with_free_surfaces_records_its_final_shape():
    from sphch import observables

    sc = scenes.validate({"domain": {"size": [16.0, 16.0], "boundary": "free"},
                          "initial": {"kind": "expression", "expr": "0.5 + 0.4*tanh((y - 8)/2)"},
                          "time": {"t_end": 1.0, "outputs": [1.0]}})
    assert observables.called_for(sc) == ("interface", "shape")
    s, _ = simulate(sc, "fd", progress=False)
    assert s["shape"] == "layers" and s["observables"] == ["interface", "shape"]
