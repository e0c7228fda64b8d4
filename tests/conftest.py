"""Shared helpers for the tests: scenes built in code, runs in temporary folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from sphch import scene as scenes

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "studies" / "scenes"


def make_scene(**sections) -> scenes.Scene:
    """A scene from keyword sections, e.g. make_scene(domain={...}, time={...})."""
    raw = {"domain": {"size": [32.0, 32.0]}}
    for k, v in sections.items():
        raw.setdefault(k, {}).update(v)
    return scenes.validate(raw)


def operator_spec(sweep: str, name: str = "t", extra: str = "") -> str:
    """A study spec of spectral operator tasks on 16 x 16: milliseconds a task, exact to round-off."""
    return f"""
[study]
name = "{name}"
title = "t"
analysis = "convergence"
estimate_s = 1
[[runs]]
name = "grid"
scene = "paper_periodic"
methods = ["spectral"]
task = "studies.tasks.operators:operator_error"
set = {{ "domain.size" = [16, 16] }}
sweep = {{ {sweep} }}
{extra}
"""


def write_spec(folder: Path, text: str, name: str = "spec.toml") -> Path:
    p = folder / name
    p.write_text(text)
    return p


@pytest.fixture
def paper_periodic() -> scenes.Scene:
    return scenes.load(SCENES / "paper_periodic.toml")
