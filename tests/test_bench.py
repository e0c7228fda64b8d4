"""The benchmarks' timing rules on tiny sizes: like divided by like over the same span, no profiler
while timing, min and median of repeated measurements. Times themselves are never asserted."""

from __future__ import annotations

import subprocess
import sys

from bench import bench_cost, common
from sphch import schemes


def test_the_explicit_ratio_divides_time_loop_by_time_loop_over_the_same_span(monkeypatch):
    spans, profiled = [], []
    real = schemes.integrate

    def spy(disc, fe, wall, c0, times, scheme, progress=None):
        spans.append((scheme["scheme"], times[-1]))
        profiled.append(sys.getprofile() is not None)
        return real(disc, fe, wall, c0, times, scheme, progress)

    monkeypatch.setattr(schemes, "integrate", spy)
    sc = common.paper("paper_periodic", **{"domain.size": [16, 16]})
    explicit, adaptive, ratio = common.explicit_ratio(sc, "spectral", 0.05)
    assert {t for _, t in spans} == {0.05}  # both schemes, every repetition, over [0, 0.05]
    assert {s for s, _ in spans} == {"explicit-euler", sc["time"]["scheme"]}
    assert len(spans) == 2 * (common.REPEAT + 1) and not any(profiled)
    assert "50 steps" in explicit["note"]  # dt = 0.001 over the span
    assert ratio["value"] == explicit["value"] / adaptive["value"]
    assert "median" in explicit["note"] and "median" in adaptive["note"]


def test_the_cost_probe_times_steady_steps_apart_from_the_profiled_pass():
    got = bench_cost.probe("spectral", 32)
    assert "error" not in got, got
    assert got["steps_timed"] == round((bench_cost.LONG - bench_cost.SHORT) / 0.25)
    assert 0 < got["step_cpu"] <= got["step_cpu_median"]
    assert 0 < got["library_share"] < 1


def test_the_baseline_tree_comes_from_git_history_or_says_why_not(tmp_path, monkeypatch):
    """bench_schemes times the default against the tree of the commit the time-integration work started
    from; a clone without it reports that instead of a ratio."""
    from bench import bench_schemes
    have = subprocess.run(["git", "-C", str(bench_schemes.ROOT), "cat-file", "-e",
                           f"{bench_schemes.BASELINE}^{{commit}}"], capture_output=True).returncode == 0
    if have:
        assert bench_schemes.baseline_tree(tmp_path / "old") is None
        assert (tmp_path / "old" / "sphch" / "run.py").is_file()
        assert (tmp_path / "old" / "studies" / "scenes" / "paper_periodic.toml").is_file()
    monkeypatch.setattr(bench_schemes, "BASELINE", "0000000")
    why = bench_schemes.baseline_tree(tmp_path / "none")
    assert why is not None and "0000000" in why


def test_the_baseline_ratio_alternates_the_trees_and_divides_the_fastest_runs(monkeypatch):
    from bench import bench_schemes

    calls = []
    new_walls, old_walls = iter([5.0, 4.0, 6.0] * 4), iter([4.5, 5.5, 5.0] * 4)

    def new(sc, method):
        calls.append("new")
        return {"status": "ok", "steps": 1, "newton_iterations": 1, "krylov_iterations": 1}, next(new_walls)

    def old(where, method):
        calls.append("old")
        return {"wall": next(old_walls), "status": "ok", "steps": 2}

    monkeypatch.setattr(bench_schemes, "baseline_tree", lambda where: None)
    monkeypatch.setattr(bench_schemes, "_wall", new)
    monkeypatch.setattr(bench_schemes, "baseline_wall", old)
    rows = bench_schemes._baseline_rows(None)
    assert len(rows) == len(bench_schemes.METHODS)
    assert calls[: 2 * common.REPEAT] == ["new", "old"] * common.REPEAT
    assert all(r["value"] == 4.0 / 4.5 for r in rows)
    assert "ratio of the medians 1" in rows[0]["note"]  # 5.0 / 5.0


def test_the_disorder_ratio_alternates_lattice_and_disorder_and_divides_the_minima(monkeypatch):
    from bench import bench_sph

    calls, cpus = [], {0.0: iter([10.0, 8.0, 9.0]), 0.05: iter([13.0, 14.0, 11.0])}

    def run_cpu(sc):
        d = sc["sph"]["disorder"]
        calls.append(d)
        return {"status": "ok", "steps": 1, "solver_stats": {"solver": "cg"}}, next(cpus[d])

    tiny = common.paper("paper_periodic", **{"domain.size": [16, 16], "time.t_end": 5.0, "time.outputs": [5.0]})
    summary, cpu = bench_sph._run_cpu(tiny)  # the real one, once, on a tiny box
    assert summary["status"] == "ok" and cpu > 0
    monkeypatch.setattr(bench_sph, "_run_cpu", run_cpu)
    rows = bench_sph._disorder_side_by_side(common.paper("paper_periodic"))
    assert calls == [0.0, 0.05] * common.REPEAT  # pairs back to back
    ratio = next(r for r in rows if r["unit"] == "x")
    assert ratio["value"] == 11.0 / 8.0
    assert "1.22, 1.30, 1.75" in ratio["note"]  # each pair's own ratio, sorted: 11/9, 13/10, 14/8
    assert next(r for r in rows if r["unit"] == "bool")["value"] == 1.0
