"""Every method's resolvent solves (I - a Lmu + b Lmu Lc) x = r, checked through the method's own operators
(and its one-pass form on Lmu r, where it has one).

The FFT-diagonal resolvents keep their inverse symbol per (a, b) (``transforms.InverseSymbol``); the pairs
below share an a or a b, as a Newton solve's preconditioner and the error estimate's filter at S = 0 do,
so a symbol kept under too short a key is handed back for the wrong step.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sphch import scene as scenes, schemes
from sphch.methods import get
from sphch.schemes import newton
from sphch.thermo import FreeEnergy

PERIODIC = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": "periodic"}, "time": {"t_end": 1.0}}
FREE = {"domain": {"size": [12, 10], "spacing": 1.0, "boundary": "free"}, "time": {"t_end": 1.0}}
PAIRS = ((0.3, 0.2), (0.3, 5.0), (0.0, 5.0), (0.0, 0.2), (12.0, 5.0))


@pytest.mark.parametrize("method", ["fd", "spectral", "fem", "sph"])
@pytest.mark.parametrize("raw", [PERIODIC, FREE], ids=["periodic", "free"])
def test_the_resolvent_inverts_its_operator_at_pairs_sharing_a_or_b(method, raw):
    disc = get(method).discretize(scenes.validate(raw))
    r = np.random.default_rng(5).standard_normal(disc.n)
    for a, b in PAIRS + PAIRS:  # twice: the second round is served from the kept symbols
        x = disc.solve(a, b, r)
        back = x - a * disc.lap_mu(x) + b * disc.lap_mu(disc.lap_c(x))
        assert np.abs(back - r).max() <= 1e-9 * np.abs(r).max(), (a, b)
        if disc.solve_lap is not None:  # the one-pass resolvent of Lmu r, where the method has one
            want = disc.solve(a, b, disc.lap_mu(r))
            assert np.abs(disc.solve_lap(a, b, r) - want).max() <= 1e-9 * np.abs(want).max(), (a, b)


@pytest.mark.parametrize("method", ["fd", "spectral", "fem", "sph"])
@pytest.mark.parametrize("raw", [PERIODIC, FREE], ids=["periodic", "free"])
def test_newtons_preconditioned_operator_is_the_preconditioner_applied_to_the_jacobian(method, raw):
    """Newton's GMRES runs on Lambda^-1 P^-1 J written as Lambda^-1 v - Lambda^-1 P^-1 h M Lmu ((D - S) v)
    (``newton.operators``), which holds only where the resolvent inverts P itself: checked against the
    preconditioner applied to the Jacobian, with D across the spinodal and the bulk and the Lambda scaling on."""
    disc = get(method).discretize(scenes.validate(raw))
    model = SimpleNamespace(disc=disc, fe=SimpleNamespace(M=1.3))
    rng = np.random.default_rng(6)
    D, v = rng.uniform(-1.2, 21.0, disc.n), rng.standard_normal(disc.n)
    S = 5.0
    _, prec, pjac = newton.operators(model, 1.5, 0.7, 2.4, D, SimpleNamespace(solves=0), S, np.maximum(D, S) / S)
    if not disc.exact_resolvent:  # fem's P1 lattice inverse at free corners: a preconditioner only, and
        assert method == "fem" and raw is FREE  # the operator is prec(jac(v)) as written (not evidence)
        return
    # J composed of the method's exact Laplacians: ``jac`` may be the method's own, near J only (SPH's)
    want = prec(disc.newton_jacobian(1.5, 0.7 * model.fe.M, D, 2.4)(v))
    assert np.abs(pjac(v) - want).max() <= 1e-9 * np.abs(want).max()


@pytest.mark.parametrize("method, raw", [("sph", {**PERIODIC, "sph": {"disorder": 0.05}}), ("fem", FREE)],
                         ids=["sph-disordered", "fem-free"])
def test_newtons_update_where_the_resolvent_only_preconditions_is_the_dense_solve(method, raw):
    """Where the resolvent is a preconditioner only, GMRES runs on prec(J v) and stops on its residual
    alone below 4 S_cap (``newton.jacobian_solve``): its update is the dense solve of J x = rhs to within the
    tolerance (measured 0.27 and 0.33 of it), in no more iterations than scipy's GMRES on J with the same
    preconditioner, which also holds J's own residual to it (measured 3 against 4 and 2 against 4)."""
    sc = scenes.validate(raw)
    disc = get(method).discretize(sc)
    assert not disc.exact_resolvent
    model = schemes.Model(disc, FreeEnergy.from_scene(sc), None)
    rng = np.random.default_rng(7)
    D, rhs = rng.uniform(-1.2, 21.0, disc.n), rng.standard_normal(disc.n)
    a, h, kh, rtol = 1.5, 0.7, 2.0, 0.1
    jac = newton.operators(model, a, h, kh, D, schemes.Trajectory())[0]
    J = np.column_stack([jac(e) for e in np.eye(disc.n)])
    exact = np.linalg.solve(J, rhs)
    traj = schemes.Trajectory()
    x = newton.jacobian_solve(model, a, h, kh, D, rhs, traj, rtol)
    assert np.abs(x - exact).max() <= rtol * np.abs(exact).max()
    scipys = schemes.Trajectory()
    S, lam = newton._preconditioner(D, newton.s_cap(model))
    _, prec, _ = newton.operators(model, a, h, kh, D, scipys, S, lam)
    newton._gmres(jac, rhs, prec, rtol, scipys)
    assert 0 < traj.krylov <= scipys.krylov
