"""Shared helpers for the tests: scenes built in code, runs in temporary folders."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest

from sphch import scene as scenes
from sphch.thermo import FreeEnergy, WallLaw

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "studies" / "scenes"
SPHCH = [sys.executable, "-m", "sphch.cli"]


def pytest_collection_modifyitems(items):
    """Under `pytest -n N --dist loadgroup` (make test) every test that reads the reduced studies runs
    in one worker, so the studies are computed once."""
    for item in items:
        if "reduced" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("reduced"))


@pytest.fixture(scope="session")
def reduced(tmp_path_factory):
    """Every shipped study's reduced variant, computed once: (report folder, the finished process)."""
    out = tmp_path_factory.mktemp("reduced")
    got = subprocess.run([*SPHCH, "study-all", "--reduced", "--out", str(out), "--no-progress"],
                         capture_output=True, text=True, timeout=1500)
    # exit 1 is a failed gate, which test_studies_reduced reports; the pages are written either way
    assert got.returncode in (0, 1) and "Traceback" not in got.stderr, got.stdout[-3000:] + got.stderr[-3000:]
    return out, got


def make_scene(**sections) -> scenes.Scene:
    """A scene from keyword sections, e.g. make_scene(domain={...}, time={...})."""
    raw = {"domain": {"size": [32.0, 32.0]}}
    for k, v in sections.items():
        raw.setdefault(k, {}).update(v)
    return scenes.validate(raw)


# paper_droplet.toml's box [15, 35] x [0, 15] (0.99 in 0.01) with tanh edges of width 3 L0. The
# pointwise box cannot be run at spacing L0/2 by fd or consistent-mass fem: its one-cell jump
# drives c past 1 within t ~ 2e-4 (the log barrier is far too weak against the h^-4 biharmonic
# forcing), so the wetting tests start every method from the same box, smoothed.
SMOOTH_BOX = "0.01 + 0.98*0.125*(1 + tanh((x - 15)/1.5))*(1 + tanh((35 - x)/1.5))*(1 + tanh((15 - y)/1.5))"


# (contact angle, wall law) of the droplet tests; at 90 degrees both laws' wall energies vanish
# (cos 90 = 0), so the paper law there would repeat the cubic case
WALLS = [(60.0, "cubic"), (90.0, "cubic"), (120.0, "cubic"), (60.0, "paper"), (120.0, "paper")]


def droplet(angle: float, law: str) -> scenes.Scene:
    """The smoothed droplet at spacing L0/2 with the given wall, outputs at t = 5000 and 10000.

    By t = 5000 the angle has settled (fd and fem at 60 degrees, cubic law: 59.99 at t = 2500, then
    59.614, 59.611, 59.611 at 5000, 10000 and 20000)."""
    raw = copy.deepcopy(scenes.load(SCENES / "paper_droplet.toml").raw)
    raw["initial"] = {"kind": "expression", "expr": SMOOTH_BOX}
    raw["wall"].update(contact_angle=angle, law=law)
    raw["domain"]["spacing"] = 0.5
    raw["time"]["t_end"] = 10000.0
    raw["time"]["outputs"] = [5000.0, 10000.0]
    return scenes.validate(raw)


def young_angle(scene: scenes.Scene) -> float:
    """Young's law for the scene's wall energy: cos theta = (f_w(0) - f_w(1)) / sigma."""
    fe = FreeEnergy.from_scene(scene)
    return WallLaw.from_scene(scene, fe).young_angle(fe.interface_tension)


def mode_rate(fields, times, mode, mean: float | None = None, first: int = 0, last: int = -1) -> float:
    """Growth rate of one mode between two outputs, log(a_last / a_first) / (t_last - t_first).

    a_n is the projection of c_n - ``mean`` (None: each field's own mean) onto ``mode``, an array
    that broadcasts against every field; its normalisation cancels in the ratio.
    """
    import numpy as np

    amp = []
    for c in fields:
        w = np.broadcast_to(mode, np.shape(c))
        amp.append(float(np.sum((c - (np.mean(c) if mean is None else mean)) * w) / np.sum(w * w)))
    return math.log(amp[last] / amp[first]) / (times[last] - times[first])


def operator_spec(sweep: str, name: str = "t", extra: str = "", methods: str = '["spectral"]', size: int = 16) -> str:
    """A study spec of operator tasks (by default spectral on 16 x 16: milliseconds a task, exact to round-off)."""
    return f"""
[study]
name = "{name}"
title = "t"
analysis = "convergence"
estimate_s = 1
[[runs]]
name = "grid"
scene = "paper_periodic"
methods = {methods}
task = "studies.tasks.operators:operator_error"
set = {{ "domain.size" = [{size}, {size}] }}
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
