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


@pytest.fixture
def paper_periodic() -> scenes.Scene:
    return scenes.load(SCENES / "paper_periodic.toml")
