"""Interface measures against closed forms."""

import math

import numpy as np
import pytest

from sphch import metrics


def _disc(n=100, R=20.0, cx=50.0, cy=50.0, width=1.5, spacing=1.0):
    x = (np.arange(n) + 0.5) * spacing
    X, Y = np.meshgrid(x, x)
    r = np.hypot(X - cx, Y - cy)
    return 0.5 * (1 - np.tanh((r - R) / width))


def test_contour_of_a_disc_is_its_circumference():
    assert metrics.omega_contour(_disc(), 1.0, (True, True)) == pytest.approx(2 * math.pi * 20, rel=2e-3)


def test_contour_across_the_periodic_seam_is_counted_once_and_whole():
    # disc centred on the corner: four quarters that join across both seams
    f = _disc(cx=0.0, cy=0.0)
    f = np.maximum(f, np.maximum(_disc(cx=100.0, cy=0.0), np.maximum(_disc(cx=0.0, cy=100.0), _disc(cx=100.0, cy=100.0))))
    assert metrics.omega_contour(f, 1.0, (True, True)) == pytest.approx(2 * math.pi * 20, rel=5e-3)
    # a stripe crossing the seam: two straight interfaces of length L each
    x = np.arange(64) + 0.5
    stripe = np.tile(0.5 * (np.tanh((np.minimum(x, 64 - x) - 10) / 1.5) + 1), (64, 1))
    assert metrics.omega_contour(stripe, 1.0, (True, True)) == pytest.approx(128.0, rel=1e-9)


def test_canny_edges_of_a_disc_count_about_its_circumference():
    om = metrics.omega_canny(_disc(), 1.0, (True, True))
    assert om == pytest.approx(2 * math.pi * 20, rel=0.12)  # pixels of a digital circle: 8-connected
    assert metrics.omega_canny(np.full((50, 50), 0.4), 1.0, (True, True)) == 0.0


def test_epsilon_is_eq_27():
    assert metrics.epsilon([110.0, 90.0], [100.0, 100.0]) == pytest.approx([0.01, 0.01])
    assert math.isnan(metrics.epsilon([1.0], [0.0])[0])


def test_power_law_recovers_an_exponent_and_its_interval():
    t = np.geomspace(500, 30000, 20)
    rng = np.random.default_rng(0)
    om = 3000 * t ** (-1 / 3) * np.exp(rng.normal(0, 0.02, t.size))
    fit = metrics.power_law(t, om, (500, 30000))
    assert fit["ci_low"] < -1 / 3 < fit["ci_high"]
    assert fit["ci_high"] - fit["ci_low"] < 0.05
    assert metrics.power_law(t, np.zeros_like(t), (500, 30000))["n_points"] == 0


def test_shapes_layers_and_disc():
    x = np.arange(50) + 0.5
    X, Y = np.meshgrid(x, x)
    layers = 0.5 * (1 + np.tanh((np.abs(Y - 25) - 10) / 1.5))
    assert metrics.interface_shape(layers, 1.0, (False, False)) == "layers"
    assert metrics.interface_shape(_disc(50, 8, 25, 25), 1.0, (False, False)) == "disc"
    assert metrics.interface_shape(_disc(50, 12, 0.5, 0.5), 1.0, (False, False)) == "disc"  # quarter disc
    assert metrics.interface_shape(np.full((50, 50), 0.1), 1.0, (False, False)) == "uniform"


def _grid(n=64):
    x = np.arange(n) + 0.5
    return np.meshgrid(x, x)


@pytest.mark.parametrize("mx, my, wavelength", [(4, 0, 16.0), (0, 8, 8.0), (3, 4, 64 / 5)])
def test_structure_length_of_one_fourier_mode_is_its_wavelength(mx, my, wavelength):
    X, Y = _grid()
    f = 0.4 + 0.1 * np.cos(2 * np.pi * (mx * X + my * Y) / 64)
    assert math.isclose(metrics.structure_length(f, 1.0, (True, True)), wavelength, rel_tol=1e-12)
    # the spacing scales lengths: the same samples 0.5 apart are a field of half the size
    assert math.isclose(metrics.structure_length(f, 0.5, (True, True)), wavelength / 2, rel_tol=1e-12)


def test_structure_length_averages_each_shell_before_its_first_moment():
    """Two modes of equal power in shells 4 and 8: each shell's S is its power over the number of lattice
    modes in the shell, counted here by brute force, so k_1 = (4 S_4 + 8 S_8) / (S_4 + S_8) (2 pi / 64)."""
    X, Y = _grid()
    f = 0.5 + 0.1 * np.cos(2 * np.pi * 4 * X / 64) + 0.1 * np.cos(2 * np.pi * 8 * Y / 64)
    m = np.arange(-32, 32)
    shells = np.rint(np.hypot(*np.meshgrid(m, m))).astype(int)
    S4, S8 = 1 / np.sum(shells == 4), 1 / np.sum(shells == 8)
    k1 = (4 * S4 + 8 * S8) / (S4 + S8) * 2 * np.pi / 64
    assert math.isclose(metrics.structure_length(f, 1.0, (True, True)), 2 * np.pi / k1, rel_tol=1e-12)


def test_structure_length_reflects_a_closed_axis_instead_of_wrapping_it():
    # cos(pi 3 y / L) on cell centres meets n.grad c = 0 at both ends: reflected, a wave of length 2L/3
    X, Y = _grid()
    f = 0.5 + 0.1 * np.cos(np.pi * 3 * Y / 64)
    assert math.isclose(metrics.structure_length(f, 1.0, (True, False)), 2 * 64 / 3, rel_tol=1e-12)
    # wrapped instead, its jump at the seam would add short waves and shorten l
    assert metrics.structure_length(f, 1.0, (True, True)) < 0.9 * 2 * 64 / 3
    assert math.isnan(metrics.structure_length(np.full((16, 16), 0.3), 1.0, (True, True)))
