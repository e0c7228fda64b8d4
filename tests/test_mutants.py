"""A mutation suite: plausible bugs injected into each method (monkeypatching, never editing a file),
each of which at least one check below must catch.

Every check compares the code with a value that does not come from the code under test: the
continuous Laplacian of a Fourier or cosine mode, the linear growth rate of a mode
sigma_k = -M k^2 (f0''(c0) + kappa k^2), the wall energy of a uniform field (the wall length
times f_w(c0)) and its derivative, the zero column sums of W Lmu (mass conservation) on the
operator as assembled, and the observed order of a scheme. The bounds are the measured error
of the unmutated code times a margin (measured values beside each bound); the mutants move the
checked value by at least an order of magnitude more. The table mutant x first killing check is
printed at the end of the run (and kept as the test's ``mutants`` property in a JUnit report).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

import reference_solvers.fd as fd_mod
import reference_solvers.fem as fem_mod
import reference_solvers.spectral as spectral_mod
import sphch.grid as grid_mod
import sphch.sph.boundaries as sph_boundaries
import sphch.sph.neighbours as sph_neighbours
import sphch.sph.operators as sph_operators
from sphch import scene as scenes
from sphch import schemes
from sphch.methods import get
from sphch.schemes import convex, stabilised
from sphch.schemes.model import Model
from sphch.thermo import FreeEnergy, WallLaw
from studies.tasks.operators import mass_leak

from .test_schemes import _order

SCENES = Path(__file__).resolve().parent.parent / "studies" / "scenes"
METHODS = ("sph", "fd", "spectral", "fem")
WALL_METHODS = ("sph", "fd", "fem")
# Relative rms error of lap u against -k^2 u, u the lowest mode of a 32 x 32 box at spacing 0.5
# (sin sin periodic, cos cos with free sides), measured at 6d57e6f: sph 2.0e-3 | 1.7e-4,
# fd 8.0e-4 | 2.0e-4, spectral 9e-14 | 2.1e-13, fem 8.0e-4 | 1.1e-2 (P1 corners). Bound: about 2.5 x
# the measurement; a 2 % error is a bug.
LAPLACIAN_BOUND = {("sph", True): 5e-3, ("sph", False): 5e-4, ("fd", True): 2e-3, ("fd", False): 5e-4,
                   ("spectral", True): 1e-11, ("spectral", False): 1e-11, ("fem", True): 2e-3,
                   ("fem", False): 3e-2}
LEAK_BOUND = 1e-13  # measured at most 1.5e-17 (studies/specs/convergence.toml)
# |sigma - sigma_k| / |sigma_k| of the mode cos(4 pi x / 32) at spacing 0.5, measured at 6d57e6f:
# sph 2.8e-3, fd 2.0e-3, spectral 1.7e-12, fem 2.0e-3 (the operators' own error of k^2)
GROWTH_BOUND = {"sph": 7e-3, "fd": 5e-3, "spectral": 1e-10, "fem": 5e-3}
WALL_RTOL = 1e-9  # the closed forms hold to round-off: measured below 1e-14 at 6d57e6f
ORDER_TOL = 0.15  # as tests/test_schemes.py


def _periodic(spacing=0.5) -> scenes.Scene:
    return scenes.load(SCENES / "paper_periodic.toml", {"domain.size": [32, 32], "domain.spacing": spacing})


def _free(spacing=0.5) -> scenes.Scene:
    return scenes.load(SCENES / "paper_free_surface.toml", {"domain.size": [32, 32], "domain.spacing": spacing})


def _wall() -> scenes.Scene:
    return scenes.load(SCENES / "paper_wall_box.toml", {"domain.size": [24, 24], "wall.contact_angle": 60.0})


# -- checks: (passed, measured value) -------------------------------------------------------------

def laplacian_closed_form(method: str, sc: scenes.Scene) -> tuple[bool, float]:
    """lap u against -k^2 u for sin sin (periodic) or cos cos (free), relative rms."""
    disc = get(method).discretize(sc)
    f, lap, _ = sph_operators.smooth_mode(disc.points, sc.size, sc.periodic)
    W = disc.weights
    err = math.sqrt(float(W @ (disc.lap_c(f) - lap) ** 2) / float(W @ lap**2))
    mu_err = math.sqrt(float(W @ (disc.lap_mu(f) - lap) ** 2) / float(W @ lap**2))
    value = max(err, mu_err)
    return value <= LAPLACIAN_BOUND[method, sc.periodic[0]], value


def leak(method: str, sc: scenes.Scene) -> tuple[bool, float]:
    value = mass_leak(get(method).discretize(sc))
    return value <= LEAK_BOUND, value


def growth_rate(method: str) -> tuple[bool, float]:
    """The rate of a small cosine mode on c0 against the linear theory sigma_k = -M k^2 (f0''(c0) + kappa k^2)."""
    sc = _periodic(0.5)
    disc = get(method).discretize(sc)
    fe = FreeEnergy.from_scene(sc)
    model = Model(disc, fe, None)
    c0, eps = 0.4, 1e-6
    k = 2 * math.pi * 2 / sc.size[0]
    mode = np.cos(k * disc.points[:, 0])
    rate = model.rate(c0 + eps * mode)
    W = disc.weights
    sigma = float(W @ (rate * mode)) / (eps * float(W @ (mode * mode)))
    expected = -fe.M * k * k * (float(fe.d2f0(c0)) + fe.kappa * k * k)
    value = abs(sigma - expected) / abs(expected)
    return value <= GROWTH_BOUND[method], value


def wall_energy(method: str) -> tuple[bool, float]:
    """A uniform c0 in a box of walls: F = area f0(c0) + perimeter f_w(c0), and the weighted sum of
    mu - f0'(c0) = perimeter f_w'(c0) (the derivative of F under a uniform shift)."""
    sc = _wall()
    disc = get(method).discretize(sc)
    fe = FreeEnergy.from_scene(sc)
    wall = WallLaw.from_scene(sc, fe)
    model = Model(disc, fe, wall)
    c0 = 0.4
    c = np.full(disc.n, c0)
    Lx, Ly = sc.size
    area, perimeter = Lx * Ly, 2 * (Lx + Ly)
    F = area * float(fe.f0(c0)) + perimeter * float(wall.fw(c0))
    dF = perimeter * float(wall.dfw(c0))
    got_F = model.energy(c)
    got_dF = float(disc.weights @ (model.mu(c) - float(fe.df0(c0))))
    value = max(abs(got_F - F) / abs(F), abs(got_dF - dF) / abs(dF))
    return value <= WALL_RTOL, value


def bdf2_order(method: str = "spectral") -> tuple[bool, float]:
    """Self-convergence of convex-splitting BDF2 at fixed steps (tests/test_schemes.py): order 2."""
    p = _order(convex.ConvexBDF2, method, 0.0625, tolerance=1e-9)
    return abs(p - 2.0) <= ORDER_TOL, p


def stabilised_bdf2_order(method: str = "spectral") -> tuple[bool, float]:
    """The same for the linearly stabilised BDF2 (S = 2, as tests/test_schemes.py): order 2."""
    p = _order(stabilised.BDF2Stepper, method, 0.0625, tolerance=1e-3, S=2.0)
    return abs(p - 2.0) <= ORDER_TOL, p


def checks_of(method: str) -> list[tuple[str, callable]]:
    out = [(f"laplacian closed form, periodic ({method})", lambda: laplacian_closed_form(method, _periodic())),
           (f"laplacian closed form, free sides ({method})", lambda: laplacian_closed_form(method, _free())),
           (f"mass leak of raw Lmu, periodic ({method})", lambda: leak(method, _periodic(1.0))),
           (f"mass leak of raw Lmu, free sides ({method})", lambda: leak(method, _free(1.0))),
           (f"growth rate sigma_k ({method})", lambda: growth_rate(method))]
    if method in WALL_METHODS:
        out.append((f"wall energy closed form ({method})", lambda: wall_energy(method)))
    return out


def scheme_checks() -> list[tuple[str, callable]]:
    return [("observed order of convex BDF2 (spectral)", bdf2_order),
            ("observed order of stabilised BDF2 (spectral)", stabilised_bdf2_order)]


# -- mutants: (name, the method whose checks run, patch(monkeypatch)) --------------------------------

def _scaled(fn, factor):
    def wrapped(*a, **kw):
        return fn(*a, **kw) * factor
    return wrapped


def _one_row(fn, factor):
    def wrapped(*a, **kw):
        A = fn(*a, **kw).tolil()
        A[1, :] = A[1, :] * factor
        return A.tocsr()
    return wrapped


def _fem_assembly(transform):
    orig = fem_mod.assemble

    def wrapped(layout):
        a = orig(layout)
        return dataclasses.replace(a, stiffness=transform(a.stiffness))
    return wrapped


def _mirror_off_by_one(orig):
    def wrapped(particles, radius):
        pos, owner = orig(particles, radius)
        pos = pos.copy()
        low = pos[:, 0] < 0
        pos[low, 0] -= particles.spacing  # reflected about the first node's far face, not the side
        return pos, owner
    return wrapped


def _ghost_off_by_one(orig):
    def wrapped(n, h, periodic):
        D = orig(n, h, periodic).tolil()
        if not periodic:
            D[0, 0], D[0, 1] = -2.0 / (h * h), 2.0 / (h * h)  # ghost = the second cell instead of the first
        return D.tocsr()
    return wrapped


def _kappa_halved_in_mu(model, c):
    return model.fe.df0(c) - 0.5 * model.fe.kappa * model.disc.lap_c(c) + model.wall_term(c)


def _wall_sign_flipped(orig):
    def wrapped(model, c):
        return -orig(model, c)
    return wrapped


def _rewritten(mp, cls, name, old, new):
    """cls.name compiled again from its source with ``old`` replaced (the file is left as it is)."""
    fn = getattr(cls, name)
    src = textwrap.dedent(inspect.getsource(fn))
    assert old in src, f"{cls.__name__}.{name} no longer contains {old!r}: update this mutant"
    module = inspect.getmodule(fn)
    ns = dict(vars(module))
    exec(compile(src.replace(old, new), module.__file__, "exec"), ns)
    mp.setattr(cls, name, ns[name])


def _explicit_at_c0(mp):
    _rewritten(mp, convex.ConvexBDF2, "bdf2", "explicit = self.split.explicit(star)",
               "explicit = self.split.explicit(c0)")


def _stabilised_explicit_at_c0(mp):
    _rewritten(mp, stabilised.BDF2Stepper, "_bdf2", "self.explicit_part(star)", "self.explicit_part(c0)")


def _fem_wall_sign(orig):
    def wrapped(layout):
        a = orig(layout)
        return dataclasses.replace(a, wall_measure=-a.wall_measure)
    return wrapped


def _spectral_leak(orig):
    def wrapped(scene):
        k2 = orig(scene).copy()
        k2[0, 0] = k2[0, 1]  # the mean mode no longer in the kernel of L
        return k2
    return wrapped


MUTANTS = [
    ("sph: Laplacian x 1.02", "sph", lambda mp: mp.setattr(sph_operators, "brookshaw",
                                                           _scaled(sph_operators.brookshaw, 1.02))),
    ("fd: Laplacian x 1.02", "fd", lambda mp: mp.setattr(fd_mod, "laplacian", _scaled(fd_mod.laplacian, 1.02))),
    ("spectral: Laplacian x 1.02", "spectral", lambda mp: mp.setattr(spectral_mod, "symbol",
                                                                     _scaled(spectral_mod.symbol, 1.02))),
    ("fem: Laplacian x 1.02", "fem", lambda mp: mp.setattr(fem_mod, "assemble",
                                                           _fem_assembly(lambda K: K * 1.02))),
    ("shared: wall term's sign flipped in mu", "fd", lambda mp: mp.setattr(Model, "wall_term",
                                                                           _wall_sign_flipped(Model.wall_term))),
    ("sph: wall measure's sign flipped", "sph", lambda mp: mp.setattr(sph_boundaries, "wall_measure",
                                                                      _scaled(sph_boundaries.wall_measure, -1.0))),
    ("fem: wall measure's sign flipped", "fem", lambda mp: mp.setattr(fem_mod, "assemble",
                                                                      _fem_wall_sign(fem_mod.assemble))),
    ("fd: wall measure's sign flipped", "fd", lambda mp: mp.setattr(fd_mod, "wall_measure",
                                                                    _scaled(fd_mod.wall_measure, -1.0))),
    ("sph: mirror off by one node", "sph", lambda mp: mp.setattr(sph_neighbours, "mirror_images",
                                                                 _mirror_off_by_one(sph_neighbours.mirror_images))),
    ("fd: ghost cell off by one", "fd", lambda mp: mp.setattr(grid_mod, "_second_difference",
                                                              _ghost_off_by_one(grid_mod._second_difference))),
    ("shared: kappa halved in mu", "spectral", lambda mp: mp.setattr(Model, "mu", _kappa_halved_in_mu)),
    ("sph: mass leak (one row of L x 1.5)", "sph", lambda mp: mp.setattr(sph_operators, "brookshaw",
                                                                         _one_row(sph_operators.brookshaw, 1.5))),
    ("fd: mass leak (one row of L x 1.5)", "fd", lambda mp: mp.setattr(fd_mod, "laplacian",
                                                                       _one_row(fd_mod.laplacian, 1.5))),
    ("spectral: mass leak (mean mode not conserved)", "spectral",
     lambda mp: mp.setattr(spectral_mod, "symbol", _spectral_leak(spectral_mod.symbol))),
    ("fem: mass leak (one row of K x 1.5)", "fem", lambda mp: mp.setattr(fem_mod, "assemble",
                                                                         _fem_assembly(_one_row(lambda K: K, 1.5)))),
    ("convex BDF2: explicit part at c^n instead of the extrapolation", "scheme", _explicit_at_c0),
    ("stabilised BDF2: explicit part at c^n instead of the extrapolation", "scheme", _stabilised_explicit_at_c0),
]


def _first_kill(checks) -> tuple[str, float] | None:
    for name, check in checks:
        with np.errstate(all="ignore"):
            try:
                ok, value = check()
            except Exception as exc:  # a mutant that makes a check raise is caught by it
                return f"{name} (raised {type(exc).__name__})", math.nan
        if not ok:
            return name, value
    return None


def _checks_for(target: str):
    return scheme_checks() if target == "scheme" else checks_of(target)


@pytest.mark.parametrize("method", [*METHODS, "scheme"])
def test_every_check_passes_on_the_unmutated_code(method):
    for name, check in _checks_for(method):
        ok, value = check()
        assert ok, (name, value)


def test_one_row_of_the_sph_laplacian_scaled_is_caught_though_the_run_conserves_mass(monkeypatch):
    """The projection in sph.method.lap hides the leak from the mass of a run; the raw operator shows it."""
    monkeypatch.setattr(sph_operators, "brookshaw", _one_row(sph_operators.brookshaw, 1.5))
    disc = get("sph").discretize(_periodic(0.5))
    v = np.random.default_rng(1).standard_normal(disc.n)
    assert abs(float(disc.weights @ disc.lap_mu(v))) < 1e-12 * float(disc.weights @ np.abs(disc.lap_mu(v)))
    ok, value = leak("sph", _periodic(0.5))
    assert not ok and value > 1e3 * LEAK_BOUND, value


def test_every_mutant_is_killed(monkeypatch, record_property, capsys):
    table, survivors = [], []
    for name, target, patch in MUTANTS:
        with monkeypatch.context() as mp:
            patch(mp)
            get.cache_clear()
            kill = _first_kill(_checks_for(target))
        get.cache_clear()
        table.append((name, kill))
        if kill is None:
            survivors.append(name)
    width = max(len(n) for n, _ in table)
    lines = [f"{'mutant':<{width}}  first check that kills it (value)"]
    lines += [f"{n:<{width}}  " + (f"{k[0]} ({k[1]:.3g})" if k else "SURVIVED") for n, k in table]
    text = "\n".join(lines)
    record_property("mutants", text)
    with capsys.disabled():
        print("\n" + text)
    assert not survivors, text
