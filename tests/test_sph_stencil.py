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


@pytest.mark.parametrize("periodic", [(True, True), (False, False), (True, False)])
@pytest.mark.parametrize("d", [0.05, 0.25])
def test_the_stencils_jacobian_is_a_v_less_hM_L_of_D_v_less_kh_L_v(periodic, d):
    asm = _assembly((24, 20), periodic, d)
    L = asm.laplacian
    rng = np.random.default_rng(2)
    v, D = rng.standard_normal(L.shape[0]), 1.0 + rng.random(L.shape[0])
    expected = 1.5 * v - 0.7 * (L @ (D * v - 2.5 * (L @ v)))
    got = stencil.build(L, asm.particles).jacobian(v, D, 2.5, 1.5, 0.7)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())


@pytest.mark.parametrize("periodic", [(True, True), (False, False), (False, True)])
@pytest.mark.parametrize("d", [0.05, 0.25])
def test_the_truncated_stencil_is_within_its_tolerance_and_keeps_constants_and_mass(periodic, d):
    # the dense L~ (the stencil applied to each unit vector) against the assembled L: within tol in the
    # max-row-sum norm, with offsets dropped, rows summing to zero, zero V-weighted column sums and
    # V L~ symmetric, to round-off in double precision
    tol = 1e-5
    asm = _assembly((24, 20), periodic, d)
    full = stencil.build(asm.laplacian, asm.particles)
    near = stencil.truncated(full, tol)
    n = asm.particles.n
    Lt = np.column_stack([near(e) for e in np.eye(n)])
    L, V = asm.laplacian.toarray(), asm.volume
    norm = np.abs(L).sum(axis=1).max()
    assert len(near.shifts) < len(full.shifts)
    assert 0.0 < np.abs(L - Lt).sum(axis=1).max() <= tol * norm
    assert np.abs(Lt.sum(axis=1)).max() <= 1e-13 * norm
    assert np.abs(V @ Lt).max() <= 1e-13 * norm * V.max()
    VL = V[:, None] * Lt
    assert np.abs(VL - VL.T).max() <= 1e-13 * np.abs(VL).max()


def test_newton_with_the_truncated_single_precision_jacobian_takes_the_exact_jacobians_updates(monkeypatch):
    # the SPH Jacobian (L~ in single precision) against Newton's own composition of lap_mu and lap_c on a
    # disordered run: the same steps and Krylov iterations, and fields equal to far below the step's error
    from sphch import discretization
    from sphch.run import simulate
    sc = make_scene(domain={"size": [32.0, 32.0]}, sph={"disorder": 0.05},
                    time={"t_end": 300.0, "outputs": [100.0, 300.0]})
    calls = []
    jacobian = stencil.Stencil.jacobian
    monkeypatch.setattr(stencil.Stencil, "jacobian",
                        lambda self, *a: calls.append(self.weights.dtype) or jacobian(self, *a))
    approximate, fields = simulate(sc, "sph", progress=False)
    assert calls and set(calls) == {np.dtype(np.float32)}
    composed = discretization.Discretization.newton_jacobian
    monkeypatch.setattr(discretization.Discretization, "newton_jacobian",
                        lambda self, a, hM, D, kh, near: composed(self, a, hM, D, kh, near=False))
    exact, exact_fields = simulate(sc, "sph", progress=False)
    assert approximate["status"] == exact["status"] == "ok"
    assert (approximate["steps"], approximate["krylov_iterations"]) == (exact["steps"], exact["krylov_iterations"])
    assert np.abs(fields["c"] - exact_fields["c"]).max() < 1e-6


def test_newton_takes_the_near_jacobian_only_where_the_bulk_does_not_amplify_its_error(monkeypatch):
    # jacobian_tol x max D / s_cap within GMRES's tightest tolerance: the seed's periodic scene (max D
    # within 4.6 s_cap) takes it, a deep quench's bulk (decades above the cap) gets J composed
    from sphch import schemes
    from sphch.schemes import newton
    from sphch.sph import method
    from sphch.thermo import FreeEnergy
    sc = make_scene(domain={"size": [24.0, 24.0]}, sph={"disorder": 0.05})
    d = method.discretize(sc)
    model = schemes.Model(d, FreeEnergy.from_scene(sc), None)
    cap = newton.s_cap(model)
    assert 1e-5 < d.jacobian_tol < 2e-5
    calls = []
    jacobian = stencil.Stencil.jacobian
    monkeypatch.setattr(stencil.Stencil, "jacobian", lambda self, *a: calls.append(1) or jacobian(self, *a))
    rng = np.random.default_rng(3)
    rhs = rng.standard_normal(d.n)
    rhs -= np.sum(d.weights * rhs) / d.weights.sum()
    for scale, near in ((4.6, True), (1e3, False)):
        D = np.where(rng.random(d.n) < 0.5, scale * cap, -1.0)
        assert newton._near_enough(d, D, cap) is near
        calls.clear()
        newton.jacobian_solve(model, 1.0, 5.0, 2.0 * 5.0, D, rhs, schemes.Trajectory(), 0.1)
        assert bool(calls) is near
