"""SPH particles, neighbours, mirrors and the Brookshaw operators.

Independent values: the grid nodes of the other methods, closed-form Laplacians and
biharmonics of smooth modes, the lattice symbol (a closed-form sum over the kernel's
lattice offsets), and conservation of mass (exact by antisymmetry).
"""

import math

import numpy as np
import pytest
from scipy import sparse

from sphch import grid
from sphch.sph import kernels, neighbours, operators, particles
from sphch.sph.resolvent import KrylovResolvent, lattice_symbol
from tests.conftest import make_scene

QUINTIC = kernels.Kernel("quintic", 3.1)
BOUNDARIES = {
    "periodic": (True, True),
    "free": (False, False),
    "x-periodic": (True, False),
    "y-periodic": (False, True),
}


def _assembly(n=(24, 20), periodic=(True, True), d=0.0, seed=3, kernel=QUINTIC):
    return operators.assemble_particles(particles.lattice(n, 1.0, periodic, d, seed), kernel)


def test_lattice_is_the_grid_nodes_and_disorder_is_bounded_and_seeded():
    sc = make_scene(domain={"size": [12.0, 8.0], "spacing": 0.5})
    p = particles.from_scene(sc)
    xs, ys = grid.node_axes(sc)
    X, Y = np.meshgrid(xs, ys)
    np.testing.assert_array_equal(p.x, np.column_stack([X.ravel(), Y.ravel()]))
    d = 0.25
    q = particles.lattice(sc.size, 0.5, (False, False), d, seed=7)
    assert np.max(np.abs(q.x - p.x)) <= d * 0.5 and np.max(np.abs(q.x - p.x)) > 0.9 * d * 0.5
    np.testing.assert_array_equal(q.x, particles.lattice(sc.size, 0.5, (False, False), d, seed=7).x)
    assert not np.array_equal(q.x, particles.lattice(sc.size, 0.5, (False, False), d, seed=8).x)


@pytest.mark.parametrize("bc", BOUNDARIES)
@pytest.mark.parametrize("d", [0.0, 0.05, 0.25])
def test_volumes_fill_the_domain_and_are_l0_squared_on_the_lattice(bc, d):
    asm = _assembly(periodic=BOUNDARIES[bc], d=d)
    assert asm.volume.sum() == pytest.approx(24 * 20, rel=1e-13)
    if d == 0:
        np.testing.assert_allclose(asm.volume, 1.0, rtol=1e-13)
    else:
        assert 0.8 < asm.volume.min() and asm.volume.max() < 1.2


@pytest.mark.parametrize("bc", BOUNDARIES)
def test_mirrors_complete_every_kernel_support_on_the_lattice(bc):
    # the infinite lattice has the same 28 neighbours inside 3.1 L0 around every point;
    # with mirrors (and a particle's own mirror images) a lattice particle next to a
    # free side or in a corner sees them all
    offsets, _ = operators.lattice_stencil(QUINTIC, 1.0)
    p = particles.lattice((24, 20), 1.0, BOUNDARIES[bc])
    pairs = neighbours.find(p, QUINTIC.support)
    assert np.all(np.bincount(pairs.i, minlength=p.n) == len(offsets))


@pytest.mark.parametrize("bc", BOUNDARIES)
@pytest.mark.parametrize("d", [0.0, 0.05, 0.25])
def test_folded_operator_is_v_symmetric_and_conserves_mass(bc, d):
    asm = _assembly(periodic=BOUNDARIES[bc], d=d)
    L, V = asm.laplacian, asm.volume
    K = (V[:, None] * L.toarray())
    scale = np.abs(K).max()
    assert np.abs(K - K.T).max() < 1e-14 * scale
    assert np.abs(L @ np.ones(len(V))).max() < 1e-13 * scale
    v = np.random.default_rng(1).standard_normal(len(V))
    assert abs(V @ (L @ v)) < 1e-13 * np.abs(V * (L @ v)).sum()
    # -L is negative semidefinite in the V inner product: a Laplacian, no growth
    assert v @ (V * (L @ v)) < 0


@pytest.mark.parametrize("bc", BOUNDARIES)
def test_lattice_modes_are_eigenvectors_with_the_lattice_symbol(bc):
    per = BOUNDARIES[bc]
    asm = _assembly(periodic=per)
    p = asm.particles
    for m in (1, 3):
        f, _, _ = operators.smooth_mode(p.x, p.size, per, m)
        kx = (2 if per[0] else 1) * math.pi * m / p.size[0]
        ky = (2 if per[1] else 1) * math.pi * m / p.size[1]
        lam = lattice_symbol(QUINTIC, 1.0, np.array([kx]), np.array([ky]))[0, 0]
        np.testing.assert_allclose(asm.laplacian @ f, -lam * f, atol=1e-12 * lam)


def _orders(errors, ns):
    return [math.log(errors[i] / errors[i + 1]) / math.log(ns[i + 1] / ns[i]) for i in range(len(ns) - 1)]


def test_lattice_laplacian_and_biharmonic_converge_at_fixed_support():
    ns = (32, 64, 128)
    errs = [operators.mode_errors(_assembly((n, n))) for n in ns]
    lap = [e["laplacian"] for e in errs]
    bih = [e["biharmonic"] for e in errs]
    overall = math.log(bih[0] / bih[-1]) / math.log(ns[-1] / ns[0])
    assert overall >= 1.8 and min(_orders(bih, ns)) >= 1.8
    assert math.log(lap[0] / lap[-1]) / math.log(ns[-1] / ns[0]) >= 1.8
    assert bih[-1] < 1e-3


@pytest.mark.parametrize("d", [0.05, 0.25])
def test_under_disorder_pointwise_errors_grow_but_the_solved_problem_converges(d):
    ns = (32, 64)
    point, solved = [], []
    for n in ns:
        asm = _assembly((n, n), d=d, seed=1)
        point.append(operators.mode_errors(asm)["biharmonic"])
        solve = KrylovResolvent(asm.laplacian, asm.volume, asm.kernel, asm.particles)
        solved.append(operators.solved_mode_error(asm, solve))
    assert point[1] > 2 * point[0] and point[0] > 1      # nested Brookshaw: O(d / L0^3) pointwise
    assert solved[1] < solved[0] < 0.1                     # (I + tau L^2) u = f: bounded and falling


def test_variable_coefficient_brookshaw_converges_to_div_alpha_grad():
    def err(n):
        asm = _assembly((n, n))
        x = asm.particles.x[:, 0]
        k = 2 * math.pi / n
        alpha = 1 + 0.5 * np.cos(k * x)
        A = np.sin(k * x)
        exact = -alpha * k * k * A - 0.5 * k * k * np.sin(k * x) * np.cos(k * x)  # alpha A'' + alpha' A'
        La = operators.brookshaw(asm.pairs, asm.volume, asm.kernel, alpha)
        K = sparse.diags_array(asm.volume) @ La
        assert abs(K - K.T).max() < 1e-14 * abs(K).max()
        return np.max(np.abs(La @ A - exact)) / np.max(np.abs(exact))

    e32, e64 = err(32), err(64)
    assert math.log2(e32 / e64) > 1.8


def test_operator_api_returns_laplacian_and_nested_biharmonic():
    sc = make_scene(domain={"size": [16.0, 16.0]}, sph={"disorder": 0.05})
    L, B = operators.matrices(sc)
    asm = operators.assemble(sc)
    v = np.random.default_rng(0).standard_normal(L.shape[0])
    np.testing.assert_allclose(L @ v, asm.laplacian @ v, rtol=0, atol=1e-13)
    np.testing.assert_allclose(B @ v, L @ (L @ v), rtol=0, atol=1e-12)
    # the paper's eq. (12)-(13) with coefficients: alpha = beta = 1 is half of alpha = beta = 2
    L2, B2 = operators.matrices(particles=asm.particles, kernel=asm.kernel,
                                alpha=np.full(len(v), 2.0), beta=np.full(len(v), 2.0))
    np.testing.assert_allclose(B2 @ v, 4 * (B @ v), rtol=1e-12, atol=1e-11)


def test_support_that_does_not_fit_the_domain_is_refused():
    sc = make_scene(domain={"size": [8.0, 32.0]}, sph={"support_radius": 4.5})
    with pytest.raises(ValueError, match=r"sph.support_radius = 4.5: allowed is at most 4"):
        operators.assemble(sc)


def test_the_scene_schema_offers_exactly_the_engines_laplacians_and_solvers():
    # the scene module does not import the SPH engine (it is light, the engine compiles numba code),
    # so the names are written twice; this keeps the two lists one
    import ast

    from sphch import scene as scenes
    from sphch.sph.method import SOLVERS
    from sphch.sph.operators import LAPLACIANS

    for key, engine in (("laplacian", LAPLACIANS), ("solver", SOLVERS)):
        why = scenes.SCHEMA["sph"][key].check("no such name")
        offered = {ast.literal_eval(x) for x in why.removeprefix("one of ").split(", ")}
        assert offered == set(engine), key
