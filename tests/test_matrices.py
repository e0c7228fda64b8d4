"""``Discretization.matrices``: the sparse Lmu and Lmu Lc each method hands Newton's Jacobian
factorisation (docs/schemes.md), against the method's own operators on random fields."""

from __future__ import annotations

import numpy as np
import pytest

from sphch import scene as scenes
from sphch.methods import get

BOX = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": "periodic"}, "time": {"t_end": 1.0}}
OPEN = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": {"left": "free", "right": "free",
                                                                     "bottom": "periodic", "top": "periodic"}},
        "time": {"t_end": 1.0}}


def _disc(method, raw, **over):
    raw = {**raw, **({"sph": over} if method == "sph" and over else {})}
    return get(method).discretize(scenes.validate(raw))


@pytest.mark.parametrize("method, raw, over", [
    ("fd", BOX, {}), ("fd", OPEN, {}), ("fem", BOX, {}), ("fem", OPEN, {}),
], ids=["fd", "fd-open", "fem", "fem-open"])
def test_the_matrices_are_the_methods_own_operators(method, raw, over):
    disc = _disc(method, raw, **over)
    assert disc.matrices_exact
    Lmu, LmuLc = disc.matrices()
    rng = np.random.default_rng(3)
    for _ in range(3):
        v = rng.standard_normal(disc.n)
        scale = np.abs(disc.lap_mu(v)).max()
        assert np.abs(Lmu @ v - disc.lap_mu(v)).max() <= 1e-12 * scale
        assert np.abs(LmuLc @ v - disc.lap_mu(disc.lap_c(v))).max() <= 1e-12 * np.abs(LmuLc @ v).max()


@pytest.mark.parametrize("raw, disorder", [(BOX, 0.0), (BOX, 0.25), (OPEN, 0.0)], ids=["lattice", "disordered", "open"])
def test_sph_hands_over_the_five_point_stencil_of_its_lattice(raw, disorder):
    """SPH's L has about 30 neighbours a row; its stand-in is the 5-point stencil of the lattice its particles
    are displaced from, in the same order (particle k within the disorder of fd's node k)."""
    sph, fd = _disc("sph", raw, disorder=disorder), _disc("fd", raw)
    (Lmu, LmuLc), (fd_L, fd_LL) = sph.matrices(), fd.matrices()
    assert (Lmu != fd_L).nnz == 0 and (LmuLc != fd_LL).nnz == 0
    assert np.abs(sph.points - fd.points).max() <= disorder * 1.0 + 1e-12
    assert not sph.matrices_exact


def test_spectral_hands_over_the_five_point_stencil_which_agrees_at_long_waves():
    """The spectral Laplacian is dense; its sparse stand-in is fd's 5-point stencil on the same nodes, whose
    symbol (2 - 2 cos kh)/h^2 is k^2 (1 - (kh)^2/12 + ...): on the longest wave of a 48-cell axis a
    relative difference of (2 pi / 48)^2 / 12 = 1.4e-3."""
    raw = {**BOX, "domain": {**BOX["domain"], "size": [48, 40]}}
    disc = _disc("spectral", raw)
    assert not disc.matrices_exact
    Lmu, LmuLc = disc.matrices()
    fd_L, fd_LL = _disc("fd", raw).matrices()
    assert (Lmu != fd_L).nnz == 0 and (LmuLc != fd_LL).nnz == 0
    x = disc.points[:, 0]
    wave = np.cos(2 * np.pi * x / 48)
    rel = np.abs(Lmu @ wave - disc.lap_mu(wave)).max() / np.abs(disc.lap_mu(wave)).max()
    assert rel == pytest.approx((2 * np.pi / 48) ** 2 / 12, rel=0.01)


def test_fem_with_the_consistent_mass_hands_over_the_lumped_operator_as_a_stand_in():
    """The consistent mass's inverse is dense: its sparse Lmu is the lumped one, which is not its operator."""
    raw = {**BOX, "fem": {"mass": "consistent"}}
    disc = _disc("fem", raw)
    Lmu, _ = disc.matrices()
    v = np.random.default_rng(5).standard_normal(disc.n)
    assert not disc.matrices_exact
    assert np.abs(Lmu @ v - disc.lap_mu(v)).max() > 1e-3 * np.abs(disc.lap_mu(v)).max()
