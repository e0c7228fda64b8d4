"""Neighbour pairs, found once per run with scipy's cKDTree (particles do not move; docs/methods.md, sph).

The tree holds the particles and their mirror images (``boundaries``); periodic axes
use cKDTree's ``boxsize`` (a zero box length leaves an axis open, which is where the
mirrors live). A pair is reported as (i, j, r): particle i, the particle j that the
neighbour is or mirrors, and their distance (minimum image on periodic axes); on request also
the displacement d from i to the neighbour (consistent operators need the direction, ``gmls``;
Brookshaw's does not, and d would double the pairs' memory).
Pairs of two particles appear in both orders; a pair with a mirror image appears
once, from the particle's side, and its partner (j, mirror of i) is found on its own.
A particle's own mirror images are kept: they count in the kernel sums of the
density, while in a Laplacian they multiply c_i - c_i = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .boundaries import mirror_images
from .particles import Particles


@dataclass(frozen=True)
class Pairs:
    i: np.ndarray  # row particle
    j: np.ndarray  # column particle (the owner of a mirror image)
    r: np.ndarray  # distance, > 0
    n: int         # rows: particles (targets, for ``cross``)
    d: np.ndarray | None = None  # (pairs, 2) displacement x_neighbour - x_i (``find`` on request)

    def __len__(self) -> int:
        return len(self.i)


def _box(particles: Particles):
    if not any(particles.periodic):
        return None
    return [L if p else 0.0 for L, p in zip(particles.size, particles.periodic)]


def _extended(particles: Particles, radius: float):
    img, owner = mirror_images(particles, radius)
    ext = np.concatenate([particles.x, img])
    own = np.concatenate([np.arange(particles.n), owner])
    return ext, own


def _minimum_image(d: np.ndarray, particles: Particles) -> np.ndarray:
    for axis, (L, p) in enumerate(zip(particles.size, particles.periodic)):
        if p:
            d[:, axis] -= L * np.round(d[:, axis] / L)
    return d


def find(particles: Particles, radius: float, displacements: bool = False) -> Pairs:
    """Every pair closer than ``radius``, mirror images folded onto their owners (with their
    displacements if asked)."""
    n = particles.n
    ext, own = _extended(particles, radius)
    tree = cKDTree(ext, boxsize=_box(particles))
    pq = tree.query_pairs(radius, output_type="ndarray")
    pq = pq[pq[:, 0] < n]           # p < q: pairs of two mirrors have p >= n
    p, q = pq[:, 0], pq[:, 1]
    del pq
    d = _minimum_image(ext[q] - ext[p], particles)
    r = np.hypot(*d.T)
    both = q < n
    i = np.concatenate([p, q[both]])
    j = np.concatenate([own[q], p[both]])
    r = np.concatenate([r, r[both]])
    d = np.concatenate([d, -d[both]]) if displacements else None
    dtype = np.int32 if n < 2**31 else np.int64
    return Pairs(i.astype(dtype), j.astype(dtype), r, n, d)


def cross(particles: Particles, targets: np.ndarray, radius: float) -> Pairs:
    """Pairs (target t, particle j, r) closer than ``radius``, mirror images folded; n = targets."""
    ext, own = _extended(particles, radius)
    box = _box(particles)
    tree = cKDTree(ext, boxsize=box)
    tt = cKDTree(targets, boxsize=box)
    m = tt.sparse_distance_matrix(tree, radius, output_type="ndarray")
    return Pairs(m["i"].astype(np.int32), own[m["j"]].astype(np.int32), m["v"], len(targets))
