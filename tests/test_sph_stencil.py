"""L v by the lattice-offset stencil against scipy's CSR product of the same matrix.

Independent value: the CSR product, which sums the same entries through explicit column indices.
"""

import numpy as np
import pytest
from scipy import sparse

from sphch.sph import kernels, operators, particles, stencil
from tests.conftest import make_scene

QUINTIC = kernels.Kernel("quintic", 3.1)


def _assembly(n, periodic, d, operator="brookshaw", seed=3):
    return operators.assemble_particles(particles.lattice(n, 1.0, periodic, d, seed), QUINTIC, operator)


@pytest.mark.parametrize("periodic", [(True, True), (False, False), (True, False), (False, True)])
@pytest.mark.parametrize("d", [0.0, 0.05, 0.25])
@pytest.mark.parametrize("operator", ["brookshaw", "gmls4"])
def test_the_stencil_product_is_the_csr_product(periodic, d, operator):
    # 24 x 20 is not square, and 5 x 7 is narrower than the support (3.1 L0): the wrapped
    # offsets then reach a particle through more than one image, which CSR sums into one entry
    # (there, on free sides, boundary particles have so few neighbours that CSR may be kept)
    for n in ((24, 20), (5, 7)):
        asm = _assembly(n, periodic, d, operator)
        product = stencil.product(asm.laplacian, asm.particles)
        assert isinstance(product, stencil.Stencil) or n == (5, 7)
        v = np.random.default_rng(1).standard_normal(asm.particles.n)
        expected = asm.laplacian @ v
        np.testing.assert_allclose(product(v), expected, rtol=0, atol=1e-13 * np.abs(expected).max())


def test_a_matrix_the_stencil_would_mostly_hold_zeros_for_keeps_csr():
    p = particles.lattice((16, 16), 1.0, (True, True), 0.0)
    rng = np.random.default_rng(0)
    i, j = rng.integers(0, p.n, 4 * p.n), rng.integers(0, p.n, 4 * p.n)
    L = sparse.csr_array((rng.standard_normal(4 * p.n), (i, j)), shape=(p.n, p.n))
    assert stencil.build(L, p) is None
    v = rng.standard_normal(p.n)
    np.testing.assert_array_equal(stencil.product(L, p)(v), L @ v)


def test_the_engine_and_its_resolvent_apply_the_laplacian_by_the_stencil(monkeypatch):
    # lap_mu is L v less its V-weighted mean, with the CSR matrix's values; and both it and the CG
    # resolvent go through the stencil (counted), not through CSR
    from sphch.sph import method
    calls = []
    product = stencil.Stencil.__call__
    monkeypatch.setattr(stencil.Stencil, "__call__", lambda self, v: calls.append(1) or product(self, v))
    sc = make_scene(domain={"size": [20.0, 16.0]}, sph={"disorder": 0.05})
    disc = method.discretize(sc)
    asm = operators.assemble(sc)
    v = np.random.default_rng(4).standard_normal(asm.particles.n)
    Lv = asm.laplacian @ v
    Lv -= np.sum(asm.volume * Lv) / asm.volume.sum()
    before = len(calls)
    np.testing.assert_allclose(disc.lap_mu(v), Lv, rtol=0, atol=1e-13 * np.abs(Lv).max())
    assert len(calls) == before + 1
    disc.solve(10.4, 2.0, v)
    assert disc.solve.stats["iterations"] > 0 and len(calls) > before + 1
