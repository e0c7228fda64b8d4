"""The simulation task: one scene, one method, through ``sphch.run.simulate``."""

from __future__ import annotations

from sphch import run, scene as scenes

from ..task import TaskFunction


def _simulate(scene: dict, method: str) -> tuple[dict, dict]:
    sc = scenes.validate(scene, "<study>")
    return run.simulate(sc, method, progress=False)


simulate = TaskFunction(run=_simulate, params={})
