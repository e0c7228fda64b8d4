"""Cell-centred sample grids and resampling between them.

Every method reports its fields on the same kind of grid: cell centres
((i + 1/2) s, (j + 1/2) s) of spacing s = ``output.sample_spacing``, array shape
(ny, nx), index [j, i]. Metrics only ever see such grids. The 5-point Laplacian on the
scene's own cell-centred nodes lives here too: fd's operator, and the sparse stand-in
other methods on those nodes hand Newton's Jacobian factorisation.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, sparse

from .scene import Scene


def centres(length: float, spacing: float) -> np.ndarray:
    n = round(length / spacing)
    return (np.arange(n) + 0.5) * spacing


def sample_axes(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) coordinates of the scene's sample grid."""
    Lx, Ly = scene.size
    s = scene.sample_spacing
    return centres(Lx, s), centres(Ly, s)


def node_axes(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of the cell-centred node grid of spacing ``domain.spacing``."""
    Lx, Ly = scene.size
    h = scene.spacing
    return centres(Lx, h), centres(Ly, h)


def interpolate(field: np.ndarray, spacing: float, periodic: tuple[bool, bool],
                x: np.ndarray, y: np.ndarray, order: int = 1) -> np.ndarray:
    """Values at points (x, y) of the order-``order`` spline through a cell-centred ``field``.

    Periodic axes wrap; other axes reflect about the domain edge (half-sample
    symmetric), the even extension that a no-flux condition implies.
    """
    pad = max(order + 1, 2) if order > 1 else 1
    modes = [("wrap" if p else "symmetric") for p in (periodic[1], periodic[0])]
    padded = np.pad(field, ((pad, pad), (0, 0)), mode=modes[0])
    padded = np.pad(padded, ((0, 0), (pad, pad)), mode=modes[1])
    # index coordinate of a point: x / s - 1/2, shifted by the padding
    ix = np.asarray(x, dtype=float) / spacing - 0.5 + pad
    iy = np.asarray(y, dtype=float) / spacing - 0.5 + pad
    return ndimage.map_coordinates(padded, [iy, ix], order=order, mode="nearest", prefilter=order > 1)


def resample(field: np.ndarray, scene: Scene, spacing: float) -> np.ndarray:
    """A cell-centred field of the given spacing, brought to the scene's sample grid (bilinear)."""
    if abs(spacing - scene.sample_spacing) < 1e-12 * spacing:
        return field
    xs, ys = sample_axes(scene)
    X, Y = np.meshgrid(xs, ys)
    return interpolate(field, spacing, scene.periodic, X, Y, order=1)


def _second_difference(n: int, h: float, periodic: bool) -> sparse.csr_matrix:
    """The 1D stencil (1, -2, 1) / h^2 with wrapped or mirrored ghost cells."""
    main = np.full(n, -2.0)
    if not periodic:
        main[[0, -1]] = -1.0  # ghost = boundary cell
    D = sparse.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1], format="lil")
    if periodic:
        D[0, n - 1] = D[n - 1, 0] = 1.0
    return (D / (h * h)).tocsr()


def five_point_laplacian(scene: Scene) -> sparse.csr_matrix:
    """The 5-point Laplacian on the scene's cell centres ordered row-major over (j, i), node k = j nx + i:
    a periodic axis wraps, any other side mirrors its boundary cell (the cell-centred n.grad v = 0)."""
    ny, nx = scene.shape()
    h = scene.spacing
    px, py = scene.periodic
    return (sparse.kron(sparse.identity(ny), _second_difference(nx, h, px))
            + sparse.kron(_second_difference(ny, h, py), sparse.identity(nx))).tocsr()

