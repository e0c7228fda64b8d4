"""The finite-element method (reference_solvers.fem) against closed forms, scikit-fem and the model.

Independent values used: the lattice symbols of the P1/Q1 stiffness and mass
matrices (derived by hand in ``symbol`` below), dense linear algebra on the
assembled matrices, scikit-fem's own point evaluation (``probes``), conservation of
mass, the linear growth rate of docs/model.md, and the prescribed contact angle (and
Young's angle of the seed's wall law).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from skfem import Basis, ElementQuad1, ElementTriP1, MeshQuad1, MeshTri1

from reference_solvers import fem
from sphch import initial, run, schemes
from sphch.scene import load
from sphch.thermo import FreeEnergy, WallLaw

from .conftest import SCENES, WALLS, droplet, make_scene, mode_rate, young_angle

VARIANTS = [(e, m) for e in ("P1", "Q1") for m in ("lumped", "consistent")]
BOUNDARIES = {
    "periodic": "periodic",
    "free": "free",
    "wall": "wall",
    "periodic-x wall-y": {"left": "periodic", "right": "periodic", "bottom": "wall", "top": "wall"},
}


def fem_scene(size=(16.0, 12.0), spacing=1.0, boundary="periodic", element="P1", mass="lumped", **sections):
    extra = {"wall": {"contact_angle": 60.0}} if "wall" in str(boundary) else {}
    extra.update(sections)
    return make_scene(domain={"size": list(size), "spacing": spacing, "boundary": boundary},
                      fem={"element": element, "mass": mass}, **extra)


def symbol(element: str, mass: str, theta_x: float, theta_y: float, h: float) -> float:
    """Eigenvalue of Mm^-1 K for the lattice mode cos(kx x + ky y), theta = k h.

    P1 lumped: the 5-point Laplacian. Q1 = K1 (x) M1 + M1 (x) K1 with the 1D linear
    element, whose lumped eigenvalue is l = 4 sin^2(theta/2)/h^2 and whose mass is
    M1 = D (1 - h^2 l / 6): lumped l_x + l_y - h^2 l_x l_y / 3, consistent
    m_x + m_y with m = 6 (1 - cos theta) / (h^2 (2 + cos theta)). P1 consistent:
    mass stencil h^2/2 at the node, h^2/12 on the six edges (E, W, N, S and the
    diagonal NE-SW of MeshTri1.init_tensor).
    """
    lx, ly = (4 * math.sin(t / 2) ** 2 / h**2 for t in (theta_x, theta_y))
    if mass == "lumped":
        return lx + ly if element == "P1" else lx + ly - h**2 * lx * ly / 3
    if element == "Q1":
        return sum(6 * (1 - math.cos(t)) / (h**2 * (2 + math.cos(t))) for t in (theta_x, theta_y))
    m = 0.5 + (math.cos(theta_x) + math.cos(theta_y) + math.cos(theta_x + theta_y)) / 6
    return (4 - 2 * math.cos(theta_x) - 2 * math.cos(theta_y)) / (h**2 * m)


# -- operators -------------------------------------------------------------------------------

@pytest.mark.parametrize("element,mass", VARIANTS)
def test_fourier_modes_are_eigenvectors_with_the_lattice_symbol(element, mass):
    h = 0.5
    d = fem.discretize(fem_scene(size=(12.0, 8.0), spacing=h, element=element, mass=mass))
    x, y = d.points.T
    for mx, my in ((1, 0), (3, 2), (5, -3), (11, 7)):
        kx, ky = 2 * math.pi * mx / 12.0, 2 * math.pi * my / 8.0
        v = np.cos(kx * x + ky * y)
        lam = symbol(element, mass, kx * h, ky * h, h)
        assert np.allclose(d.lap_mu(v), -lam * v, atol=1e-10 * lam)
        assert np.allclose(d.lap_c(v), -lam * v, atol=1e-10 * lam)
        # G = 1/2 v^T K v, and K v = h^2 (lumped symbol) v whichever mass is used
        K_symbol = h**2 * symbol(element, "lumped", kx * h, ky * h, h)
        assert d.gradient_energy(v) == pytest.approx(0.5 * K_symbol * float(v @ v), rel=1e-10)


@pytest.mark.parametrize("element,mass", VARIANTS)
@pytest.mark.parametrize("boundary", list(BOUNDARIES))
def test_laplacian_and_resolvent_are_the_assembled_fem_system(element, mass, boundary):
    """L = -Mm^-1 K and (Mm + a K + b K Mm^-1 K) x = Mm r, by dense algebra on the assembled matrices,
    by the lattice transforms exactly (Q1; P1 lumped with a periodic axis; P1 consistent periodic) or as CG's
    preconditioner (P1 otherwise)."""
    scene = fem_scene(size=(10.0, 8.0), boundary=BOUNDARIES[boundary], element=element, mass=mass)
    d = fem.discretize(scene)
    a = fem.assemble(fem.Layout.from_scene(scene))
    K = a.stiffness.toarray()
    Mm = a.mass.toarray() if mass == "consistent" else np.diag(a.weights)
    r = np.random.default_rng(1).standard_normal(d.n)
    assert np.allclose(d.lap_mu(r), -np.linalg.solve(Mm, K @ r), rtol=0, atol=1e-12 * np.abs(K @ r).max())
    for alpha, beta in ((0.5, 2.0 ** -3), (0.37, 0.111), (3.0, 40.0)):
        x = d.solve(alpha, beta, r)
        want = np.linalg.solve(Mm + alpha * K + beta * K @ np.linalg.solve(Mm, K), Mm @ r)
        assert np.max(np.abs(x - want)) < 1e-10 * np.max(np.abs(want))
        assert float(d.weights @ x) == pytest.approx(float(d.weights @ r), rel=1e-13, abs=1e-11)
    exact = element == "Q1" or boundary == "periodic" or (mass == "lumped" and "periodic" in boundary)
    if exact:
        assert d.stats["resolvent"] == "fft" and d.stats["cg_iterations"] == 0
    else:
        assert d.stats["cg_iterations"] >= 1


@pytest.mark.parametrize("element,mass", VARIANTS)
@pytest.mark.parametrize("boundary", list(BOUNDARIES))
def test_weights_and_wall_measure_are_areas_and_lengths(element, mass, boundary):
    scene = fem_scene(size=(10.0, 6.0), spacing=0.5, boundary=BOUNDARIES[boundary], element=element, mass=mass)
    d = fem.discretize(scene)
    assert d.weights.sum() == pytest.approx(60.0, rel=1e-13)
    assert np.all(d.weights > 0)
    walls = [s for s, k in scene.boundary.items() if k == "wall"]
    length = sum(10.0 if s in ("bottom", "top") else 6.0 for s in walls)
    assert d.wall_measure.sum() == pytest.approx(length, rel=1e-13)
    on_wall = d.wall_measure > 0
    # interior wall vertices own h, wall ends h/2 (where a free side meets a wall) or h (two walls)
    assert set(np.round(d.wall_measure[on_wall] / 0.5, 12)) <= {0.5, 1.0}
    x, y = d.points.T
    near = np.zeros(d.n, bool)
    for s in walls:
        near |= {"left": x == 0, "right": x == 10.0, "bottom": y == 0, "top": y == 6.0}[s]
    assert np.array_equal(on_wall, near)


@pytest.mark.parametrize("element,mass", VARIANTS)
@pytest.mark.parametrize("boundary", ["periodic", "free", "periodic-x wall-y"])
def test_lap_bound_is_the_spectral_radius(element, mass, boundary):
    """Against a dense generalised eigensolve of K v = lambda Mm v on a mesh larger than the small copy.

    Tight to 3 %: a 14 x 12 periodic mesh has no mode at the P1-consistent symbol's
    maximum (cos theta = 1 - sqrt 3), so its largest eigenvalue is 2.4 % below the bound.
    """
    scene = fem_scene(size=(14.0, 12.0), boundary=BOUNDARIES[boundary], element=element, mass=mass)
    a = fem.assemble(fem.Layout.from_scene(scene))
    Mm = a.mass.toarray() if mass == "consistent" else np.diag(a.weights)
    top = scipy.linalg.eigh(a.stiffness.toarray(), Mm, eigvals_only=True)[-1]
    bound = fem.lap_bound(scene)
    assert top <= bound * (1 + 1e-12)
    assert bound <= top * 1.03
    assert fem.discretize(scene).lap_bound == bound


# -- sampling --------------------------------------------------------------------------------

@pytest.mark.parametrize("element,mesh,elem", [("P1", MeshTri1, ElementTriP1), ("Q1", MeshQuad1, ElementQuad1)])
def test_interpolation_equals_scikit_fem_probes(element, mesh, elem):
    h, nx, ny = 0.5, 7, 5
    a = fem.assemble(fem.Layout(element, h, nx, ny, (False, False), ()))
    m = mesh.init_tensor(np.arange(nx + 1) * h, np.arange(ny + 1) * h)
    rng = np.random.default_rng(2)
    pts = rng.uniform([0, 0], [nx * h, ny * h], size=(150, 2)).T
    nodal = rng.standard_normal(a.weights.size)
    on_mesh = np.empty(m.nvertices)
    ij = np.rint(m.p / h).astype(int)
    on_mesh[:] = nodal[a.nodes[ij[1], ij[0]]]
    want = Basis(m, elem()).probes(pts) @ on_mesh
    assert np.allclose(fem.interpolation(a, *pts) @ nodal, want, atol=1e-13)


@pytest.mark.parametrize("element", ["P1", "Q1"])
@pytest.mark.parametrize("boundary", ["periodic", "free", "periodic-x wall-y"])
def test_sample_is_the_interpolant_at_the_sample_centres(element, boundary):
    """A periodic field: nodal values on the periodic mesh, probed on the plain mesh by scikit-fem."""
    Lx, Ly, h = 12.0, 8.0, 0.5
    scene = fem_scene(size=(Lx, Ly), spacing=h, boundary=BOUNDARIES[boundary], element=element,
                      output={"sample_spacing": 2.0})
    d = fem.discretize(scene)

    def f(x, y):
        return np.cos(2 * np.pi * x / Lx) * np.sin(2 * np.pi * (y / Ly + 0.1)) + np.sin(4 * np.pi * x / Lx)

    mesh, elem = (MeshTri1, ElementTriP1) if element == "P1" else (MeshQuad1, ElementQuad1)
    m = mesh.init_tensor(np.arange(Lx / h + 1) * h, np.arange(Ly / h + 1) * h)
    X, Y = np.meshgrid(np.arange(6) * 2 + 1.0, np.arange(4) * 2 + 1.0)
    want = (Basis(m, elem()).probes(np.vstack([X.ravel(), Y.ravel()])) @ f(*m.p)).reshape(X.shape)
    got = d.sample(f(*d.points.T))
    assert got.shape == (4, 6)
    assert np.allclose(got, want, atol=1e-13)
    assert np.max(np.abs(got - f(X, Y))) < 0.1  # and it is the field, to O(h^2)


def test_points_are_the_mesh_vertices():
    d = fem.discretize(fem_scene(size=(6.0, 4.0), boundary={"left": "periodic", "right": "periodic",
                                                            "bottom": "free", "top": "free"}))
    got = {tuple(p) for p in d.points}
    assert got == {(float(i), float(j)) for i in range(6) for j in range(5)}  # x = 6 is x = 0


# -- dynamics --------------------------------------------------------------------------------

GROWTH = {  # boundary: (size, mode numbers), the mode near the fastest wavenumber k* = 0.530
    "periodic": ((48.0, 16.0), (3, 1)),   # cos(kx x + ky y), kx = ky = 2 pi / 16, |k| = 0.555
    "free": ((48.0, 8.0), (8, 0)),        # cos(kx x), kx = 8 pi / 48 = 0.524
}


@pytest.mark.parametrize("element,mass", VARIANTS)
@pytest.mark.parametrize("boundary", list(GROWTH))
def test_a_small_mode_grows_at_the_discrete_rate(element, mass, boundary):
    """sigma = -M lam (f0''(c0) + kappa lam) with lam the lattice symbol, to 1 %; within 3 % of sigma_k.

    Explicit Euler multiplies the mode by exactly 1 + dt sigma per step, so the
    measured rate is compared with log(1 + dt sigma) / dt.
    """
    (Lx, Ly), (mx, my) = GROWTH[boundary]
    h, c0, eps, T = 1.0, 0.4, 1e-6, 2.0
    scene = fem_scene(size=(Lx, Ly), spacing=h, boundary=boundary, element=element, mass=mass)
    d = fem.discretize(scene)
    fe = FreeEnergy.from_scene(scene)
    x, y = d.points.T
    if boundary == "periodic":
        kx, ky = 2 * math.pi * mx / Lx, 2 * math.pi * my / Ly
        mode = np.cos(kx * x + ky * y)
    else:
        kx, ky = math.pi * mx / Lx, 0.0
        mode = np.cos(kx * x)
    sigma = float(fe.discrete_growth_rate(symbol(element, mass, kx * h, ky * h, h), c0))
    assert sigma == pytest.approx(float(fe.growth_rate(math.hypot(kx, ky), c0)), rel=0.03)
    dt = 0.5 * fe.explicit_dt_limit(d.lap_bound)
    traj = schemes.integrate(d, fe, None, c0 + eps * mode, [0.0, T], {"scheme": "explicit-euler", "dt": dt})
    assert traj.status == "ok"
    rate = mode_rate(traj.fields, [0.0, T], d.sample(mode), c0)
    assert rate == pytest.approx(math.log1p(dt * sigma) / dt, rel=0.01)


@pytest.mark.parametrize("boundary", list(BOUNDARIES))
def test_mass_is_conserved_over_a_thousand_steps(boundary):
    scene = fem_scene(size=(12.0, 12.0), boundary=BOUNDARIES[boundary],
                      initial={"kind": "noise", "c0": 0.4, "amplitude": 0.05, "seed": 4},
                      time={"t_end": 55.0, "dt_max": 0.05, "outputs": 20})
    d = fem.discretize(scene)
    fe = FreeEnergy.from_scene(scene)
    c0 = initial.evaluate(scene, *d.points.T)
    times = schemes.output_times(55.0, 20)
    traj = schemes.integrate(d, fe, WallLaw.from_scene(scene, fe), c0, times, scene["time"])
    assert traj.status == "ok" and traj.steps >= 1000
    m = np.array(traj.mass)
    assert np.max(np.abs(m - m[0])) / m[0] < 1e-12


def test_run_reports_fem_through_the_cli_entry_point(tmp_path):
    scene = fem_scene(size=(16.0, 16.0), boundary="free", initial={"kind": "noise", "amplitude": 0.05},
                      time={"t_end": 20.0, "outputs": 3})
    summary, fields = run.simulate(scene, "fem")
    assert summary["status"] == "ok" and summary["mass_drift"] < 1e-12
    assert fields["c"].shape == (4, 16, 16)
    assert summary["solver_stats"]["nodes"] == 17 * 17


# -- slow: wetting and the seed's runs --------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("angle, law", WALLS)
def test_droplet_reaches_youngs_angle_at_half_spacing(angle, law):
    """Cubic law: the prescribed angle within 3 degrees. Paper law (seed eq. 25): its
    wall energy difference (gamma/6) cos(alpha) is far below sigma cos(alpha), so the droplet
    takes Young's angle for that energy (84.9 degrees for 60, 95.1 for 120), within 1 degree."""
    from sphch.wetting import contact_angle

    scene = droplet(angle, law)
    summary, fields = run.simulate(scene, "fem")
    assert summary["status"] == "ok" and summary["mass_drift"] < 1e-11
    half, end = (contact_angle(c, scene.sample_spacing, scene.periodic, "bottom") for c in fields["c"][1:])
    assert len(end) == 2 and np.allclose(half, end, atol=0.2)  # settled
    expected = young_angle(scene)
    if law == "cubic":
        assert expected == pytest.approx(angle, abs=1e-9)
    assert end == pytest.approx([expected] * 2, abs=3.0 if law == "cubic" else 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("element", ["P1", "Q1"])
def test_paper_periodic_to_30000_runs_ok(element):
    summary, _ = run.simulate(load(SCENES / "paper_periodic.toml", {"fem.element": element}), "fem")
    assert summary["status"] == "ok" and summary["times"][-1] == 30000.0
    assert summary["energy_increases"] == 0 and summary["mass_drift"] < 1e-11
