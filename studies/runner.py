"""Compute the tasks a study needs that the store lacks, on dask.distributed.

Under the store's lock: tasks whose method (or API) cannot be loaded are set aside
as pending, without starting anything (``stored_only``: every missing task, and no
lock); tasks with a sealed result are skipped; the
rest are submitted to a ``LocalCluster`` (``workers`` processes of one thread each)
or to the scheduler at ``scheduler``, and each result is written to the store as
soon as it arrives, so an interrupted study keeps every finished run. No cluster is
started when nothing is missing.
"""

from __future__ import annotations

import logging
import math
import os
import sys
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from typing import Iterable

from distributed import WorkerPlugin
from distributed.core import Status
from tqdm import tqdm

from .store import Store
from .task import Task, execute, failed


@dataclass
class Outcome:
    """What ``compute`` did, and the results it could not store (pending or lost with a worker)."""

    total: int = 0
    stored: int = 0
    computed: int = 0
    transient: dict = field(default_factory=dict)  # key -> summary


# dask's defaults serve a dashboard, which this harness does not show: the workers' profiler samples the
# running task's stack every 10 ms, and every process ticks its event loop every 20 ms and polls memory
# and system use every 0.1-0.5 s. That CPU is taken from the runs (docs/studies.md#cost).
# dask also starts its workers with MALLOC_TRIM_THRESHOLD_=65536, to hand freed memory back to the system
# at once; setting it also fixes glibc's mmap threshold, so every array above 128 KiB is mapped afresh
# and its pages faulted in again: in a one-worker cluster the seed's periodic run (fd) faulted 116 000 times
# with it and 55 without, and took 6.5 CPU-s against 5.1 (docs/studies.md#cost). glibc's own adaptive
# thresholds still churn on 512^2 boxes, whose runs hold many arrays of 2 MiB: spectral's to t = 300 faulted
# 4.1 million times and spent 9.5 of 48.7 CPU-s in the kernel, against 97 000 and 1.1 of 42.2 with arrays
# below 64 MiB taken from the heap and up to 256 MiB of its free top kept.
LOCAL_CLUSTER = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.nanny.pre-spawn-environ.MALLOC_MMAP_THRESHOLD_": 64 * 2**20,
                 "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": 256 * 2**20}


class QuietClose(WorkerPlugin):
    """A worker plugin against a race in distributed's ``Worker.close``, known upstream and still open:
    close stops the heartbeat's timer but not a heartbeat already in flight, then closes the
    connection that heartbeat waits on, which logs "Failed to communicate with scheduler during
    heartbeat" with two tracebacks after every result is in. This drops that one record once its
    worker is closing; a heartbeat that fails while the worker runs is still logged."""

    name = "sphch-quiet-close"
    HEARTBEAT = "Failed to communicate with scheduler during heartbeat"

    def setup(self, worker) -> None:
        closing = {Status.closing, Status.closing_gracefully, Status.closed}
        # not removed in teardown: close tears the plugins down before the race
        logging.getLogger("distributed.worker").addFilter(
            lambda r: not (worker.status in closing and r.getMessage().startswith(self.HEARTBEAT)))


@contextmanager
def _client(scheduler: str | None, workers: int | None):
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    # no dashboard; the scheduler's own HTTP endpoint on a free local port, not 8787, so that
    # two studies at once do not compete for it
    with dask.config.set(LOCAL_CLUSTER), \
            LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                         dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                         silence_logs=logging.ERROR, plugins=(QuietClose(),)) as cluster, Client(cluster) as client:
        yield client


STORED_ONLY = "not computed yet (--stored-only)"


def compute(tasks: Iterable[Task], store: Store, *, scheduler: str | None = None, workers: int | None = None,
            progress: bool = True, log=print, stored_only: bool = False) -> Outcome:
    """``stored_only``: compute nothing, and show what the store lacks as pending. It reads without the
    store's lock (results are sealed last, so a half-written one reads as missing), so that a long
    study's pages can be looked at while that study holds the lock."""
    unique = {t.key: t for t in tasks}
    out = Outcome(total=len(unique))
    with nullcontext() if stored_only else store.lock():
        missing = []
        for key, t in unique.items():
            if store.has(key):
                out.stored += 1
            elif why := t.unavailable():
                out.transient[key] = failed(why, unavailable=True)
            elif stored_only:
                out.transient[key] = failed(STORED_ONLY, unavailable=True)
            else:
                missing.append(t)
        log(f"{out.total} runs: {out.stored} stored, {len(out.transient)} pending "
            + ("(not computed: --stored-only)" if stored_only else
               f"(method unavailable), computing {len(missing)}"))
        if missing:
            _run(missing, store, out, scheduler, workers, progress)
    return out


def _work(t: Task) -> float:
    """A rough log cost of a task, so the longest start first and the last worker is not left alone
    with one long run: nodes times steps, steps t_end/dt for explicit Euler and sqrt(t_end/tolerance)
    for the adaptive schemes (second order: dt ~ sqrt(tolerance)); a spec's ``priority`` is added
    where this is far off. Only the order matters."""
    d, tm = t.params["scene"]["domain"], t.params["scene"]["time"]  # the resolved scene: every key is there
    nodes = d["size"][0] * d["size"][1] / d["spacing"] ** 2
    if tm["scheme"] == "explicit-euler":
        steps = tm["t_end"] / tm["dt"]
    else:
        steps = math.sqrt(tm["t_end"] / tm["tolerance"])
    return math.log10(max(nodes * steps, 1.0)) + t.priority


def _run(missing: list[Task], store: Store, out: Outcome, scheduler, workers, progress) -> None:
    from dask.distributed import as_completed

    with _client(scheduler, workers) as client:
        futures = {client.submit(execute, t.func, t.params, key=f"sphch-{t.key}", pure=False,
                                 priority=_work(t)): t for t in missing}
        with tqdm(total=len(futures), unit="run", desc="runs", disable=not progress, file=sys.stderr,
                  mininterval=1.0) as bar:
            for fut in as_completed(futures):
                t = futures[fut]
                try:
                    summary, arrays = fut.result()
                except Exception as exc:  # a worker lost (killed, out of memory): not the task's result
                    out.transient[t.key] = failed(f"worker lost: {type(exc).__name__}: {exc}")
                else:
                    if summary.get("unavailable"):
                        out.transient[t.key] = summary
                    else:
                        store.write(t.key, summary, arrays)
                        out.computed += 1
                fut.release()
                bar.update()
