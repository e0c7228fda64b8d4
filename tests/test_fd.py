"""Finite differences: the operator is py-pde's, the linear theory is exact, mass is conserved,
and py-pde's own solver computes the same trajectory."""

import math

import numpy as np
import pde
import pytest
from scipy import sparse
from scipy.sparse.linalg import eigsh, spsolve

from reference_solvers import fd, fd_pypde
from sphch.run import simulate
from sphch.scene import SceneError
from sphch.thermo import FreeEnergy, WallLaw
from sphch.wetting import contact_angle

from .conftest import WALLS, droplet, make_scene, mode_rate, young_angle

MIXED = {"left": "periodic", "right": "periodic", "bottom": "wall", "top": "free"}
CORNERS = {"left": "wall", "right": "free", "bottom": "wall", "top": "wall"}
BOUNDARIES = ["periodic", "free", MIXED, CORNERS]


def scene_with(boundary, size=(12.0, 8.0), spacing=0.5, **sections):
    wall = {"wall": {"contact_angle": 60.0}} if "wall" in str(boundary) else {}
    return make_scene(domain={"size": list(size), "spacing": spacing, "boundary": boundary}, **wall, **sections)


def as_pypde(scene, c):
    ny, nx = scene.shape()
    return pde.ScalarField(fd.pypde_grid(scene), c.reshape(ny, nx).T)


@pytest.mark.parametrize("boundary", BOUNDARIES)
def test_laplacians_equal_pypde_operators_on_random_fields(boundary):
    sc = scene_with(boundary)
    fe = FreeEnergy.from_scene(sc)
    wall = WallLaw.from_scene(sc, fe)
    bc_c, bc_mu = fd.pypde_conditions(sc, fe, wall)
    disc = fd.discretize(sc)
    c = np.random.default_rng(1).uniform(0.05, 0.95, disc.n)
    field = as_pypde(sc, c)
    ref_mu = field.laplace(bc_mu, backend="scipy").data.T.ravel()
    assert np.max(np.abs(disc.lap_mu(c) - ref_mu)) < 1e-12 * np.max(np.abs(ref_mu))
    # c's operator with py-pde's nonlinear wetting ghost cells = Lc c minus the wall term / kappa
    ref_c = field.laplace(bc_c, backend="scipy").data.T.ravel()
    wall_term = disc.wall_measure * wall.dfw(c) / disc.weights if wall else 0.0
    assert np.max(np.abs(disc.lap_c(c) - wall_term / fe.kappa - ref_c)) < 1e-12 * np.max(np.abs(ref_c))


@pytest.mark.parametrize("boundary", ["periodic", "free", MIXED])
def test_resolvent_solves_the_sparse_system(boundary):
    sc = scene_with(boundary)
    disc = fd.discretize(sc)
    L = fd.laplacian(sc)
    r = np.random.default_rng(2).normal(size=disc.n)
    for a, b in ((0.3, 0.2), (12.0, 40.0)):
        A = (sparse.identity(disc.n) - a * L + b * (L @ L)).tocsc()
        assert np.max(np.abs(disc.solve(a, b, r) - spsolve(A, r))) < 1e-11


@pytest.mark.parametrize("boundary", ["periodic", "free", MIXED])
def test_lap_bound_is_the_spectral_radius(boundary):
    sc = scene_with(boundary)
    top = eigsh(-fd.laplacian(sc).astype(float), k=1, which="LA", return_eigenvectors=False)[0]
    assert fd.lap_bound(sc) == pytest.approx(top, rel=1e-10)


def test_gradient_energy_is_the_matrix_form_and_converges_to_the_integral():
    # c = cos(2 pi x / Lx) cos(pi y / Ly) satisfies both periodic-x and Neumann-y:
    # 1/2 int |grad c|^2 = 1/2 (kx^2 + ky^2) Lx Ly / 4
    b = {"left": "periodic", "right": "periodic", "bottom": "free", "top": "free"}
    errors = []
    for h in (0.5, 0.25):
        sc = scene_with(b, spacing=h)
        disc = fd.discretize(sc)
        x, y = disc.points.T
        c = np.cos(2 * np.pi * x / 12) * np.cos(np.pi * y / 8)
        G = disc.gradient_energy(c)
        assert G == pytest.approx(-0.5 * disc.weights @ (c * disc.lap_c(c)), rel=1e-12)
        exact = 0.5 * ((2 * np.pi / 12) ** 2 + (np.pi / 8) ** 2) * 12 * 8 / 4
        errors.append(abs(G - exact) / exact)
    assert errors[1] < errors[0] / 3.5  # second order


def test_wall_measure_is_the_wall_length_and_doubles_in_corners():
    sc = scene_with(CORNERS, spacing=0.5)
    G = fd.wall_measure(sc).reshape(sc.shape())
    assert G.sum() == pytest.approx(12.0 + 12.0 + 8.0)  # bottom, top, left walls
    assert G[0, 0] == G[-1, 0] == 1.0 and G[0, -1] == 0.5 and G[5, 5] == 0.0


def test_nodes_are_pypde_cell_centres_and_sampling_is_second_order():
    errors = []
    for h in (0.5, 0.25):
        sc = scene_with("free", spacing=h, output={"sample_spacing": 1.0})
        disc = fd.discretize(sc)
        x, y = disc.points.T
        assert x.min() == y.min() == h / 2
        f = lambda x, y: np.cos(np.pi * x / 12) * np.cos(2 * np.pi * y / 8)  # noqa: E731
        X, Y = np.meshgrid(np.arange(12) + 0.5, np.arange(8) + 0.5)
        errors.append(np.max(np.abs(disc.sample(f(x, y)) - f(X, Y))))
    assert errors[1] < errors[0] / 3.5


@pytest.mark.parametrize("boundary,mode", [("periodic", "cos(2*pi*4*x/Lx)"), ("free", "cos(pi*8*x/Lx)")])
def test_a_single_mode_grows_at_the_discrete_rate(boundary, mode):
    """Linear stability (docs/model.md, free energies): k = 2 pi/12 (k* = 2 pi/11.85); the 5-point symbol is
    lam = (2 - 2 cos kh)/h^2, the rate sigma = -M lam (f0''(c0) + kappa lam)."""
    eps, T = 1e-6, 20.0
    sc = scene_with(boundary, size=(48.0, 8.0), spacing=1.0,
                    initial={"kind": "expression", "expr": f"0.4 + {eps}*{mode}"},
                    time={"scheme": "explicit-euler", "dt": 0.005, "t_end": T, "outputs": [T]})
    summary, fields = simulate(sc, "fd")
    assert summary["status"] == "ok"
    X = np.meshgrid(fields["x"], fields["y"])[0]
    k = 2 * np.pi / 12
    rate = mode_rate(fields["c"], fields["times"], np.cos(k * X))
    fe = FreeEnergy.from_scene(sc)
    lam = 2 - 2 * math.cos(k)
    assert rate == pytest.approx(float(fe.discrete_growth_rate(lam, 0.4)), rel=0.01)
    assert rate == pytest.approx(float(fe.growth_rate(k, 0.4)), rel=0.03)


@pytest.mark.parametrize("scheme", ["explicit-euler", "semi-implicit", "semi-implicit-euler"])
@pytest.mark.parametrize("boundary", ["periodic", "free", CORNERS])
def test_mass_drift_below_1e12_over_1000_steps(boundary, scheme):
    if scheme == "explicit-euler":
        time = {"scheme": scheme, "dt": 0.005, "t_end": 5.0, "outputs": 5}
    else:
        time = {"scheme": scheme, "dt": 0.01, "dt_max": 0.05, "t_end": 50.0, "outputs": 5}
    sc = scene_with(boundary, size=(24.0, 24.0), spacing=1.0, initial={"amplitude": 0.05}, time=time)
    summary, _ = simulate(sc, "fd")
    assert summary["status"] == "ok" and summary["steps"] >= 1000
    assert summary["mass_drift"] < 1e-12


def short_run(boundary, **time):
    outputs = [1.0, 2.5, 5.0]  # multiples of dt: py-pde's fixed stepper lands on them exactly
    return scene_with(boundary, size=(24.0, 16.0), spacing=1.0, initial={"amplitude": 0.05},
                      fd={"pypde_backend": "numpy"},
                      time={"scheme": "explicit-euler", "dt": 0.005, "t_end": 5.0, "outputs": outputs} | time)


@pytest.mark.parametrize("boundary", ["periodic", "free", MIXED])
def test_shared_euler_and_pypde_euler_agree_at_fixed_dt(boundary):
    sc = short_run(boundary)
    ours, f_ours = simulate(sc, "fd")
    theirs, f_theirs = simulate(sc, "fd-pypde")
    assert ours["status"] == theirs["status"] == "ok"
    assert theirs["steps"] == ours["steps"] == 1000
    assert np.allclose(f_ours["times"], f_theirs["times"], rtol=0, atol=1e-9)
    assert np.max(np.abs(f_ours["c"] - f_theirs["c"])) < 1e-10
    assert np.max(np.abs(f_ours["c"][-1] - f_ours["c"][0])) > 1e-3  # the field did evolve
    assert theirs["energy"] == pytest.approx(ours["energy"], rel=1e-12)


@pytest.mark.parametrize("boundary", ["periodic", "free"])
def test_pypde_adaptive_euler_agrees_with_a_converged_fd_run(boundary):
    """py-pde's adaptive Euler at tolerance 1e-5 (absolute local error per step) against fd's
    explicit Euler at dt = 2e-4 (itself converged to ~1e-6): within 1e-4 in the field."""
    ref, f_ref = simulate(short_run(boundary, dt=2e-4), "fd")
    sc = short_run(boundary, scheme="semi-implicit", dt=1e-3).with_overrides({"fd.pypde_tolerance": 1e-5})
    got, f_got = simulate(sc, "fd-pypde")
    assert got["status"] == "ok" and got["steps"] < ref["steps"] / 10
    assert np.max(np.abs(f_got["c"] - f_ref["c"])) < 1e-4


def test_pypde_blowup_is_reported_not_recorded():
    sc = short_run("periodic", dt=0.05, t_end=20.0, outputs=[5.0, 10.0, 20.0])
    summary, fields = simulate(sc, "fd-pypde")
    assert summary["status"] == "diverged" and summary["reason"].startswith("py-pde")
    assert 0 < summary["t_fail"] <= 20.0
    assert np.all(np.isfinite(fields["c"])) and len(fields["times"]) < 4


def test_pypde_bulk_potentials_are_the_models():
    c = np.linspace(0.02, 0.98, 49)
    paper = FreeEnergy("regular_solution", 2.0, 1.0, omega=1.0, kT=0.21)
    well = FreeEnergy("double_well", 2.0, 1.0, rho=3.0, c_alpha=0.1, c_beta=0.8)
    for fe in (paper, well):
        df0, params = fd_pypde.CahnHilliardModelPDE(fe, None, None)._bulk()
        assert np.allclose(df0(c, *params), fe.df0(c), rtol=1e-13, atol=1e-13)


def test_pypde_keys_are_validated():
    with pytest.raises(SceneError, match="fd.pypde_backend.*'auto', 'numba', 'numpy'"):
        make_scene(fd={"pypde_backend": "jax"})
    with pytest.raises(SceneError, match="fd.pypde_tolerance"):
        make_scene(fd={"pypde_tolerance": 0.0})


# -- slow: wetting, the seed's periodic run, py-pde's compiled backend, convergence ------------

@pytest.mark.slow
@pytest.mark.parametrize("angle, law", WALLS)
def test_droplet_reaches_youngs_angle_at_half_spacing(angle, law):
    """Cubic law: Young's angle is the prescribed one, required within 3 degrees.
    Paper law (seed eq. 25): its wall energy difference (gamma/6) cos(alpha) is far below
    sigma cos(alpha), so it reaches Young's angle for that energy (84.9 deg for 60, 95.1 for
    120), not the prescribed one; required within 1 degree of that."""
    sc = droplet(angle, law)
    summary, fields = simulate(sc, "fd")
    assert summary["status"] == "ok" and summary["mass_drift"] < 1e-11
    half, end = (contact_angle(c, sc.sample_spacing, sc.periodic, "bottom") for c in fields["c"][1:])
    assert len(end) == 2 and np.allclose(half, end, atol=0.2)  # equilibrium
    expected = young_angle(sc)
    if law == "cubic":
        assert expected == pytest.approx(angle, abs=1e-9)
    assert end == pytest.approx([expected] * 2, abs=3.0 if law == "cubic" else 1.0)


@pytest.mark.slow
def test_paper_periodic_to_30000(paper_periodic):
    summary, _ = simulate(paper_periodic, "fd")
    assert summary["status"] == "ok" and summary["times"][-1] == 30000.0
    assert summary["energy_increases"] == 0 and summary["mass_drift"] < 1e-11


@pytest.mark.slow
def test_pypde_numba_backend_runs_the_same_trajectory():
    sc = short_run(MIXED)
    numba_run, f_numba = simulate(sc.with_overrides({"fd.pypde_backend": "numba"}), "fd-pypde")
    numpy_run, f_numpy = simulate(sc, "fd-pypde")
    assert numba_run["status"] == numpy_run["status"] == "ok"
    assert np.max(np.abs(f_numba["c"] - f_numpy["c"])) < 1e-10


SMOOTH_MODES = "0.4 + 0.05*(cos(2*pi*x/Lx) + cos(4*pi*y/Ly) + sin(2*pi*(x + 2*y)/Lx))"


@pytest.mark.slow
def test_fd_converges_to_spectral_at_second_order():
    """A smooth periodic scene (64 x 64, to t = 200, separated by then) by fd at spacing 1, 1/2,
    1/4 against spectral at 1/4, all sampled at spacing 1. Every run takes the same 1600 fixed
    steps of the linearly stabilised BDF2 (dt_max = dt, no rejections), so the temporal error is common to all and the
    differences are spatial (halving dt changes the errors in the third digit)."""
    def run(method, h):
        sc = make_scene(domain={"size": [64.0, 64.0], "spacing": h},
                        initial={"kind": "expression", "expr": SMOOTH_MODES},
                        time={"t_end": 200.0, "outputs": [200.0], "scheme": "semi-implicit", "dt": 0.125,
                              "dt_max": 0.125, "tolerance": 0.99, "energy_check": False},
                        output={"sample_spacing": 1.0})
        summary, fields = simulate(sc, method)
        assert summary["status"] == "ok" and summary["rejected_steps"] == 0
        return fields["c"][-1]

    ref = run("spectral", 0.25)
    assert ref.min() < 0.05 and ref.max() > 0.95  # separated: interfaces, not a linear regime
    errors = [np.max(np.abs(run("fd", h) - ref)) for h in (1.0, 0.5, 0.25)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert errors[-1] < 5e-3
    assert 1.8 < orders[-1] < 2.2 and orders[0] > 1.6
