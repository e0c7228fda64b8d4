"""Contact angle from the c = 1/2 contour, on synthetic caps whose angle is known exactly."""

import math

import numpy as np
import pytest

from sphch.wetting import contact_angle, contact_points

LX, LY = 80.0, 64.0
R, XC = 22.0, 37.0


def cap(alpha, h=1.0, xc=XC, width=3.0, size=(LX, LY)):
    """A tanh profile of the given width around a circle of radius R cut by y = 0 at angle alpha
    (through the inner, c = 1 phase): its c = 1/2 level set is that circle."""
    nx, ny = round(size[0] / h), round(size[1] / h)
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * h, (np.arange(ny) + 0.5) * h)
    yc = -R * math.cos(math.radians(alpha))
    r = np.hypot(X - xc, Y - yc)
    return 0.5 * (1 + np.tanh((R - r) / (width / 2)))


@pytest.mark.parametrize("alpha", [60.0, 90.0, 120.0])
@pytest.mark.parametrize("h", [1.0, 0.5])
def test_cap_angles_and_contact_positions(alpha, h):
    cps = contact_points(cap(alpha, h), h, (False, False))
    assert len(cps) == 2
    half = R * math.sin(math.radians(alpha))
    assert [c.position for c in cps] == pytest.approx([XC - half, XC + half], abs=0.05)
    for c in cps:
        assert c.angle == pytest.approx(alpha, abs=0.2)
        assert c.radius == pytest.approx(R, rel=2e-3)


@pytest.mark.parametrize("alpha", [60.0, 120.0])
def test_angle_is_measured_through_the_c1_phase(alpha):
    # the same circle with the phases swapped: the c = 1 phase is now outside the cap
    assert contact_angle(1 - cap(alpha), 1.0, (False, False)) == pytest.approx([180 - alpha] * 2, abs=0.2)


@pytest.mark.parametrize("side", ["top", "left", "right"])
def test_every_side_measures_the_same_cap(side):
    f = cap(60.0, size=(LX, LX))
    turned = {"top": f[::-1, :], "left": f.T, "right": f.T[:, ::-1]}[side]
    assert contact_angle(turned, 1.0, (False, False), side) == pytest.approx([60.0, 60.0], abs=0.2)


def test_a_cap_across_a_periodic_seam_is_joined():
    # centred on the seam x = 0 of an axis periodic along the wall
    f = np.roll(cap(120.0), -round(XC), axis=1)
    cps = contact_points(f, 1.0, (True, False))
    assert [c.angle for c in cps] == pytest.approx([120.0, 120.0], abs=0.2)
    half = R * math.sin(math.radians(120.0))
    assert sorted(c.position for c in cps) == pytest.approx(sorted([half, LX - half]), abs=0.05)


def test_a_wetting_layer_or_a_free_drop_has_no_contact_point():
    X, Y = np.meshgrid(np.arange(40) + 0.5, np.arange(40) + 0.5)
    layer = 0.5 * (1 + np.tanh((10 - Y) / 1.5))
    drop = 0.5 * (1 + np.tanh((8 - np.hypot(X - 20, Y - 20)) / 1.5))
    assert contact_angle(layer, 1.0, (False, False)) == []
    assert contact_angle(drop, 1.0, (False, False)) == []


def test_bad_requests_name_what_is_allowed():
    f = cap(90.0)
    with pytest.raises(ValueError, match="side = 'floor'.*bottom, top, left, right"):
        contact_angle(f, 1.0, (False, False), "floor")
    with pytest.raises(ValueError, match="periodic"):
        contact_angle(f, 1.0, (False, True), "bottom")
    with pytest.raises(ValueError, match="reach > exclude"):
        contact_angle(f, 1.0, (False, False), exclude=5.0, reach=4.0)
    with pytest.raises(ValueError, match="lower exclude"):
        contact_angle(f, 1.0, (False, False), exclude=60.0)
