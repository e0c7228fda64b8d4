"""The shared time schemes: observed orders at fixed steps on every method, positivity and mass by
construction, and the stabilised schemes' lag made visible (docs/schemes.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import linalg as spla

from sphch import initial, run, scene as scenes, schemes
from sphch.methods import get
from sphch.schemes import newton
from sphch.schemes.convex import ConvexBDF2, ConvexEuler, ImplicitBDF2
from sphch.schemes.model import implicit_inverse
from sphch.schemes.stabilised import BDF2Stepper, EulerStepper
from sphch.thermo import FreeEnergy, WallLaw

SCENES = Path(__file__).resolve().parent.parent / "studies" / "scenes"
SMOOTH = {
    "domain": {"size": [16, 16], "spacing": 1.0, "boundary": "periodic"},
    "initial": {"kind": "expression",
                "expr": "0.4 + 0.05 * cos(2 * pi * x / Lx) * cos(2 * pi * y / Ly) + 0.03 * sin(4 * pi * x / Lx)"},
    "time": {"t_end": 2.0},
}


def _stepped(stepper_cls, method, steps, **kw):
    sc = scenes.validate(SMOOTH)
    disc = get(method).discretize(sc)
    model = schemes.Model(disc, FreeEnergy.from_scene(sc), None)
    c = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
    stepper = stepper_cls(model, schemes.Trajectory(), **kw)
    t = 0.0
    stepper.accepted(t, c)
    for h in steps:
        c, _, why = stepper.trial(c, h)
        assert why is None
        t += h
        stepper.accepted(t, c)
    return c


def _order(stepper_cls, method, expected_h, **kw):
    hs = [expected_h, expected_h / 2, expected_h / 4]
    cs = [_stepped(stepper_cls, method, [h] * round(SMOOTH["time"]["t_end"] / h), **kw) for h in hs]
    e1, e2 = np.max(np.abs(cs[0] - cs[1])), np.max(np.abs(cs[1] - cs[2]))
    return math.log2(e1 / e2)


CONVEX = {"tolerance": 1e-9}  # a tolerance this small makes Newton converge to round-off


@pytest.mark.parametrize("method", ["spectral", "fd", "fem", "sph"])
@pytest.mark.parametrize("scheme, kw, order, tol", [
    (ConvexEuler, CONVEX, 1.0, 0.1),
    (ConvexBDF2, CONVEX, 2.0, 0.15),
    (ConvexBDF2, dict(CONVEX, douglas_dupont=0.0), 2.0, 0.15),
    (ImplicitBDF2, CONVEX, 2.0, 0.15),
    (EulerStepper, {"tolerance": 1e-3, "S": 1.0}, 1.0, 0.1),
    (BDF2Stepper, {"tolerance": 1e-3, "S": 2.0}, 2.0, 0.15),
], ids=["convex-euler", "convex-bdf2", "convex-bdf2-no-dd", "implicit-bdf2", "stabilised-euler", "stabilised-bdf2"])
def test_observed_order_at_fixed_steps(method, scheme, kw, order, tol):
    """Self-convergence at steps 1/16, 1/32, 1/64 to t = 2 on a smooth two-mode field."""
    p = _order(scheme, method, 0.0625, **kw)
    assert abs(p - order) <= tol, p


@pytest.mark.parametrize("scheme", [ConvexBDF2, ImplicitBDF2], ids=["convex-bdf2", "implicit-bdf2"])
def test_variable_step_bdf2_is_second_order(scheme):
    """Steps alternating between 1.2 h and h / 1.2 (step ratios w = 1.44 and 0.69, where the variable-step
    coefficients differ from the fixed-step ones), self-convergence as h halves: order 2 +- 0.15."""
    ratio, pairs = 1.2, 8
    h = SMOOTH["time"]["t_end"] / (pairs * (ratio + 1 / ratio))

    def run_at(k):
        return _stepped(scheme, "spectral", [h / k * f for _ in range(pairs * k) for f in (ratio, 1 / ratio)], **CONVEX)

    c1, c2, c4 = run_at(1), run_at(2), run_at(4)
    p = math.log2(np.max(np.abs(c1 - c2)) / np.max(np.abs(c2 - c4)))
    assert abs(p - 2.0) <= 0.15, p


def _paper(**over):
    base = {"domain.size": [24, 24], "time.t_end": 60.0, "time.outputs": [20, 40, 60]}
    base.update(over)
    return scenes.load(SCENES / "paper_periodic.toml", base)


def test_convex_splitting_records_its_iterations_and_conserves_mass():
    summary, _ = run.simulate(_paper(**{"time.scheme": "convex-splitting", "time.tolerance": 1e-2}), "fd")
    assert summary["status"] == "ok"
    assert summary["newton_iterations"] >= summary["steps"] > 0
    assert summary["krylov_iterations"] >= summary["newton_iterations"]
    assert summary["mass_drift"] < 1e-12
    assert summary["energy_increases"] == 0


def test_sharp_box_stays_inside_the_open_interval_without_rejections():
    """The seed's discontinuous start (0.99 in 0.01) at spacing 0.5: the log part implicit keeps c in
    (0, 1) at every Newton iterate, so no step is rejected for leaving it."""
    sc = scenes.load(SCENES / "paper_droplet.toml", {
        "domain.size": [20, 10], "domain.spacing": 0.5, "initial.lower": [6.0, 0.0], "initial.upper": [14.0, 5.0],
        "time.t_end": 0.5, "time.outputs": [0.01, 0.1, 0.5], "time.scheme": "convex-splitting",
        "time.tolerance": 1e-2})
    summary, _ = run.simulate(sc, "fd")
    assert summary["status"] == "ok", summary["reason"]
    assert "inadmissible" not in summary["rejections"]
    assert 0 < min(summary["c_min"]) and max(summary["c_max"]) < 1
    assert summary["mass_drift"] < 1e-12


@pytest.mark.parametrize("method", ["fd", "spectral"])
def test_a_field_outside_the_spinodal_decays_to_uniform_and_the_run_ends_ok(method):
    """c0 = 0.07 (the spinodal starts at 0.1192) with free surfaces: every mode decays, and late on
    Newton's updates are round-off of the residual, 4-8 eps max|c|. A stop below that was never met:
    both runs read "diverged at t = 3100-3144, step below dt_min" (24^2 and 50^2). The end state is c0
    everywhere (mass is exact)."""
    sc = scenes.load(SCENES / "paper_free_surface.toml", {"domain.size": [24, 24], "initial.c0": 0.07,
                                                          "time.t_end": 5000, "time.outputs": [1000, 5000]})
    summary, fields = run.simulate(sc, method)
    assert summary["status"] == "ok", summary["reason"]
    c = fields["c"][-1]
    assert np.ptp(c) < 1e-9 and abs(c.mean() - 0.07) < 1e-12


def test_newton_follows_a_deep_quench_through_the_forming_of_its_phases_and_the_coarsening_after():
    """kT = 0.05: bulk c falls to about 1e-9 around t = 22 (24^2, fd). With the resolvent as Newton's only
    preconditioner the steps collapsed once the phases had formed (to 1e-5 and below near t = 50-75, where
    GMRES reached its cap at every update); with the Jacobian's factorisation where the resolvent falls
    short the run coarsens to t = 150 in about a thousand steps. At the end the two bulk phases sit
    where a uniform chemical potential puts them: for the log potential far in a phase,
    kT ln c_A = mu - omega and kT ln(1 - c_B) = -mu - omega, so whatever mu (Gibbs-Thomson) is, the
    geometric mean of the two distances is the binodal's exp(-omega / kT). Measured: 10^-0.30 of it
    (c_A 2.4 times it, 1 - c_B 0.10 times), at the defaults and at tolerance 1e-4 alike."""
    summary, _ = run.simulate(_paper(**{"free_energy.kT": 0.05, "time.t_end": 150.0, "time.outputs": [30, 150],
                                        "time.max_steps": 3000}), "fd")
    assert summary["status"] == "ok", summary["reason"]
    assert summary["jacobian_factorisations"] > 0
    fe = FreeEnergy.from_scene(_paper(**{"free_energy.kT": 0.05}))
    low, _ = fe.binodal
    c_a, c_b = summary["c_min"][-1], 1.0 - summary["c_max"][-1]
    assert abs(0.5 * math.log10(c_a * c_b / low**2)) < 0.5, (c_a, c_b, low)
    assert abs(summary["mass_drift"]) < 1e-12


@dataclass(frozen=True)
class RecordedSystem:
    """A Newton update's linear system J x = rhs recorded from a run (tests/data), with its dense solve."""
    model: schemes.Model
    a: float
    h: float
    kh: float
    rtol: float
    D: np.ndarray
    rhs: np.ndarray
    J: np.ndarray
    exact: np.ndarray


def _recorded_system(name: str, **over) -> RecordedSystem:
    d = np.load(Path(__file__).parent / "data" / f"{name}.npz")
    sc = _paper(**over)
    disc = get("fd").discretize(sc)
    fe = FreeEnergy.from_scene(sc)
    (a, h, kh, rtol), D, rhs = (float(d[k]) for k in ("a", "h", "kh", "rtol")), d["D"], d["rhs"]
    J = np.column_stack([a * e - h * fe.M * disc.lap_mu(D * e - kh * disc.lap_c(e)) for e in np.eye(disc.n)])
    return RecordedSystem(schemes.Model(disc, fe, None), a, h, kh, rtol, D, rhs, J, np.linalg.solve(J, rhs))


def test_newton_holds_the_bulk_phases_of_a_deep_quench_at_the_binodal_between_outputs():
    """kT = 0.07 with fem (24^2, to t = 150): the resolvent's GMRES reaches its tolerance at every update
    and, with Newton's updates measured in c alone, the run never factorised and a bulk phase's ln c
    swung by half a decade and more from output to output (the mean of the two phases' log10 distance
    to the binodal, which Gibbs-Thomson leaves at 0, reached -0.46). Measured in mu's units in the bulk,
    Newton turns to the Jacobian's factorisation and that mean stays within 0.14 of 0 at every output
    from t = 105 on (the first with bulk in both phases)."""
    from studies.analyses.stability import binodal_gaps

    sc = _paper(**{"free_energy.kT": 0.07, "time.t_end": 150.0, "time.outputs": [60, 75, 90, 105, 120, 135, 150]})
    summary, fields = run.simulate(sc, "fem")
    assert summary["status"] == "ok", summary["reason"]
    assert summary["jacobian_factorisations"] > 0
    # a phase has nodes 2 interface widths from the other only from t of about 100 on (NaN before)
    means = [m for m in (0.5 * (a + b) for a, b in binodal_gaps(sc.data, fields["c"])) if not math.isnan(m)]
    assert len(means) >= 3 and max(abs(m) for m in means) < 0.25, means


def test_the_jacobians_factorisation_solves_a_newton_update_the_resolvent_cannot():
    """A linear system of the kT = 0.05 run above (24^2, fd, t ~ 40: D from -1.8 to 1.1e10, the first
    the resolvent fell short on; recorded in tests/data). Preconditioned by the resolvent at one S,
    GMRES stops at a residual near its tolerance 1e-4 with the update 10 % wrong (the bulk's rows hide
    its error); with the sparse LU of J the update is the dense solve's to round-off."""
    s = _recorded_system("deep_quench_newton_system", **{"free_energy.kT": 0.05})

    def error(lu):
        traj = schemes.Trajectory()
        x = newton.jacobian_solve(s.model, s.a, s.h, s.kh, s.D, s.rhs, traj, s.rtol, lu)
        return np.abs(x - s.exact).max() / np.abs(s.exact).max(), traj.factorisations

    assert error(None) == (pytest.approx(0.1, rel=0.5), 0)
    err, factorisations = error(newton.Factorisation(exact=True))
    assert factorisations == 1 and err < 1e-10


def test_a_stale_factorisation_applied_in_mus_units_solves_the_next_jacobian_as_a_fresh_one_would():
    """The recorded kT = 0.05 system, factorised at a D whose bulk nodes (D above the cap, 188 of 576, D up
    to 1e10) each sit up to a factor 2 away (as between the steps of a deep quench): applied in mu's
    units (``newton.Factorisation``), the stale factorisation preconditions J at the recorded D within
    ``STALE_ITERATIONS`` to ``STALE_RTOL`` x the tolerance, and the update is the dense solve's to 1e-6,
    with no new factorisation. Applied as it is (the ratio of the Lambdas left out), it falls short and
    the Jacobian is factorised anew."""
    s = _recorded_system("deep_quench_newton_system", **{"free_energy.kT": 0.05})
    cap = newton.s_cap(s.model)
    spread = np.exp(np.random.default_rng(0).uniform(-math.log(2), math.log(2), s.D.size))
    lu = newton.Factorisation(exact=True)
    lu.refresh(s.model.disc, s.a, s.h * s.model.fe.M, s.kh, np.where(s.D > cap, np.maximum(s.D * spread, cap), s.D),
               cap, schemes.Trajectory())
    traj = schemes.Trajectory()
    x = newton.jacobian_solve(s.model, s.a, s.h, s.kh, s.D, s.rhs, traj, s.rtol, lu)
    assert traj.factorisations == 0 and traj.krylov <= newton.STALE_ITERATIONS
    assert np.abs(x - s.exact).max() <= 1e-6 * np.abs(s.exact).max()


@pytest.mark.parametrize("spread", [0.5, 0.05])
def test_gmres_on_a_preconditioned_system_takes_scipys_iterations_and_reaches_its_tolerance(spread):
    """``newton._gmres_preconditioned`` against a dense solve and scipy's GMRES without ``M`` on the same
    nonsymmetric system: a spectrum within [0.5, 1] (few iterations, as Newton's systems) and one
    down to 0.05 (more than ``KRYLOV_RESTART`` iterations, so a restart): the residual is within the
    tolerance, and the iterations are scipy's (an Arnoldi residual that were wrong would stop early or late)."""
    rng = np.random.default_rng(11)
    n = 400
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    A = Q @ np.diag(np.geomspace(spread, 1.0, n)) @ Q.T + 0.05 * rng.normal(size=(n, n)) / math.sqrt(n)
    b = rng.normal(size=n)
    rtol = 1e-6
    counts = schemes.Trajectory()
    x, converged = newton._gmres_preconditioned(lambda v: A @ v, b, rtol, counts, cycles=20)
    assert converged
    assert np.linalg.norm(A @ x - b) <= 1.01 * rtol * np.linalg.norm(b)
    assert np.abs(x - np.linalg.solve(A, b)).max() <= 1e-3 * np.abs(x).max()
    ticks = []
    spla.gmres(A, b, rtol=rtol, atol=0.0, restart=newton.KRYLOV_RESTART, maxiter=20,
               callback=ticks.append, callback_type="pr_norm")
    assert counts.krylov == len(ticks)
    assert (counts.krylov > newton.KRYLOV_RESTART) == (spread < 0.1)


def test_the_preconditioners_s_between_the_interfaces_and_the_bulk_saves_gmres_iterations():
    """A linear system of the paper's scene (32^2, fd, t ~ 2000, h = 22.6: D from -1.14 in the interfaces to
    20.9 in the bulk; recorded in tests/data). The resolvent at S = sqrt(|min D| max D) with the Lambda
    scaling reaches GMRES's tolerance in at most 0.6 of the iterations it takes at S = max D (measured
    13 against 29, scipy's GMRES stopping on the preconditioned residual and on J's own). ``jacobian_solve``,
    which runs GMRES on the preconditioned system and stops on its residual alone at half the tolerance
    (D stays below 4 S_cap here), takes no more (measured 8), and its update is the dense solve's to within
    the tolerance (measured 0.09 of it)."""
    s = _recorded_system("paper_newton_system", **{"domain.size": [32, 32]})
    D = s.D
    traj = schemes.Trajectory()
    x = newton.jacobian_solve(s.model, s.a, s.h, s.kh, D, s.rhs, traj, s.rtol)
    assert np.abs(x - s.exact).max() / np.abs(s.exact).max() < 3 * s.rtol

    def iterations(S):
        counts = schemes.Trajectory()
        lam = np.maximum(D, S) / S

        def prec(r):
            return implicit_inverse(s.model.disc, r, s.h, s.model.fe.M, S, s.kh, s.a, approximate=True) / lam

        newton._gmres(lambda v: s.J @ v, s.rhs, prec, s.rtol, counts)
        return counts.krylov

    S, _ = newton._preconditioner(D, np.inf)
    assert S == pytest.approx(math.sqrt(-D.min() * D.max()), rel=0.2)
    assert traj.krylov <= iterations(S) <= 0.6 * iterations(float(np.max(D)))


def test_stabilised_bdf2_reports_its_lag_on_a_deep_quench():
    """kT = 0.1: S = max f0'' = 2.4e3 slows every mode; the measured lag exceeds the tolerance, and with
    time.lag_limit set the run ends as failed instead of ok."""
    over = {"free_energy.kT": 0.1, "time.scheme": "semi-implicit", "time.t_end": 30.0, "time.outputs": [30]}
    summary, _ = run.simulate(_paper(**over), "spectral")
    assert summary["status"] == "ok" and summary["stabilisation_lag"] > 1
    summary, _ = run.simulate(_paper(**over, **{"time.lag_limit": 1.0}), "spectral")
    assert summary["status"] == "failed" and "stabilisation lag" in summary["reason"]


def _fine(model, c, t0, h, stepper=ConvexBDF2, substeps=256):
    """The exact step from c (no history): a fresh BDF2 stepper at h / substeps (Euler start at an
    eighth of that), converged to round-off."""
    st = stepper(model, schemes.Trajectory(), 1e-6, 0.0)
    st.accepted(t0, c)
    t, ref = t0, c.copy()
    for k in range(substeps + 2):
        step = min(h / substeps / (8 if k < 2 else 1), t0 + h - t)
        if step <= 1e-14 * h:
            break
        ref, _, why = st.trial(ref, step)
        assert why is None, why
        t += step
        st.accepted(t, ref)
    return ref


def _effectivities(sc, stepper, targets) -> list[float]:
    """Estimated / actual local error of the first accepted BDF2 step at or after each target time, the
    actual one against a step of 256 substeps of the same scheme from the same state."""
    disc = get("fd").discretize(sc)
    fe = FreeEnergy.from_scene(sc)
    model = schemes.Model(disc, fe, WallLaw.from_scene(sc, fe))
    c0 = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
    todo, found = list(targets), []

    class Probe(stepper):
        def trial(self, c, h):
            new, err, why = super().trial(c, h)
            t = self.history[-1][0]
            if todo and t >= todo[0] and len(self.history) >= 3 and why is None and err <= self.tol:
                todo.pop(0)
                actual = np.max(np.abs(new - _fine(model, c, t, h, stepper)))
                found.append(err * np.max(np.abs(new - c)) / actual)
            return new, err, why

    traj = schemes.Trajectory()
    schemes.control.adaptive(model, Probe(model, traj, 1e-2, 0.0), traj, c0, [0.0, 2 * targets[-1]],
                             dt0=0.01, tolerance=1e-2, round_nearest=True)
    assert len(found) == len(targets)
    return found


@pytest.mark.parametrize("stepper", [ConvexBDF2, ImplicitBDF2], ids=["convex-splitting", "implicit"])
@pytest.mark.parametrize("kT, targets", [(0.21, (20.0, 45.0, 55.0)), (0.1, (15.0, 25.0, 40.0))])
def test_error_estimate_effectivity(kT, targets, stepper):
    """Estimated / actual local error of accepted BDF2 steps (``_effectivities``) on the paper's scene and
    the kT = 0.1 quench: inside [1/3, 3] before, at and after separation."""
    sc = _paper(**{"free_energy.kT": kT, "time.tolerance": 1e-2,
                   "time.douglas_dupont": 0.0, "time.t_end": 2 * targets[-1], "time.outputs": [2 * targets[-1]]})
    found = _effectivities(sc, stepper, targets)
    assert all(1 / 3 <= e <= 3 for e in found), found


@pytest.mark.parametrize("stepper", [ConvexBDF2, ImplicitBDF2], ids=["convex-splitting", "implicit"])
def test_error_estimate_effectivity_on_the_droplet_box(stepper):
    """The seed's droplet box (0.99 in 0.01 on a wall, 60 degrees) in a 24 x 12 wall box: the estimate
    inside [1/3, 3] while the box's corners round off and the droplet spreads (t = 0.1 to 50)."""
    targets = (0.1, 1.0, 10.0, 50.0)
    sc = scenes.load(SCENES / "paper_droplet.toml", {
        "domain.size": [24, 12], "initial.lower": [7.0, 0.0], "initial.upper": [17.0, 6.0],
        "wall.contact_angle": 60.0, "time.tolerance": 1e-2, "time.douglas_dupont": 0.0,
        "time.t_end": 2 * targets[-1], "time.outputs": [2 * targets[-1]]})
    found = _effectivities(sc, stepper, targets)
    assert all(1 / 3 <= e <= 3 for e in found), found


def test_global_error_is_proportional_to_the_tolerance():
    """Separation time (spread of c reaching 0.5) against a run at tolerance 1e-6: the error falls in
    proportion to the tolerance, fitted slope 0.8-1.2 over tolerances 1e-2, 3e-3, 1e-3."""
    outs = list(np.arange(30.0, 70.0 + 1e-9, 0.5))

    def t_sep(tol):
        s, _ = run.simulate(_paper(**{"time.tolerance": tol,
                                       "time.douglas_dupont": 0.0, "time.t_end": 70.0, "time.outputs": outs}), "fd")
        spread = np.array(s["c_max"]) - np.array(s["c_min"])
        t = np.array(s["times"])
        i = int(np.argmax(spread >= 0.5))
        return t[i - 1] + (0.5 - spread[i - 1]) * (t[i] - t[i - 1]) / (spread[i] - spread[i - 1])

    ref = t_sep(1e-6)
    tols = [1e-2, 3e-3, 1e-3]
    errors = [abs(t_sep(tol) - ref) / ref for tol in tols]
    slope = np.polyfit(np.log(tols), np.log(errors), 1)[0]
    assert 0.8 <= slope <= 1.2, (slope, errors)


@pytest.mark.parametrize("h", [8.0, 32.0])
def test_convex_euler_decreases_the_energy_at_steps_far_past_the_convexity_scale(h):
    """Fixed steps of 8 and 32 on a separating field (24^2, fd): theta is below 1 there, every step's
    problem stays strictly convex, so Newton converges, and F falls at every step (the Euler bound,
    docs/schemes.md). With theta forced to 1 the step is not convex and Newton fails at both sizes."""
    sc = scenes.validate({"domain": {"size": [24, 24], "boundary": "periodic"},
                          "initial": {"c0": 0.4, "amplitude": 0.05, "seed": 3}, "time": {"t_end": 1.0}})
    disc = get("fd").discretize(sc)
    model = schemes.Model(disc, FreeEnergy.from_scene(sc), None)
    c = initial.evaluate(sc, disc.points[:, 0], disc.points[:, 1])
    stepper = ConvexEuler(model, schemes.Trajectory(), 1e-6)
    assert stepper.split.implicit_weight(h) < 1.0
    stepper.accepted(0.0, c)
    energies = [model.energy(c)]
    for k in range(1, 41):
        c, _, why = stepper.trial(c, h)
        assert why is None, why
        stepper.accepted(k * h, c)
        energies.append(model.energy(c))
    assert np.all(np.diff(energies) < 0)
    assert energies[-1] < 0.5 * energies[0]  # the steps did move the field


def test_newton_update_keeps_mass_and_the_open_interval_and_is_newton_in_the_log_far_from_it():
    """``newton._update``: c + delta where a node keeps half its distance to the boundary it moves
    towards; beyond, Newton's step in the log of that distance (c e^(delta/c + 1/2) / 2 near 0), so
    that an update asking a node to fall by decades, or past 0 or 1, lands inside (0, 1); the mass
    that adds is removed, so the weighted mean of c is unchanged."""
    rng = np.random.default_rng(5)
    W = rng.uniform(0.5, 1.5, 400)
    c = rng.uniform(1e-9, 1 - 1e-9, 400)
    delta = rng.normal(0.0, 0.3, 400)
    delta -= (W @ delta) / W.sum()
    new, bent = newton._update(c, delta, W, singular=True)
    assert np.all((new > 0) & (new < 1))
    assert abs(W @ new - W @ c) <= 1e-12 * (W @ c)
    assert bent > 0.1
    small = 1e-3 * np.minimum(c, 1 - c) * np.sign(delta)
    small -= (W @ small) / W.sum()
    near, bent_near = newton._update(c, small, W, singular=True)
    assert np.allclose(near, c + small, rtol=0, atol=1e-12) and bent_near <= 1e-12
    # a node asked to fall a thousand times its distance to 0 falls by the trust region's e^-3 after
    # the join at half the distance; the mass it did not give up is taken back from the other node
    two, w2 = np.array([1e-3, 0.5]), np.array([1e-3, 1.0])
    far, _ = newton._update(two, np.array([-1.0, 1e-3]), w2, singular=True)
    assert 0.9 <= far[0] / (0.5e-3 * np.exp(-3.0)) <= 1.1 and abs(w2 @ far - w2 @ two) < 1e-15
    got, bent = newton._update(c, delta, W, singular=False)
    assert np.array_equal(got, c + delta) and bent == 0.0

