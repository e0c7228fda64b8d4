"""The result store: a result is trusted only when intact; concurrent and killed writers lose nothing."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from studies import spec as specs
from studies.runner import compute
from studies.store import Store

from .conftest import operator_spec, write_spec

SPHCH = [sys.executable, "-m", "sphch.cli"]

# Spectral runs of about a second each, so that a kill lands between results.
SIMULATION_SPEC = """
[study]
name = "kill-test"
title = "kill test"
analysis = "coarsening"
estimate_s = 10
options = {{ snapshots = [0, 100], window = [50, 150], reference = "spectral" }}

[[runs]]
name = "grid"
scene = "paper_periodic"
methods = ["spectral"]
set = {{ "domain.size" = [32, 32], "time.t_end" = 150, "time.outputs" = [50, 100, 150] }}
sweep = {{ "initial.seed" = {seeds} }}
"""


def sealed(store: Path) -> dict[str, float]:
    """key -> mtime of the seal of every sealed result."""
    return {p.parent.name: p.stat().st_mtime_ns for p in store.glob("*/*/seal.json")}


def test_roundtrip_and_every_kind_of_damage_is_detected(tmp_path):
    st = Store(tmp_path)
    key = "ab" + "0" * 62
    arrays = {"c": np.linspace(0, 1, 12).reshape(3, 4)}
    st.write(key, {"status": "ok", "reason": "", "x": 1.5}, arrays)
    summary, got = st.read(key)
    assert summary["x"] == 1.5 and summary["key"] == key and np.array_equal(got["c"], arrays["c"])
    d = st.path(key)
    original = {f: (d / f).read_bytes() for f in ("summary.json", "fields.npz", "seal.json")}

    def damaged(name, data):
        (d / name).write_bytes(data)
        bad = st.read(key)
        for f, b in original.items():
            (d / f).write_bytes(b)
        assert st.read(key) is not None
        return bad

    s = original["summary.json"]
    assert damaged("summary.json", s[: len(s) // 2]) is None               # truncated
    assert damaged("summary.json", s.replace(b"1.5", b"2.5")) is None      # a digit changed, still valid JSON
    f = original["fields.npz"]
    assert damaged("fields.npz", f[:-10]) is None                          # truncated archive
    assert damaged("fields.npz", f[:40] + bytes([f[40] ^ 1]) + f[41:]) is None  # one bit flipped
    assert damaged("seal.json", b"{}") is None
    assert damaged("seal.json", json.dumps({"key": "cd" + key[2:], "summary_sha256": "x"}).encode()) is None
    (d / "seal.json").unlink()
    assert st.read(key) is None                                            # unsealed: not trusted


def test_a_damaged_result_is_recomputed_and_the_rest_is_not(tmp_path):
    study = specs.load(write_spec(tmp_path, operator_spec('"params.mode" = [1, 2, 3]', name="store-test")))
    st = Store(tmp_path / "store")
    out = compute(study.tasks, st, workers=1, progress=False, log=lambda *_: None)
    assert out.computed == 3
    for t in study.tasks:  # closed form: spectral differentiation of a resolved mode is exact
        assert st.summary(t.key)["errors"]["laplacian_max"] < 1e-12
    victim = study.tasks[1].key
    before = sealed(st.root)
    blob = (st.path(victim) / "fields.npz").read_bytes()
    (st.path(victim) / "fields.npz").write_bytes(blob[: len(blob) // 3])
    out = compute(study.tasks, st, workers=1, progress=False, log=lambda *_: None)
    assert (out.stored, out.computed) == (2, 1)
    after = sealed(st.root)
    assert after[victim] != before[victim]
    assert all(after[k] == before[k] for k in before if k != victim)
    assert st.has(victim)


def test_nothing_missing_starts_no_cluster(tmp_path, monkeypatch):
    study = specs.load(write_spec(tmp_path, operator_spec('"params.mode" = [1]', name="store-test")))
    st = Store(tmp_path / "store")
    compute(study.tasks, st, workers=1, progress=False, log=lambda *_: None)
    import studies.runner as runner

    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started with nothing to compute")

    monkeypatch.setattr(runner, "_client", no_cluster)
    out = compute(study.tasks, st, workers=1, progress=False, log=lambda *_: None)
    assert (out.stored, out.computed) == (1, 0)


def test_stored_only_computes_nothing_takes_no_lock_and_shows_the_rest_pending(tmp_path, monkeypatch):
    study = specs.load(write_spec(tmp_path, operator_spec('"params.mode" = [1, 2]', name="store-test")))
    st = Store(tmp_path / "store")
    compute(study.tasks[:1], st, workers=1, progress=False, log=lambda *_: None)
    import studies.runner as runner

    def refused(*a, **k):
        raise AssertionError("--stored-only started a cluster or took the lock")

    monkeypatch.setattr(runner, "_client", refused)
    monkeypatch.setattr(Store, "lock", refused)  # a long study may hold it
    out = compute(study.tasks, st, progress=False, log=lambda *_: None, stored_only=True)
    assert (out.stored, out.computed) == (1, 0)
    (pending,) = out.transient.values()
    assert pending["unavailable"] and "--stored-only" in pending["reason"]


def _computing(stdout: str) -> int:
    return int(re.search(r"computing (\d+)", stdout).group(1))


def test_two_study_processes_on_one_folder_share_it(tmp_path):
    spec = write_spec(tmp_path, operator_spec('"params.mode" = [1, 2, 3, 4]', name="store-test"))
    out = tmp_path / "out"
    cmd = [*SPHCH, "study", str(spec), "--out", str(out), "--workers", "1", "--no-progress"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), results
    computed = sorted(_computing(o) for o, _ in results)
    assert computed == [0, 4]  # whichever came second waited for the lock, then found every run stored
    st = Store(out / "store")
    study = specs.load(spec)
    assert all(st.has(t.key) for t in study.tasks)
    assert not list(st.root.glob("*/*/.*.tmp"))


def test_a_study_killed_part_way_loses_nothing_and_recomputes_only_the_rest(tmp_path):
    spec = write_spec(tmp_path, SIMULATION_SPEC.format(seeds="[1, 2, 3, 4, 5, 6, 7, 8]"))
    out = tmp_path / "out"
    cmd = [*SPHCH, "study", str(spec), "--out", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    try:
        while len(sealed(out / "store")) < 2:
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, "no result within 300 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the study, its scheduler and its workers
        proc.wait()
    before = sealed(out / "store")
    assert 2 <= len(before) < 8
    study = specs.load(spec)
    st = Store(out / "store")
    trusted = [t.key for t in study.tasks if st.has(t.key)]
    assert sorted(trusted) == sorted(before)  # whatever else the kill left is not trusted

    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert _computing(again.stdout) == 8 - len(before)
    after = sealed(out / "store")
    assert len(after) == 8 and all(after[k] == before[k] for k in before)
    assert (out / "kill-test.html").exists() and (out / "index.html").exists()
    assert "kill-test" in (out / "index.html").read_text()


def test_the_cluster_a_study_starts_runs_its_workers_without_the_profiler_and_with_large_malloc_thresholds(
        monkeypatch):
    """The local cluster's workers run with LOCAL_CLUSTER's settings, not dask's defaults, whose
    profiler samples every running task's stack every 10 ms, and whose MALLOC_TRIM_THRESHOLD_ maps
    every large array afresh; glibc's adaptive thresholds, left alone, map a 512^2 run's arrays afresh
    too, so the workers get fixed ones."""
    import os

    import dask
    import dask.distributed  # noqa: F401 - loads distributed's defaults into dask.config

    import studies.runner as runner

    assert dask.config.get("distributed.worker.profile.enabled")  # dask's default, outside the cluster
    assert dask.config.get("distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_") == 65536
    # a cluster started with dask's defaults sets it in the starting process's environment
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with runner._client(None, 1) as client:
        (got,) = client.run(lambda: {k: dask.config.get(k) for k in runner.LOCAL_CLUSTER}).values()
        (env,) = client.run(lambda: [os.environ.get(f"MALLOC_{k}_THRESHOLD_") for k in ("TRIM", "MMAP")]).values()
    assert got == runner.LOCAL_CLUSTER
    assert not got["distributed.worker.profile.enabled"]
    assert env == [str(256 * 2**20), str(64 * 2**20)]


def test_a_closing_worker_drops_only_the_heartbeat_race_record(monkeypatch):
    """The local cluster's workers carry QuietClose; it drops the heartbeat failure once its worker is
    closing (distributed's close races an in-flight heartbeat) and lets every other record through."""
    import logging
    from types import SimpleNamespace

    from distributed.core import Status

    import studies.runner as runner

    with runner._client(None, 1) as client:
        assert list(client.run(lambda dask_worker: runner.QuietClose.name in dask_worker.plugins).values()) == [True]
    log = logging.getLogger("distributed.worker")
    monkeypatch.setattr(log, "filters", [])
    worker = SimpleNamespace(status=Status.running)
    runner.QuietClose().setup(worker)

    def kept(msg: str) -> bool:
        return bool(log.filter(log.makeRecord(log.name, logging.ERROR, __file__, 0, msg, (), None)))

    heartbeat = "Failed to communicate with scheduler during heartbeat."
    assert kept(heartbeat) and kept("Worker stream died during communication")
    for worker.status in (Status.closing, Status.closing_gracefully, Status.closed):
        assert not kept(heartbeat) and kept("Worker stream died during communication")


def test_a_study_runs_on_an_existing_scheduler(tmp_path):
    from dask.distributed import LocalCluster

    spec = write_spec(tmp_path, operator_spec('"params.mode" = [1, 2]', name="store-test"))
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                      dashboard_address=None) as cluster:
        got = subprocess.run([*SPHCH, "study", str(spec), "--out", str(out), "--scheduler",
                              cluster.scheduler_address, "--no-progress"], capture_output=True, text=True,
                             timeout=300)
        assert got.returncode == 0, got.stderr
        assert _computing(got.stdout) == 2
        assert "sphch" in cluster.scheduler.task_prefixes  # the runs went through this scheduler
    st = Store(out / "store")
    assert all(st.has(t.key) for t in specs.load(spec).tasks)


def test_stored_only_pages_a_study_part_way_with_its_ensemble_gates_pending(tmp_path):
    """An ensembles-only study (as the large tier is), two of three seeds stored: the page shows the third as
    pending and the ensemble's gate waits for it instead of judging two seeds."""
    gate = ("\n[[gates]]\nname = 'ensemble exponent'\nkind = 'accuracy'\nquantity = 'ensemble_exponent_contour'\n"
            "where = { method = 'spectral' }\nreduce = 'only'\nop = 'within'\nbound = -0.333\ntol = 10\n")
    out = tmp_path / "out"
    part = write_spec(tmp_path, SIMULATION_SPEC.format(seeds="[1, 2]") + gate, name="part.toml")
    whole = write_spec(tmp_path, SIMULATION_SPEC.format(seeds="[1, 2, 3]") + gate, name="whole.toml")
    cmd = [*SPHCH, "study", "--out", str(out), "--workers", "1", "--no-progress"]
    assert subprocess.run([*cmd, str(part)], capture_output=True, text=True, timeout=600).returncode == 0
    look = subprocess.run([*cmd, str(whole), "--stored-only"], capture_output=True, text=True, timeout=600)
    assert look.returncode == 0 and "computing" not in look.stdout, look.stdout + look.stderr
    (g,) = json.loads((out / "kill-test" / "gates.json").read_text())
    assert g["status"] == "pending"
    assert "not computed yet" in (out / "kill-test.html").read_text()
    assert len(sealed(out / "store")) == 2
