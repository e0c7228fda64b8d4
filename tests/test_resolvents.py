"""Every method's resolvent solves (I - a Lmu + b Lmu Lc) x = r, checked through the method's own operators.

The FFT-diagonal resolvents keep their inverse symbol per (a, b) (``transforms.InverseSymbol``); the pairs
below share an a or a b, as a Newton solve's preconditioner and the error estimate's filter at S = 0 do,
so a symbol kept under too short a key is handed back for the wrong step.
"""

from __future__ import annotations

import numpy as np
import pytest

from sphch import scene as scenes
from sphch.methods import get

PERIODIC = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": "periodic"}, "time": {"t_end": 1.0}}
FREE = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": "free"}, "time": {"t_end": 1.0}}
PAIRS = ((0.3, 0.2), (0.3, 5.0), (0.0, 5.0), (0.0, 0.2), (12.0, 5.0))


@pytest.mark.parametrize("method", ["fd", "spectral", "fem", "sph"])
@pytest.mark.parametrize("raw", [PERIODIC, FREE], ids=["periodic", "free"])
def test_the_resolvent_inverts_its_operator_at_pairs_sharing_a_or_b(method, raw):
    disc = get(method).discretize(scenes.validate(raw))
    r = np.random.default_rng(5).standard_normal(disc.n)
    for a, b in PAIRS + PAIRS:  # twice: the second round is served from the kept symbols
        x = disc.solve(a, b, r)
        back = x - a * disc.lap_mu(x) + b * disc.lap_mu(disc.lap_c(x))
        assert np.abs(back - r).max() <= 1e-9 * np.abs(r).max(), (a, b)
