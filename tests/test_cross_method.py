"""All methods solve the same problem: each converges toward the finest spectral solution.

A smooth deterministic scene (a few low modes of amplitude 0.05 about c0 = 0.4) is
solved at spacing h, h/2 (and h/4 in the slow version) by every method, sampled to the
common grid of spacing 1, and compared with the spectral solution at the finest
spacing. All runs take the same fixed steps of the linearly stabilised BDF2 (dt_max = dt, a
tolerance that never rejects; a linear scheme, so no Newton tolerance enters), so the time
discretisation is the same and the differences are spatial.
"""

import math

import numpy as np
import pytest

from sphch import run

from .conftest import make_scene

MODES = "0.4 + 0.05*cos(2*pi*x/Lx) + 0.05*sin(2*pi*2*y/Ly) + 0.05*cos(2*pi*(x + y)/Lx)"


def smooth_scene(L: float, t_end: float, dt: float, boundary: str, spacing: float):
    return make_scene(domain={"size": [L, L], "spacing": spacing, "boundary": boundary},
                      initial={"kind": "expression", "expr": MODES.replace("sin", "cos") if boundary == "free" else MODES},
                      time={"t_end": t_end, "scheme": "semi-implicit", "dt": dt, "dt_max": dt, "tolerance": 0.99,
                            "outputs": [t_end], "energy_check": False},
                      output={"sample_spacing": 1.0})


def errors(method: str, L: float, t_end: float, dt: float, boundary: str, spacings, ref_spacing):
    ref, fref = run.simulate(smooth_scene(L, t_end, dt, boundary, ref_spacing), "spectral")
    assert ref["status"] == "ok"
    out = []
    for h in spacings:
        s, f = run.simulate(smooth_scene(L, t_end, dt, boundary, h), method)
        assert s["status"] == "ok", s["reason"]
        out.append(float(np.max(np.abs(f["c"][-1] - fref["c"][-1]))))
    return out


def orders(errs):
    return [math.log2(a / b) for a, b in zip(errs, errs[1:])]


@pytest.mark.parametrize("method", ["fd", "fem", "sph"])
def test_methods_converge_toward_spectral_periodic(method):
    errs = errors(method, 32.0, 40.0, 0.25, "periodic", [1.0, 0.5], 0.25)
    print(method, "periodic max errors", errs, "orders", orders(errs))
    assert errs[1] < errs[0]
    assert orders(errs)[0] > 1.5


@pytest.mark.parametrize("method", ["fd", "fem", "sph"])
def test_methods_converge_toward_spectral_free(method):
    errs = errors(method, 32.0, 40.0, 0.25, "free", [1.0, 0.5], 0.25)
    print(method, "free max errors", errs, "orders", orders(errs))
    assert orders(errs)[0] > 1.5


def test_spectral_converges_faster_than_any_power():
    # at h = 1 the interface (width 3) is at the edge of resolution; one halving gains 60x
    errs = errors("spectral", 32.0, 40.0, 0.25, "periodic", [1.0, 0.5], 0.25)
    assert errs[1] < 1e-4 and orders(errs)[0] > 4


@pytest.mark.slow
@pytest.mark.parametrize("boundary", ["periodic", "free"])
@pytest.mark.parametrize("method", ["fd", "fem", "sph"])
def test_methods_converge_toward_spectral_64(method, boundary):
    """64 x 64, t = 200, spacings 1, 1/2, 1/4 against spectral at 1/4, every method at dt = 0.25."""
    errs = errors(method, 64.0, 200.0, 0.25, boundary, [1.0, 0.5, 0.25], 0.25)
    print(method, boundary, "max errors", errs, "orders", orders(errs))
    assert orders(errs)[-1] > 1.7
