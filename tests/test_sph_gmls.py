"""The consistent SPH Laplacian (GMLS, ``sph.laplacian = 'gmls2' | 'gmls4'``) beside Brookshaw's.

Independent values: closed-form Laplacians of polynomials and of smooth modes at the
particles' own (disordered) positions, the lattice symbol, dense eigenvalues (lap_bound's are
checked for both operators in tests/test_sph_solver.py), the sparse LU solution, and the column
sums of V L (zero for a conservative operator).
"""

import math

import numpy as np
import pytest
from scipy import linalg

from sphch import sph
from sphch.sph import kernels, operators, particles
from sphch.sph.resolvent import KrylovResolvent, LUResolvent, lattice_symbol
from tests.conftest import make_scene

QUINTIC = kernels.Kernel("quintic", 3.1)
GMLS = ("gmls2", "gmls4")


def _assembly(op, n=(24, 20), periodic=(True, True), d=0.0, seed=3):
    return operators.assemble_particles(particles.lattice(n, 1.0, periodic, d, seed), QUINTIC, op)


@pytest.mark.parametrize("op, degree", [("gmls2", 2), ("gmls4", 4)])
def test_laplacian_of_every_polynomial_up_to_its_degree_is_exact_on_disordered_particles(op, degree):
    # free sides: away from them every neighbour is a particle, and p(x_j) is the polynomial itself
    asm = _assembly(op, (24, 24), (False, False), d=0.25)
    x, y = asm.particles.x.T - 12.0
    inner = (np.minimum(x + 12, 12 - x) > 4) & (np.minimum(y + 12, 12 - y) > 4)
    for a in range(degree + 1):
        for b in range(degree + 1 - a):
            p = x**a * y**b
            lap = (a * (a - 1) * x ** max(a - 2, 0) * y**b if a >= 2 else 0.0) \
                + (b * (b - 1) * x**a * y ** max(b - 2, 0) if b >= 2 else 0.0)
            err = np.abs((asm.laplacian @ p) - lap)[inner]
            assert err.max() < 1e-9 * max(1.0, np.abs(p[inner]).max()), (a, b)
    # one degree more is not exact (the test can fail): x^(m+1) at disordered particles
    p = x ** (degree + 1)
    lap = (degree + 1) * degree * x ** (degree - 1)
    assert np.abs((asm.laplacian @ p) - lap)[inner].max() > 1e-6


def _orders(errors, ns):
    return [math.log(errors[i] / errors[i + 1]) / math.log(ns[i + 1] / ns[i]) for i in range(len(ns) - 1)]


def _rms_errors(asm):
    p = asm.particles
    f, lap, bih = operators.smooth_mode(p.x, p.size, p.periodic)
    Lf = asm.laplacian @ f
    return (np.sqrt(np.mean((Lf - lap) ** 2) / np.mean(lap**2)),
            np.sqrt(np.mean((asm.laplacian @ Lf - bih) ** 2) / np.mean(bih**2)))


def test_gmls4_laplacian_and_biharmonic_converge_under_disorder_and_gmls2s_biharmonic_does_not():
    # Taylor: degree m misses O(h^(m-1)) in L and O(h^(m-3)) in the nested L L (gmls.py)
    ns = (16, 32, 64)
    g4 = [_rms_errors(_assembly("gmls4", (n, n), d=0.1, seed=1)) for n in ns]
    assert min(_orders([e[0] for e in g4], ns)) >= 2.5
    assert min(_orders([e[1] for e in g4], ns)) >= 0.5
    g2 = [_rms_errors(_assembly("gmls2", (n, n), d=0.1, seed=1)) for n in ns]
    assert min(_orders([e[0] for e in g2], ns)) >= 1.0
    assert g2[-1][1] > g2[0][1]
    # on the lattice the odd moments cancel: degree 4 is fourth order in both
    lat = [_rms_errors(_assembly("gmls4", (n, n))) for n in ns]
    assert min(_orders([e[0] for e in lat], ns)) >= 3.8 and min(_orders([e[1] for e in lat], ns)) >= 3.8


@pytest.mark.parametrize("op", GMLS)
@pytest.mark.parametrize("periodic", [(True, True), (False, False), (True, False)])
def test_lattice_modes_are_eigenvectors_with_the_gmls_lattice_symbol(op, periodic):
    asm = _assembly(op, periodic=periodic)
    p = asm.particles
    for m in (1, 3):
        f, _, _ = operators.smooth_mode(p.x, p.size, periodic, m)
        kx = (2 if periodic[0] else 1) * math.pi * m / p.size[0]
        ky = (2 if periodic[1] else 1) * math.pi * m / p.size[1]
        lam = lattice_symbol(QUINTIC, 1.0, np.array([kx]), np.array([ky]), op)[0, 0]
        np.testing.assert_allclose(asm.laplacian @ f, -lam * f, atol=1e-11 * lam)


@pytest.mark.parametrize("op", GMLS)
def test_gmls_does_not_conserve_mass_under_disorder_but_is_stable(op):
    lattice = _assembly(op)
    assert np.abs(lattice.volume @ lattice.laplacian).max() < 1e-12
    asm = _assembly(op, (16, 16), (False, False), d=0.25)
    L = asm.laplacian.toarray()
    colsum = np.abs(asm.volume @ L).max() / np.abs(asm.volume[:, None] * L).max()
    assert colsum > 0.05                     # the V-weighted column sums are not round-off
    assert np.abs(L.sum(axis=1)).max() < 1e-12 * np.abs(L).max()  # constants are in the null space
    mu = linalg.eigvals(L)
    assert mu.real.max() < 1e-10 * np.abs(mu).max()   # no growing mode


@pytest.mark.parametrize("op", GMLS)
def test_gmls_resolvent_solves_the_projected_system_by_gmres_and_lu_and_cg_is_refused(op):
    # the engine's Lmu is L less its V-weighted mean and its Lc is L; the resolvent is theirs,
    # (I - a Lmu + b Lmu Lc), so it conserves mass though L does not
    asm = _assembly(op, d=0.1)
    V = asm.volume
    c = (V @ asm.laplacian) / V.sum()
    n = len(V)
    Lp = asm.laplacian.toarray() - np.outer(np.ones(n), c)
    auto = sph.method.make_resolvent(asm, "auto")
    assert isinstance(auto, KrylovResolvent) and auto.method == "gmres"
    lu = LUResolvent(asm.laplacian, asm.volume)
    r = 0.4 + 0.1 * np.random.default_rng(2).standard_normal(asm.particles.n)
    for a, b in ((0.1, 0.02), (10.4, 2.0), (1040.0, 200.0)):
        x = auto(a, b, r)
        dense = linalg.solve(np.eye(n) - a * Lp + b * Lp @ asm.laplacian.toarray(), r)
        np.testing.assert_allclose(x, dense, rtol=0, atol=1e-9)
        np.testing.assert_allclose(lu(a, b, r), dense, rtol=0, atol=1e-9)
        assert abs(V @ x - V @ r) < 1e-13 * abs(V @ r)
    with pytest.raises(ValueError, match=r"sph.solver = 'cg' needs a V-self-adjoint Laplacian.*'gmls"):
        sph.method.make_resolvent(asm, "cg")


def test_an_unknown_laplacian_is_refused_with_the_allowed_values():
    with pytest.raises(ValueError, match=r"sph.laplacian.*'mls'.*'brookshaw', 'gmls2', 'gmls4'"):
        make_scene(domain={"size": [12.0, 12.0]}, sph={"laplacian": "mls"})
