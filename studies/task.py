"""Tasks: one unit of work of a study, identified by a hash of everything that determines it.

A task names a *task function* by its import path ("studies.tasks.simulation:simulate")
and gives it JSON-able parameters: always the resolved scene and a method name, plus
the function's own parameters. The function runs on a dask worker and returns
``(summary, arrays)``: a JSON-able dict with at least ``status`` (ok / diverged /
failed) and ``reason``, and a dict of numpy arrays; the runner stores both exactly
as ``sphch.run.write_result`` stores a simulation.

The key hashes the function's name, its parameters, the solver source
(``sphch.provenance.source_hash``), the source of the module that defines the
task function and the versions of Python and the numerical libraries
(``sphch.provenance.numerical_versions``), so editing a figure never invalidates a
stored run, and editing a solver or a task, or upgrading scikit-fem, always does.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import time
import traceback
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Callable

from sphch import provenance
from sphch.methods import MethodError, get
from sphch.scene import SceneError
from sphch.validation import Key


class Unavailable(Exception):
    """The method or API a task needs cannot be imported (yet); the run is shown as pending."""


def method_unavailable(method: str, params: dict) -> str | None:
    """Why ``method`` cannot be loaded, or None: the default ``requires`` of a task function."""
    try:
        get(method)
    except MethodError as exc:
        return str(exc)
    return None


@dataclass(frozen=True)
class TaskFunction:
    """What a spec's ``task = "module:name"`` points at.

    ``run(scene, method, **params) -> (summary, arrays)`` does the work on a worker;
    ``params`` declares its parameters (validated like scene keys); ``requires`` says
    cheaply, before any cluster starts, why the task cannot run at all (or None).
    """

    run: Callable[..., tuple[dict, dict]]
    params: dict[str, Key]
    requires: Callable[[str, dict], str | None] = method_unavailable


def resolve(path: str) -> TaskFunction:
    module, _, name = path.partition(":")
    try:
        obj = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SceneError(f"task = {path!r}: cannot be imported ({exc}); expected 'package.module:name' "
                         f"of a TaskFunction, e.g. 'studies.tasks.simulation:simulate'") from None
    if not isinstance(obj, TaskFunction):
        raise SceneError(f"task = {path!r}: {type(obj).__name__} is not a studies.task.TaskFunction")
    return obj


@cache
def module_hash(path: str) -> str:
    """SHA-256 of the source file of the module defining the task function ``path``."""
    mod = importlib.import_module(path.partition(":")[0])
    return hashlib.sha256(Path(mod.__file__).read_bytes()).hexdigest()[:16]


def canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


@dataclass(frozen=True)
class Task:
    func: str                       # "module:name" of a TaskFunction
    params: dict                    # scene (resolved data), method, and the function's parameters
    labels: dict = field(default_factory=dict)  # sweep coordinates for tables and figures; not hashed
    priority: float = 0.0  # added to the runner's cost estimate (order only); not hashed

    @property
    def method(self) -> str:
        return self.params["method"]

    @property
    def key(self) -> str:
        return _key(self.func, canonical(self.params))

    def unavailable(self) -> str | None:
        extra = {k: v for k, v in self.params.items() if k not in ("scene", "method")}
        return resolve(self.func).requires(self.method, extra)


@cache
def _key(func: str, params_json: str) -> str:
    ident = {"func": func, "params": params_json, "source": provenance.source_hash(),
             "task_source": module_hash(func), "libraries": provenance.numerical_versions()}
    return hashlib.sha256(canonical(ident).encode()).hexdigest()


def failed(reason: str, **extra) -> dict:
    return {"status": "failed", "reason": reason, **extra}


def execute(func: str, params: dict) -> tuple[dict, dict]:
    """Run a task on a worker. Whatever the task raises becomes a 'failed' result, so a sweep goes on."""
    started, t0, cpu0 = time.time(), time.perf_counter(), time.process_time()
    try:
        fn = resolve(func)
        summary, arrays = fn.run(**params)
    except Unavailable as exc:
        summary, arrays = failed(str(exc), unavailable=True), {}
    except (SceneError, MethodError) as exc:
        summary, arrays = failed(str(exc)), {}
    except Exception as exc:  # a task's bug must be recorded, not stop the other runs
        summary, arrays = failed(f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc()), {}
    summary.setdefault("wall_time_s", time.perf_counter() - t0)
    summary["cpu_time_s"] = time.process_time() - cpu0  # what a run costs on a shared machine
    summary["task_span_s"] = [started, time.time()]  # when on the worker, epoch seconds: how a sweep was scheduled
    summary.setdefault("code", {"source_hash": provenance.source_hash(), "task_source": module_hash(func),
                                "git": provenance.git_commit()})
    summary.setdefault("versions", provenance.versions())
    return summary, arrays
