"""The semi-implicit resolvent (I - a L + b L^2)^-1: lattice-preconditioned CG and GMRES against sparse LU.

Independent values: the sparse LU solution (direct), the dense eigenvalues of -L,
the symmetry of V L, and the conservation of mass by the exact solution.
"""

import numpy as np
import pytest
from scipy import linalg

from sphch import sph
from sphch.sph import kernels, operators, particles
from sphch.sph.resolvent import KrylovResolvent, LUResolvent
from tests.conftest import make_scene

QUINTIC = kernels.Kernel("quintic", 3.1)
# (a, b) of the scheme: a = dt M S, b = dt M kappa with S ~ 10.4, kappa = 2, dt from 0.01 to 100
STEPS = [(0.01 * 10.4, 0.02), (1.0 * 10.4, 2.0), (100 * 10.4, 200.0)]


def _assembly(n=(24, 20), periodic=(True, True), d=0.0, seed=3):
    return operators.assemble_particles(particles.lattice(n, 1.0, periodic, d, seed), QUINTIC)


@pytest.mark.parametrize("periodic", [(True, True), (False, False), (True, False), (False, True)])
@pytest.mark.parametrize("d", [0.0, 0.05, 0.25])
def test_krylov_agrees_with_lu_and_conserves_mass(periodic, d):
    asm = _assembly(periodic=periodic, d=d)
    kr = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method="gmres")
    lu = LUResolvent(asm.laplacian, asm.volume)
    r = 0.4 + 0.1 * np.random.default_rng(2).standard_normal(asm.particles.n)
    V = asm.volume
    for a, b in STEPS:
        x = kr(a, b, r)
        np.testing.assert_allclose(x, lu(a, b, r), rtol=0, atol=1e-9)
        assert abs(V @ x - V @ r) < 1e-14 * abs(V @ r)
    assert kr.stats["preconditioner_exact"] == (d == 0)
    if d == 0:
        assert kr.stats["iterations"] == 0
    else:
        assert kr.stats["iterations_max"] > 0
    assert lu.stats["factorisations"] == len(STEPS)


def test_lattice_preconditioner_is_the_exact_inverse_for_every_step():
    asm = _assembly((32, 32), periodic=(True, False))
    for method in ("cg", "gmres"):
        kr = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method=method)
        r = np.random.default_rng(0).standard_normal(asm.particles.n)
        for a, b in STEPS + [(0.0, 1e4)]:
            x = kr(a, b, r)
            assert np.linalg.norm(r - kr.apply(a, b, x)) < 1e-12 * np.linalg.norm(r)
        assert kr.stats["iterations"] == 0


def test_iterations_at_the_papers_disorder_stay_few():
    # the lattice preconditioner is close to the disordered operator at +-5 %: GMRES needs about
    # ten iterations to 1e-10 for any dt, and a regression that loses the preconditioner needs far more
    asm = _assembly((64, 64), d=0.05, seed=1)
    kr = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method="gmres")
    r = 0.4 + 0.01 * np.random.default_rng(0).standard_normal(asm.particles.n)
    for a, b in STEPS:
        kr(a, b, r)
    assert kr.stats["iterations_max"] <= 12
    assert kr.stats["iterations"] >= 3 * 6


def test_gmres_that_cannot_converge_fails_clearly():
    asm = _assembly((12, 12), d=0.25)
    for method, name in (("gmres", "GMRES"), ("cg", "CG")):
        kr = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, rtol=1e-30, max_cycles=1,
                             method=method)
        with pytest.raises(RuntimeError, match=rf"{name} did not reach.*sph.solver = 'lu'"):
            kr(10.0, 20.0, np.random.default_rng(0).standard_normal(asm.particles.n))


@pytest.mark.parametrize("laplacian", ["brookshaw", "gmls4"])
@pytest.mark.parametrize("boundary", ["periodic", "free", "wall"])
def test_lap_bound_is_the_spectral_radius_of_minus_l(boundary, laplacian):
    extra = {"wall": {"contact_angle": 60.0}} if boundary == "wall" else {}
    for d in (0.0, 0.25):
        sc = make_scene(domain={"size": [16.0, 12.0], "boundary": boundary},
                        sph={"disorder": d, "laplacian": laplacian}, **extra)
        exact = np.abs(linalg.eigvals(operators.assemble(sc).laplacian.toarray())).max()
        bound = sph.lap_bound(sc)
        if d == 0:
            assert bound == pytest.approx(exact, rel=1e-10)
        else:
            assert exact <= bound <= 1.02 * exact


def test_auto_cg_krylov_and_lu_are_the_scene_choices():
    for solver, kind, method in (("auto", KrylovResolvent, "cg"), ("cg", KrylovResolvent, "cg"),
                                 ("krylov", KrylovResolvent, "gmres"), ("lu", LUResolvent, None)):
        sc = make_scene(domain={"size": [12.0, 12.0]}, sph={"solver": solver})
        solve = sph.discretize(sc).solve
        assert isinstance(solve, kind)
        assert getattr(solve, "method", None) == method


def test_an_unknown_solver_is_refused_with_the_allowed_values():
    with pytest.raises(ValueError, match=r"sph.solver.*'amg'.*'auto', 'cg', 'krylov', 'lu'"):
        make_scene(domain={"size": [12.0, 12.0]}, sph={"solver": "amg"})
    asm = _assembly((12, 12))
    with pytest.raises(ValueError, match=r"sph.solver = 'amg': allowed is one of 'auto', 'cg', 'krylov', 'lu'"):
        sph.method.make_resolvent(asm, "amg")


# CG: V L symmetric makes the resolvent self-adjoint in the V inner product

BOUNDARIES = {"periodic": {}, "free": {}, "wall": {"wall": {"contact_angle": 60.0}}}


def _scene_assembly(boundary, d, size=(24.0, 20.0)):
    sc = make_scene(domain={"size": list(size), "boundary": boundary}, sph={"disorder": d, "seed": 3},
                    **BOUNDARIES[boundary])
    return operators.assemble(sc)


@pytest.mark.parametrize("boundary", sorted(BOUNDARIES))
@pytest.mark.parametrize("d", [0.05, 0.25])
def test_v_l_is_symmetric_with_mirrors_and_disorder(boundary, d):
    asm = _scene_assembly(boundary, d)
    VL = (asm.volume[:, None] * asm.laplacian).toarray()
    assert np.abs(VL - VL.T).max() <= 1e-14 * np.abs(VL).max()
    # and -V L is positive semi-definite, with the constants as its null space
    ev = linalg.eigvalsh(-0.5 * (VL + VL.T))
    assert ev[0] > -1e-12 * ev[-1] and ev[1] > 1e-6 * ev[-1]


@pytest.mark.parametrize("boundary", sorted(BOUNDARIES))
@pytest.mark.parametrize("d", [0.05, 0.25])
def test_cg_agrees_with_lu_and_conserves_mass(boundary, d):
    asm = _scene_assembly(boundary, d)
    cg = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method="cg")
    lu = LUResolvent(asm.laplacian, asm.volume)
    V = asm.volume
    r = 0.4 + 0.1 * np.random.default_rng(2).standard_normal(asm.particles.n)
    for a, b in STEPS + [(0.0, 2.0)]:
        exact = lu(a, b, r)
        x = cg(a, b, r)
        np.testing.assert_allclose(x, exact, rtol=0, atol=1e-9)
        assert abs(V @ x - V @ r) < 1e-14 * abs(V @ r)
    assert cg.stats["iterations_max"] > 0 and not cg.stats["preconditioner_exact"]


# the largest count per solve over STEPS on 64^2 particles (seed 1) as measured, plus one; about as many
# as GMRES needs (docs/methods.md, resolvent, has the counts and why they are not 3 and 6)
CG_ITERATIONS = {0.05: 8, 0.25: 18}


@pytest.mark.parametrize("d", sorted(CG_ITERATIONS))
def test_cg_iterations_per_solve_stay_at_the_measured_counts(d):
    asm = _assembly((64, 64), d=d, seed=1)
    r = 0.4 + 0.01 * np.random.default_rng(0).standard_normal(asm.particles.n)
    got = {}
    for method in ("cg", "gmres"):
        kr = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method=method)
        its = []
        for a, b in STEPS:
            before = kr.stats["iterations"]
            kr(a, b, r)
            its.append(kr.stats["iterations"] - before)
        got[method] = its
    assert max(got["cg"]) <= CG_ITERATIONS[d]
    # CG minimises the error in the energy norm of the symmetric problem: never behind GMRES by more than one
    assert all(c <= g + 1 for c, g in zip(got["cg"], got["gmres"])), got


@pytest.mark.parametrize("boundary", sorted(BOUNDARIES))
def test_cg_preconditioner_is_self_adjoint_and_positive_in_the_v_inner_product(boundary):
    # CG's short recurrence holds only for a V-self-adjoint preconditioner; the volumes vary by
    # +-14 % at d = 0.25, so the plain lattice inverse is off by that much
    asm = _scene_assembly(boundary, 0.25)
    cg = KrylovResolvent(asm.laplacian, asm.volume, QUINTIC, asm.particles, method="cg")
    V = asm.volume
    u, v = np.random.default_rng(4).standard_normal((2, asm.particles.n))
    for a, b in STEPS:
        Pu, Pv = cg.precondition_v(a, b, u), cg.precondition_v(a, b, v)
        assert abs(V @ (u * Pv) - V @ (Pu * v)) <= 1e-13 * np.sqrt((V @ (u * Pu)) * (V @ (v * Pv)))
        assert V @ (u * Pu) > 0
