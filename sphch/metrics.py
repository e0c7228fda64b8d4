"""What is measured on a run (docs/metrics.md), on fields sampled to a cell-centred grid.

- ``omega_canny``: the seed's interface size, Canny edge pixels (scikit-image) times
  the grid spacing;
- ``omega_contour``: total length of the c = 1/2 level set by marching squares;
- ``epsilon``: (Omega_a - Omega_b)^2 / Omega_b^2, the seed's eq. (27);
- ``relative_l2``: the L2 distance of two fields on one grid, relative to the reference's
  deviation from its mean;
- ``power_law``: exponent of Omega ~ t^p over a window, with a 95 % interval
  (theory: p = -1/3, Lifshitz-Slyozov, seed eq. 26);
- ``structure_length``: the length scale 2 pi / k_1 of the circularly averaged structure
  factor S(k), k_1 its first moment (theory: ~ t^(1/3)).
Periodic axes are handled by wrapping the field before edge detection or
contouring, so an interface crossing the seam is measured once, whole.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats
from skimage import feature, measure

CANNY_SIGMA = 1.0
CANNY_LOW, CANNY_HIGH = 0.1, 0.2  # scikit-image's defaults, in units of c per pixel, made explicit
PAD = 8  # cells of wrap / mirror padding; > 4 sigma of the Canny smoothing


def _padded(field: np.ndarray, periodic: tuple[bool, bool], pad: int) -> np.ndarray:
    out = np.pad(field, ((pad, pad), (0, 0)), mode="wrap" if periodic[1] else "symmetric")
    return np.pad(out, ((0, 0), (pad, pad)), mode="wrap" if periodic[0] else "symmetric")


def omega_canny(field: np.ndarray, spacing: float, periodic: tuple[bool, bool]) -> float:
    """Edge pixels of the Canny detector times the spacing (seed §3.1)."""
    edges = feature.canny(_padded(field, periodic, PAD), sigma=CANNY_SIGMA,
                          low_threshold=CANNY_LOW, high_threshold=CANNY_HIGH)
    return float(edges[PAD:-PAD, PAD:-PAD].sum()) * spacing


def contours(field: np.ndarray, spacing: float, periodic: tuple[bool, bool], level: float = 0.5):
    """The level set as a list of (m, 2) arrays of physical (x, y) points.

    A periodic axis gets its first row / column appended after the last, so the cells
    across the seam are contoured exactly once; a segment may therefore end on the seam.
    """
    f = field
    if periodic[1]:
        f = np.concatenate([f, f[:1]], axis=0)
    if periodic[0]:
        f = np.concatenate([f, f[:, :1]], axis=1)
    lines = measure.find_contours(f, level)
    return [np.column_stack([(p[:, 1] + 0.5) * spacing, (p[:, 0] + 0.5) * spacing]) for p in lines]


def omega_contour(field: np.ndarray, spacing: float, periodic: tuple[bool, bool], level: float = 0.5) -> float:
    """Total length of the c = level contour (non-periodic axes: inside the hull of the nodes)."""
    return float(sum(np.sum(np.hypot(*np.diff(p, axis=0).T)) for p in contours(field, spacing, periodic, level)))


def epsilon(omega: np.ndarray, omega_ref: np.ndarray) -> np.ndarray:
    """Seed eq. (27): (Omega - Omega_ref)^2 / Omega_ref^2; NaN where Omega_ref = 0 (undefined)."""
    omega = np.asarray(omega, dtype=float)
    ref = np.asarray(omega_ref, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ref > 0, (omega - ref) ** 2 / np.where(ref > 0, ref, 1.0) ** 2, np.nan)


def relative_l2(field: np.ndarray, field_ref: np.ndarray) -> float:
    """||c - c_ref||_2 / ||c_ref - mean c_ref||_2 on one grid; NaN for a uniform reference.

    Relative to the reference's deviation from its mean: the mean is conserved and large, and
    would make any two fields look close."""
    field, ref = np.asarray(field, dtype=float), np.asarray(field_ref, dtype=float)
    scale = float(np.linalg.norm(ref - ref.mean()))
    return float(np.linalg.norm(field - ref)) / scale if scale > 0 else math.nan


def power_law(times, values, window: tuple[float, float], confidence: float = 0.95) -> dict:
    """Least-squares slope of log Omega against log t for t in the window, with its interval.

    Points with Omega <= 0 (no interface resolved yet) are left out. Fewer than three
    points give no interval (reported as NaN) rather than a false one.
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    keep = (t >= window[0] * (1 - 1e-12)) & (t <= window[1] * (1 + 1e-12)) & (v > 0) & (t > 0)
    n = int(keep.sum())
    out = {"window": [float(window[0]), float(window[1])], "n_points": n, "confidence": confidence,
           "exponent": math.nan, "ci_low": math.nan, "ci_high": math.nan, "stderr": math.nan}
    if n < 2:
        return out
    fit = stats.linregress(np.log(t[keep]), np.log(v[keep]))
    out["exponent"] = float(fit.slope)
    if n >= 3:
        half = stats.t.ppf(0.5 + confidence / 2, n - 2) * fit.stderr
        out.update(stderr=float(fit.stderr), ci_low=float(fit.slope - half), ci_high=float(fit.slope + half))
    return out


def structure_length(field: np.ndarray, spacing: float, periodic: tuple[bool, bool]) -> float:
    """l = 2 pi / k_1 with k_1 = sum_k k S(k) / sum_k S(k), S(k) = |c^(k)|^2 averaged over the shell of
    wavenumbers |k| in [k - dk/2, k + dk/2), dk = 2 pi / L (the longest side), k > 0, up to the
    shortest side's Nyquist wavenumber (shells beyond it are incomplete).

    The mean is left out (k = 0). A non-periodic axis is reflected evenly before the transform, which
    continues the field with no jump (the no-flux condition's own extension), so the box edge adds no
    spurious short waves; its length then counts twice. NaN for a uniform field (no k_1)."""
    f = np.asarray(field, dtype=float)
    for axis, p in ((0, periodic[1]), (1, periodic[0])):
        if not p:
            f = np.concatenate([f, np.flip(f, axis=axis)], axis=axis)
    ny, nx = f.shape
    power = np.abs(np.fft.rfft2(f - f.mean())) ** 2
    ky = 2 * np.pi * np.fft.fftfreq(ny, d=spacing)
    kx = 2 * np.pi * np.fft.rfftfreq(nx, d=spacing)
    k = np.hypot(*np.meshgrid(kx, ky))
    dk = 2 * np.pi / (max(nx, ny) * spacing)
    shell = np.rint(k / dk).astype(int)
    top = (min(nx, ny) // 2) * max(nx, ny) // min(nx, ny)  # the shorter side's Nyquist shell
    keep = (shell >= 1) & (shell <= top)
    # an rfft stores half the plane: the kx = 0 column (and the Nyquist one for even nx) once, the
    # others for +kx and -kx; the weights count every mode of the full plane once
    weight = np.full(power.shape, 2.0)
    weight[:, 0] = 1.0
    if nx % 2 == 0:
        weight[:, -1] = 1.0
    count = np.bincount(shell[keep], weights=weight[keep], minlength=top + 1)
    total = np.bincount(shell[keep], weights=(weight * power)[keep], minlength=top + 1)
    ks = np.arange(top + 1) * dk
    S = np.divide(total, count, out=np.zeros_like(total), where=count > 0)
    if not S.sum() > 0:
        return math.nan
    return float(2 * np.pi * S.sum() / (ks * S).sum())


def interface_shape(field: np.ndarray, spacing: float, periodic: tuple[bool, bool]) -> str:
    """'layers', 'disc', 'uniform' or 'other': the equilibrium shapes of seed eqs. (29)-(30).

    Layers: every c = 1/2 contour runs from one side of the domain to the opposite one.
    Disc: exactly one contour, spanning no pair of opposite sides: closed, or an arc
    against a side or in a corner (with free surfaces the interface meets the boundary
    at 90 degrees, so a drop that reaches a side is a half or quarter disc).
    Uniform: no contour.
    """
    lines = contours(field, spacing, periodic)
    if not lines:
        return "uniform"
    ny, nx = field.shape
    lo, hi_x, hi_y = 0.5 * spacing + 1e-6, (nx - 0.5) * spacing - 1e-6, (ny - 0.5) * spacing - 1e-6

    def spans(p):
        x, y = p[:, 0], p[:, 1]
        return (x.min() <= lo and x.max() >= hi_x) or (y.min() <= lo and y.max() >= hi_y)

    if all(spans(p) for p in lines):
        return "layers"
    if len(lines) == 1:
        return "disc"
    return "other"


def first_crossing(t, y, level: float) -> float:
    """The first time y(t) reaches ``level``, linear between samples; NaN if it never does.

    With y = max c - min c and level 0.5 this is the measured separation time of a quench."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    above = np.flatnonzero(y >= level)
    if not above.size:
        return math.nan
    i = int(above[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))
