"""The SPH method end to end on the shared schemes: linear growth, mass, sampling, walls, free surfaces.

Independent values: the discrete and continuum linear growth rates (thermo), exact
conservation of mass, Young's law for the cubic wall energy, the spinodal, and the
equilibrium shapes with free surfaces (seed eqs. 29-30).
"""

import dataclasses
import math

import numpy as np
import pytest

from sphch import initial, metrics, run, schemes, sph, wetting
from sphch.sph import operators
from sphch.cli import main as cli_main
from sphch.grid import centres
from sphch.scene import load
from sphch.thermo import FreeEnergy, WallLaw
from tests.conftest import SCENES, WALLS, make_scene, mode_rate

FE = FreeEnergy("regular_solution", kappa=2.0, M=1.0)


def _run(sc):
    summary, fields = run.simulate(sc, "sph")
    assert summary["status"] == "ok", summary["reason"]
    return summary, fields


@pytest.mark.parametrize("scheme", ["explicit-euler", "semi-implicit"])
@pytest.mark.parametrize("k_over_kstar, waves", [(1.0, 2), (1.35, 3)])
def test_a_small_mode_grows_at_the_discrete_rate_of_the_assembled_laplacian(scheme, k_over_kstar, waves):
    k_star = FE.fastest_wavenumber(0.4)
    k = k_over_kstar * k_star
    Lx = waves * 2 * math.pi / k
    h = Lx / 24
    sc = make_scene(domain={"size": [Lx, 8 * h], "spacing": h},
                    initial={"kind": "expression", "expr": f"0.4 + 1e-6*cos({2 * waves}*pi*x/Lx)"},
                    time={"scheme": scheme, "t_end": 20.0, "outputs": [10.0, 20.0], "dt": 0.01,
                          "tolerance": 1e-5})
    _, fields = _run(sc)
    mode = np.cos(k * (np.arange(24) + 0.5) * h)[None, :]
    rate = mode_rate(fields["c"], fields["times"], mode, 0.4, first=1, last=2)
    asm = operators.assemble(sc)
    f = np.cos(k * asm.particles.x[:, 0])
    lam = -float(f @ (asm.laplacian @ f)) / float(f @ f)
    discrete, continuum = float(FE.discrete_growth_rate(lam, 0.4)), float(FE.growth_rate(k, 0.4))
    assert rate == pytest.approx(discrete, rel=0.01)
    if k_over_kstar == 1.0:
        assert rate == pytest.approx(continuum, rel=0.03)
    else:
        # near the cut-off the SPH rate is its own: the test tells the two apart
        assert abs(continuum - discrete) > 0.05 * discrete


WALL = {"wall": {"contact_angle": 60.0}}
MIXED = {"left": "periodic", "right": "periodic", "bottom": "wall", "top": "free"}


def _mass_scene(boundary, d, time):
    b = MIXED if boundary == "mixed" else boundary
    extra = WALL if boundary in ("wall", "mixed") else {}
    return make_scene(domain={"size": [24.0, 24.0], "boundary": b}, sph={"disorder": d},
                      initial={"kind": "noise", "c0": 0.4, "amplitude": 0.05}, time=dict(time, outputs=5), **extra)


def _assert_mass_conserved(sc, steps):
    summary, _ = _run(sc)
    assert summary["steps"] >= steps
    assert summary["mass_drift"] < 1e-12
    assert summary["energy_increases"] == 0


@pytest.mark.parametrize("boundary", ["periodic", "free", "wall", "mixed"])
@pytest.mark.parametrize("d", [0.0, 0.05])
def test_mass_drift_over_1000_explicit_steps_is_round_off(boundary, d):
    _assert_mass_conserved(_mass_scene(boundary, d, {"scheme": "explicit-euler", "t_end": 10.0, "dt": 0.01}), 1000)


SEMI = {"scheme": "semi-implicit", "t_end": 50.0, "dt": 0.01, "dt_max": 0.05}


@pytest.mark.parametrize("boundary", ["periodic", "free", "wall", "mixed"])
@pytest.mark.parametrize("d", [0.0, pytest.param(0.05, marks=pytest.mark.slow)])
def test_mass_drift_over_1000_semi_implicit_steps_is_round_off(boundary, d):
    _assert_mass_conserved(_mass_scene(boundary, d, SEMI), 1000)


def test_mass_drift_of_cg_solves_on_disordered_particles_is_round_off():
    # the fast share of the slow cases above: 200 steps, every boundary kind at once
    _assert_mass_conserved(_mass_scene("mixed", 0.05, dict(SEMI, t_end=10.0)), 200)


def test_sampling_is_the_identity_on_the_lattice_and_shepard_with_disorder():
    sc = make_scene(domain={"size": [16.0, 12.0], "boundary": "free"})
    disc = sph.discretize(sc)
    c = np.random.default_rng(0).random(disc.n)
    np.testing.assert_array_equal(disc.sample(c), c.reshape(12, 16))
    for d in (0.05, 0.25):
        dd = sph.discretize(sc.with_overrides({"sph.disorder": d}))
        np.testing.assert_allclose(dd.sample(np.full(dd.n, 0.3)), 0.3, rtol=1e-14)
        # a linear field is off by at most the displacement (zeroth-order Shepard weights)
        lin = 0.1 * dd.points[:, 0] + 0.05 * dd.points[:, 1]
        X, Y = np.meshgrid(centres(16, 1.0), centres(12, 1.0))
        err = np.abs(dd.sample(lin) - (0.1 * X + 0.05 * Y)).max()
        assert err <= (0.1 + 0.05) * (1 + 2 * d) + 1e-12


def test_omega_of_one_field_does_not_depend_on_the_papers_disorder():
    expr = "0.5 + 0.49*tanh((6 + 1.5*cos(3*arctan2(y - 16, x - 16)) - hypot(x - 16, y - 16))/1.5)"
    sc = make_scene(domain={"size": [32.0, 32.0]}, initial={"kind": "expression", "expr": expr})
    grid_field = initial.on_grid(sc, 1.0)
    ref = metrics.omega_contour(grid_field, 1.0, (True, True))
    for d, tol in ((0.0, 1e-12), (0.05, 0.005)):
        disc = sph.discretize(sc.with_overrides({"sph.disorder": d}))
        c = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
        f = disc.sample(c)
        assert metrics.omega_contour(f, 1.0, (True, True)) == pytest.approx(ref, rel=tol)
        assert metrics.omega_canny(f, 1.0, (True, True)) == pytest.approx(
            metrics.omega_canny(grid_field, 1.0, (True, True)), rel=0.03)


@pytest.mark.parametrize("boundary", ["wall", "mixed"])
def test_wall_measure_is_the_wall_length_and_mu_is_the_energy_gradient(boundary):
    b = MIXED if boundary == "mixed" else boundary
    sc = make_scene(domain={"size": [20.0, 16.0], "boundary": b}, sph={"disorder": 0.05},
                    wall={"contact_angle": 60.0, "law": "cubic"})
    disc = sph.discretize(sc)
    wall_length = 2 * (20 + 16) if boundary == "wall" else 20
    assert disc.wall_measure.sum() == pytest.approx(wall_length, rel=0.05)
    fe = FreeEnergy.from_scene(sc)
    model = schemes.Model(disc, fe, WallLaw.from_scene(sc, fe))
    c = initial.evaluate(sc.with_overrides({"initial.amplitude": 0.3}), disc.points[:, 0], disc.points[:, 1])
    mu = model.mu(c)
    rng = np.random.default_rng(0)
    for i in rng.choice(disc.n, 6, replace=False).tolist() + [0]:
        e = np.zeros(disc.n)
        e[i] = 1e-5
        dF = (model.energy(c + e) - model.energy(c - e)) / 2e-5
        assert dF == pytest.approx(disc.weights[i] * mu[i], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("alpha", [60.0, 120.0])
def test_cubic_wall_law_gives_youngs_angle(alpha):
    sc = load(SCENES / "paper_droplet.toml", {"wall.contact_angle": alpha, "wall.law": "cubic"})
    _, fields = _run(sc)
    angles = wetting.contact_angle(fields["c"][-1], 1.0, (False, False), "bottom")
    assert len(angles) == 2
    assert angles == pytest.approx([alpha, alpha], abs=2.0)


def test_below_the_spinodal_the_papers_noise_decays():
    # c0 = 0.05 lies below the spinodal (0.1192): no spinodal decomposition, the
    # mixture stays uniform (the Cahn-Hilliard model has no nucleation)
    sc = load(SCENES / "paper_free_surface.toml", {"initial.c0": 0.05, "time.t_end": 200.0, "time.outputs": 4,
                                                   "domain.size": [32, 32]})
    _, fields = _run(sc)
    spread = [float(np.ptp(c)) for c in fields["c"]]
    assert spread[-1] < 0.1 * spread[0]
    assert metrics.interface_shape(fields["c"][-1], 1.0, (False, False)) == "uniform"


def test_free_surfaces_shrink_two_drops_to_one_disc_at_c0_005():
    # c0 = 0.05 < 1/(4 pi) (seed eq. 30): the equilibrium is a disc. Below the spinodal
    # there is no decomposition, so the phases start separated: two drops, the smaller
    # of which dissolves into the larger (Ostwald ripening)
    drops = "tanh((5 - hypot(x - 16, y - 24))/1.5) + tanh((2.5 - hypot(x - 34, y - 22))/1.5)"
    sc = make_scene(domain={"size": [48.0, 48.0], "boundary": "free"},
                    initial={"kind": "expression", "expr": f"0.01 + 0.49*(2 + {drops})"},
                    time={"t_end": 2000.0, "outputs": 4})
    c0 = float(np.mean(initial.on_grid(sc, 1.0)))
    assert FE.binodal[0] < c0 < 1 / (4 * math.pi)
    assert metrics.interface_shape(initial.on_grid(sc, 1.0), 1.0, (False, False)) == "other"
    _, fields = _run(sc)
    final = fields["c"][-1]
    assert metrics.interface_shape(final, 1.0, (False, False)) == "disc"
    # the surviving drop is round: its contour length is that of a circle of its area
    (line,) = metrics.contours(final, 1.0, (False, False))
    x, y = line[:, 0], line[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    assert metrics.omega_contour(final, 1.0, (False, False)) == pytest.approx(2 * math.sqrt(math.pi * area),
                                                                             rel=0.02)


def test_free_surfaces_give_layers_across_a_narrow_channel():
    # a channel one fastest wavelength wide: the interfaces straighten across it and
    # meet the free sides at 90 degrees (n.grad c = 0), the layered state of seed eq. (30)
    sc = load(SCENES / "paper_free_surface.toml", {"domain.size": [48, 12], "time.t_end": 2000.0,
                                                   "time.outputs": 4})
    _, fields = _run(sc)
    final = fields["c"][-1]
    assert metrics.interface_shape(final, 1.0, (False, False)) == "layers"
    for line in metrics.contours(final, 1.0, (False, False)):
        assert np.ptp(line[:, 0]) < 1.0  # straight across the channel


@pytest.mark.parametrize("scheme", ["explicit-euler", "semi-implicit"])
def test_sphch_run_writes_a_result_with_both_schemes(tmp_path, scheme, capsys):
    out = tmp_path / scheme
    code = cli_main(["run", str(SCENES / "paper_periodic.toml"), "--method", "sph", "--out", str(out),
                     "--set", "domain.size=[24, 24]", "--set", "time.t_end=5", "--set", f'time.scheme="{scheme}"',
                     "--set", "sph.disorder=0.05"])
    assert code == 0
    summary, fields = run.read_result(out)
    assert summary["status"] == "ok" and summary["method"] == "sph"
    assert fields["c"].shape[1:] == (24, 24)
    stats = summary["solver_stats"]
    assert stats["particles"] == 576
    if scheme == "semi-implicit":
        assert stats["iterations"] > 0 and stats["solves"] == summary["solves"]
    assert "sph: ok" in capsys.readouterr().out


# ---- the seed paper's long runs ---------------------------------------------------------------

@pytest.mark.slow
def test_paper_periodic_runs_to_30000_and_coarsens_like_the_spectral_reference():
    sc = load(SCENES / "paper_periodic.toml")
    summary, _ = _run(sc)
    assert summary["times"][-1] == pytest.approx(30000.0)
    assert summary["energy_increases"] == 0
    assert summary["mass_drift"] < 1e-11
    fit = summary["exponent_canny"]
    assert math.isfinite(fit["ci_low"]) and math.isfinite(fit["ci_high"])
    print(f"sph Omega(t) exponent over {fit['window']}: {fit['exponent']:.4f} "
          f"[{fit['ci_low']:.4f}, {fit['ci_high']:.4f}], wall time {summary['wall_time_s']:.1f} s")
    ref, _ = run.simulate(sc, "spectral")
    assert fit["exponent"] == pytest.approx(ref["exponent_canny"]["exponent"], abs=0.05)


@pytest.mark.slow
def test_paper_free_surface_ends_in_an_equilibrium_that_free_surfaces_admit():
    """Seed eq. (30) makes layers the minimum for c0 = 0.4: straight interfaces, each one side long
    (50). With free surfaces a quarter disc in a corner is a local minimum too, its arc
    sqrt(pi A) for the minority area A (56 here); which one a single run reaches depends on its
    coarsening history (the scene file; at this scheme SPH's run of the shipped seed reaches the
    quarter disc). So this checks that the run ends in one of the two, with that shape's length,
    not in an interior disc (2 sqrt(pi A)) or with interfaces left over."""
    sc = load(SCENES / "paper_free_surface.toml")
    summary, fields = _run(sc)
    final = fields["c"][-1]
    shape = metrics.interface_shape(final, 1.0, (False, False))
    omega = metrics.omega_contour(final, 1.0, (False, False))
    print(f"paper_free_surface (c0 = 0.4): {shape}, Omega = {omega:.1f}")
    assert shape in ("layers", "disc")
    if shape == "layers":
        expected = 50.0 * len(metrics.contours(final, 1.0, (False, False)))
    else:
        frac = float(np.mean(final > 0.5))
        expected = math.sqrt(math.pi * min(frac, 1.0 - frac) * final.size)
    assert omega == pytest.approx(expected, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("alpha, law", WALLS)
def test_paper_droplet_reaches_equilibrium_with_both_wall_laws(law, alpha):
    sc = load(SCENES / "paper_droplet.toml", {"wall.contact_angle": alpha, "wall.law": law})
    _, fields = _run(sc)
    angles = [wetting.contact_angle(c, 1.0, (False, False), "bottom") for c in fields["c"][-3:]]
    print(f"droplet {law} alpha = {alpha}: angles at the last three outputs {angles}")
    assert np.ptp(np.array(angles)) < 0.5  # equilibrium: the angle no longer changes
    if law == "cubic":
        assert angles[-1] == pytest.approx([alpha, alpha], abs=2.0)
    else:
        # the seed's law with gamma = 0.5 moves the angle towards alpha, not all the way
        assert all(min(alpha, 90.0) - 0.5 <= a <= max(alpha, 90.0) + 0.5 for a in angles[-1])


def test_implicit_scheme_on_disordered_particles_preconditions_with_the_lattice_inverse_alone():
    # Newton's GMRES needs a fixed approximation of the resolvent, not the solve: the lattice inverse
    # gives the same solution as the CG-solved resolvent (within the time tolerance) at no CG iteration
    sc = make_scene(domain={"size": [24.0, 24.0]}, sph={"disorder": 0.1, "seed": 2},
                    initial={"kind": "noise", "c0": 0.4, "amplitude": 0.05, "seed": 3},
                    time={"t_end": 40.0, "outputs": [10.0, 40.0]})
    disc = sph.discretize(sc)
    assert disc.precondition is not None and disc.approximate_solve is disc.precondition
    exact = dataclasses.replace(disc, precondition=None)
    c0 = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
    fe = FreeEnergy.from_scene(sc)
    cg_before = disc.stats["iterations"]
    lattice = schemes.integrate(disc, fe, None, c0, [0.0, 10.0, 40.0], sc["time"])
    assert disc.stats["iterations"] == cg_before == 0
    solved = schemes.integrate(exact, fe, None, c0, [0.0, 10.0, 40.0], sc["time"])
    assert disc.stats["iterations"] > 0
    assert lattice.status == solved.status == "ok"
    spread = np.ptp(solved.fields[-1])
    assert spread > 0.3                                   # the noise has grown into domains
    diff = np.max(np.abs(lattice.fields[-1] - solved.fields[-1]))
    assert diff < 3 * sc["time"]["tolerance"] * spread, diff
