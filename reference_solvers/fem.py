"""Mixed (c, mu) finite elements on scikit-fem; docs/methods.md, fem.

Weak form, with test functions v in the P1 (triangles) or Q1 (quadrilaterals)
space on a structured mesh of spacing h, vertices at (i h, j h)::

    (dc/dt, v) = -M (grad mu, grad v)
    (mu, v)    = (f0'(c), v) + kappa (grad c, grad v) + int_wall f_w'(c) v ds

Both boundary conditions of a ``free`` side (n.grad c = n.grad mu = 0) and the
no-flux half of a ``wall`` side are natural, so nothing is imposed; the wetting
condition kappa n.grad c = -f_w'(c) is the facet integral. Periodic axes use
scikit-fem's periodic meshes (``MeshTri1DG``/``MeshQuad1DG``), whose vertices on
x = L are the ones on x = 0.

With the mass matrix Mm (lumped: diag W, W the row sums of the consistent mass;
or consistent) and the stiffness K, the nodal system is the contract of
``sphch.discretization`` with

    Lmu = Lc = -Mm^-1 K,   W = row sums of the consistent mass,
    Gamma_i = int_wall phi_i ds  (the lumped facet mass; the shared code adds
              g_i = Gamma_i f_w'(c_i) / W_i, the lumped facet integral),

so that mass W.c is conserved exactly for either mass matrix (1^T K = 0) and the
gradient energy is 1/2 c^T K c. The nonlinearity f0'(c) is taken at the nodes (its
interpolant, multiplied by Mm), as the shared schemes evaluate it. The resolvent
(I - a L + b L^2) x = r, multiplied through by Mm, is the symmetric positive
definite system (Mm + a K + b K Mm^-1 K) x = Mm r, solved

by the Fourier/cosine transforms of the vertex lattice (``_lattice_resolvent``):
exactly for Q1 and for P1 without corners (lumped) or sides (consistent), as the
preconditioner of conjugate gradients otherwise. No factorisation is needed at any dt: the schemes' steps
repeat too rarely for reuse (the paper's run at 50^2 to t = 1000 asked for 703
different (a, b) in 2244 solves), and a sparse LU per step costs 5-10 times a step.

Fields reach the sample grid as the P1/Q1 interpolant evaluated at the sample
cell centres, by its closed form on the structured mesh (a sparse matrix built
once). scikit-fem's ``probes`` is not used: its periodic meshes have no point
location, and its element finder tests every point against the union of all
points' candidate elements, which needs 128 GiB for a 256^2 mesh sampled at its
own spacing (the tests check the closed form against ``probes``). The wall facets
are taken from the unfolded (non-periodic) tensor mesh, whose vertices are mapped
onto the periodic ones: the periodic meshes have no facet basis.

Lumped mass is the default because it is the one that keeps c inside (0, 1) where
the field jumps: on the seed's droplet box (0.99 in 0.01, ``paper_droplet.toml`` at
L0) both lumped P1 and Q1 run, with c in [0.0016, 0.9994], while consistent P1 and
Q1 push c to 1 within t = 3e-4 and end as diverged (with either semi-implicit
scheme; at L0/2 within t = 2e-5). On smooth fields both run, the consistent one
with more steps (``bench/bench_fem.py`` measures both).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, cg, splu
from skfem import (Basis, BilinearForm, ElementQuad1, ElementTriP1, FacetBasis, LinearForm, MeshQuad1,
                   MeshQuad1DG, MeshTri1, MeshTri1DG)
from skfem.helpers import dot, grad

from sphch.discretization import Discretization, Method, squared, with_mass
from sphch.grid import sample_axes
from sphch.scene import Scene
from sphch.transforms import CellTransform, InverseSymbol

# element -> (mesh, periodic mesh, element, sup over the periodic lattice of the symbol
# of Mm^-1 K times h^2, for (lumped, consistent)). P1 lumped is the 5-point Laplacian
# (8); Q1 is the tensor product K1 (x) M1 + M1 (x) K1 (lumped 4, consistent 2 x 12);
# P1 consistent: (4 - 2 cx - 2 cy) / (1/2 + (cx + cy + cos(tx + ty))/6), largest on
# the diagonal at cos t = 1 - sqrt 3, where it is 12 + 8 sqrt 3.
ELEMENTS = {
    "P1": (MeshTri1, MeshTri1DG, ElementTriP1, {False: 8.0, True: 12 + 8 * math.sqrt(3)}),
    "Q1": (MeshQuad1, MeshQuad1DG, ElementQuad1, {False: 4.0, True: 24.0}),
}
SMALL_COPY = 8   # cells per axis of the copy whose spectrum bounds the boundary modes
# scikit-fem's own tensor meshes are Fortran-ordered; it says so on every mesh of over 1000 vertices
logging.getLogger("skfem.mesh.mesh").addFilter(lambda record: "C_CONTIGUOUS" not in record.getMessage())
CG_RTOL = 1e-12  # well below the 1e-10 relative energy rise the schemes reject a step for
CG_MAXITER = 50


@BilinearForm
def mass(u, v, _):
    """(u, v)."""
    return u * v


@BilinearForm
def stiffness(u, v, _):
    """(grad u, grad v)."""
    return dot(grad(u), grad(v))


@LinearForm
def facet_measure(v, _):
    """int_wall v ds: row sums of the facet mass, Gamma_i."""
    return v


@dataclass(frozen=True)
class Layout:
    """What fixes the mesh: element, spacing, cells per axis, periodic axes, wall sides."""

    element: str
    h: float
    nx: int
    ny: int
    periodic: tuple[bool, bool]
    walls: tuple[str, ...]

    @classmethod
    def from_scene(cls, scene: Scene) -> "Layout":
        ny, nx = scene.shape()
        walls = tuple(side for side, kind in scene.boundary.items() if kind == "wall")
        return cls(scene["fem"]["element"], scene.spacing, nx, ny, scene.periodic, walls)


@dataclass(frozen=True)
class Assembly:
    """The assembled mesh: vertex table, consistent mass, stiffness, W and Gamma."""

    layout: Layout
    nodes: np.ndarray        # (ny + 1, nx + 1): the node at lattice vertex (i, j), periodic images included
    lattice: np.ndarray      # (n, 2) integer (i, j) of each node, in [0, nx) x [0, ny) on periodic axes
    mass: sp.csr_matrix      # consistent
    stiffness: sp.csr_matrix
    weights: np.ndarray      # W, row sums of the consistent mass
    wall_measure: np.ndarray  # Gamma


def assemble(layout: Layout) -> Assembly:
    """Mesh, basis and the forms, assembled once."""
    Mesh, PeriodicMesh, Element, _ = ELEMENTS[layout.element]
    h, nx, ny = layout.h, layout.nx, layout.ny
    x, y = np.arange(nx + 1) * h, np.arange(ny + 1) * h
    plain = Mesh.init_tensor(x, y)
    axes = [a for a in (0, 1) if layout.periodic[a]]
    mesh = PeriodicMesh.init_tensor(x, y, periodic=axes) if axes else plain
    basis = Basis(mesh, Element())
    size = np.array([nx, ny])[:, None]
    wrap = np.array(layout.periodic)[:, None]

    def lattice_of(points):
        ij = np.rint(points / h).astype(np.int64)
        return np.where(wrap, ij % size, ij)

    lattice = lattice_of(basis.doflocs)
    nodes = np.empty((ny + 1, nx + 1), dtype=np.int64)
    nodes[lattice[1], lattice[0]] = np.arange(basis.N)
    J, I = np.mgrid[0:ny + 1, 0:nx + 1]
    wi, wj = lattice_of(np.array([I.ravel(), J.ravel()]) * h)
    nodes = nodes[wj, wi].reshape(ny + 1, nx + 1)

    Mc = mass.assemble(basis).tocsr()
    K = stiffness.assemble(basis).tocsr()
    gamma = np.zeros(basis.N)
    if layout.walls:
        edge = {"left": (0, 0.0), "right": (0, nx * h), "bottom": (1, 0.0), "top": (1, ny * h)}
        facets = np.concatenate([plain.facets_satisfying(lambda p, a=a, v=v: np.abs(p[a] - v) < 1e-9 * h)
                                 for a, v in (edge[s] for s in layout.walls)])
        on_plain = facet_measure.assemble(FacetBasis(plain, Element(), facets=facets))
        pi, pj = np.rint(plain.p / h).astype(np.int64)
        gamma = np.bincount(nodes[pj, pi], weights=on_plain, minlength=basis.N)
    return Assembly(layout, nodes, lattice.T, Mc, K, np.asarray(Mc.sum(axis=1)).ravel(), gamma)


def interpolation(a: Assembly, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
    """P with (P c)_k = the P1/Q1 interpolant of nodal c at (x_k, y_k), points in the domain.

    In the cell [i, i+1] x [j, j+1] with local coordinates (xi, eta) in [0, 1]^2, Q1 is
    bilinear; P1 is linear on the two triangles of ``MeshTri1.init_tensor``, split by
    the diagonal from (i, j) to (i+1, j+1).
    """
    lay = a.layout
    u, v = np.asarray(x, dtype=float).ravel() / lay.h, np.asarray(y, dtype=float).ravel() / lay.h
    i = np.clip(np.floor(u).astype(np.int64), 0, lay.nx - 1)
    j = np.clip(np.floor(v).astype(np.int64), 0, lay.ny - 1)
    xi, eta = u - i, v - j
    if lay.element == "Q1":
        w = [(1 - xi) * (1 - eta), xi * (1 - eta), (1 - xi) * eta, xi * eta]
    else:
        w = [1 - np.maximum(xi, eta), np.maximum(xi - eta, 0), np.maximum(eta - xi, 0), np.minimum(xi, eta)]
    cols = [a.nodes[j, i], a.nodes[j, i + 1], a.nodes[j + 1, i], a.nodes[j + 1, i + 1]]
    rows = np.tile(np.arange(u.size), 4)
    return sp.csr_matrix((np.concatenate(w), (rows, np.concatenate(cols))), shape=(u.size, a.weights.size))


def _lap_bound(layout: Layout, consistent: bool) -> float:
    """Spectral radius of Mm^-1 K (an upper bound of it).

    Interior modes are bounded by the sup of the lattice symbol; modes bound to
    free or wall sides and corners lie above it (P1 lumped: 8.30/h^2 against 8/h^2),
    and are found exactly, by a dense generalised eigensolve, on a copy of the same
    boundaries with at most SMALL_COPY cells per axis (they are local, and their
    eigenvalue falls slightly as the domain grows).
    """
    symbol = ELEMENTS[layout.element][3][consistent] / layout.h**2
    if all(layout.periodic):
        return symbol
    small = Layout(layout.element, layout.h, min(layout.nx, SMALL_COPY), min(layout.ny, SMALL_COPY),
                   layout.periodic, layout.walls)
    a = assemble(small)
    M = a.mass.toarray() if consistent else np.diag(a.weights)
    top = scipy.linalg.eigh(a.stiffness.toarray(), M, eigvals_only=True,
                            subset_by_index=[a.weights.size - 1] * 2)[0]
    return max(symbol, float(top))


def supports(scene: Scene) -> str | None:
    """Every boundary: periodic, free and wall, per axis and side."""
    return None


def lap_bound(scene: Scene) -> float:
    return _lap_bound(Layout.from_scene(scene), scene["fem"]["mass"] == "consistent")


def _sampler(a: Assembly, scene: Scene):
    """c -> the interpolant at the sample cell centres, shape (ny, nx)."""
    X, Y = np.meshgrid(*sample_axes(scene))
    P = interpolation(a, X, Y)
    return lambda c: (P @ c).reshape(X.shape)


def _lattice_resolvent(a: Assembly, consistent: bool, stats: dict):
    """solve(a, b, r) = x of (I - a L + b L^2) x = r for L = -Mm^-1 K, and L itself.

    Multiplied through by Mm the system is A x = Mm r, A = Mm + a K + b K Mm^-1 K,
    symmetric positive definite. On the structured mesh K and Mm have one stencil
    at every node, and at a free or wall side their rows are the even reflection of
    it about the boundary node with half (corner: quarter) weight; so with the
    trapezoidal lattice weights W_lat, W_lat^-1 K and W_lat^-1 Mm are diagonalised by
    the Fourier modes on periodic axes and the DCT-I on the others
    (``CellTransform(vertices=True)``). Their symbols are the transforms of one
    column each, at a corner node (where every mode is 1), so nothing is derived by
    hand: kappa^ and mu^, and A is diagonal with mu^ + a kappa^ + b kappa^2 / mu^ for
    any (a, b) at no set-up cost.

    That holds exactly for Q1 (tensor products of 1D elements), for lumped P1 with
    a periodic axis and for consistent P1 periodic on both; there one division is
    the answer. Otherwise the triangles' diagonals break the reflection: at the
    corners for the lumped mass (h^2/6 and h^2/3, not h^2/4) and along every open
    side for the consistent mass, so there the lattice inverse (lumped) is the
    preconditioner of conjugate gradients on the assembled A: a few iterations, no
    factorisation at any dt. The mass W.x = W.r of the exact solution (1^T K = 0)
    is restored after CG, whose preconditioner conserves the lattice mass instead.
    """
    layout = a.layout
    px, py = layout.periodic
    nodes = a.nodes[:a.nodes.shape[0] - py, :a.nodes.shape[1] - px]  # each node once, at its lattice place
    tr = CellTransform(nodes.shape, layout.periodic, vertices=True)
    W, K = a.weights, a.stiffness
    W_lat = np.empty_like(W)
    W_lat[nodes.ravel()] = tr.weights * W.sum()
    # P1 breaks the reflection only at corners (lumped) or along every open side (consistent)
    exact = layout.element == "Q1" or (px and py) or (not consistent and (px or py))

    def symbol(A):
        e = np.zeros(W.size)
        e[nodes[0, 0]] = 1.0
        return np.real(tr.forward((A @ e / W_lat)[nodes])).copy()

    kappa = symbol(K)
    mu = symbol(a.mass) if consistent and exact else np.ones_like(kappa)

    def apply(v, factor):
        out = np.empty_like(v)
        out[nodes] = tr.apply(v[nodes], factor).reshape(nodes.shape)
        return out

    stats["resolvent"] = "fft" if exact else "fft-preconditioned cg"
    if exact:
        lam = kappa / mu
        inverse = InverseSymbol(lam)

        def solve(alpha, beta, r):
            stats["solves"] += 1
            return apply(r, inverse(alpha, beta))

        def solve_lap(alpha, beta, r):
            stats["solves"] += 1
            return apply(r, inverse.of_laplacian(alpha, beta))

        minus_lam = -lam
        return solve, lambda v: apply(v, minus_lam), None, solve_lap

    if consistent:
        inv_mass, mass_times = splu(a.mass.tocsc()).solve, a.mass.__matmul__
    else:
        inv_mass, mass_times = (lambda v: v / W), (lambda v: W * v)
    n = W.size

    def count(_):
        stats["cg_iterations"] += 1

    def lattice_inverse(alpha, beta, z):
        """The lattice A's inverse on z (a right-hand side already multiplied by Mm): CG's preconditioner."""
        return apply(z / W_lat, 1.0 / (mu + alpha * kappa + beta * kappa * kappa / mu))

    def precondition(alpha, beta, r):
        """The Discretization's approximate resolvent: the lattice inverse of A on Mm r."""
        return lattice_inverse(alpha, beta, mass_times(r))

    def solve(alpha, beta, r):
        stats["solves"] += 1
        A = LinearOperator((n, n), matvec=lambda v: mass_times(v) + alpha * (K @ v) + beta * (K @ inv_mass(K @ v)),
                           dtype=float)
        rhs = mass_times(r)
        P = LinearOperator((n, n), matvec=lambda z: lattice_inverse(alpha, beta, z), dtype=float)
        x, info = cg(A, rhs, x0=P @ rhs, rtol=CG_RTOL, atol=0.0, maxiter=CG_MAXITER, M=P, callback=count)
        if info != 0:
            raise RuntimeError(f"fem: conjugate gradients did not reach rtol {CG_RTOL:g} in {CG_MAXITER} "
                               f"iterations at (a, b) = ({alpha:g}, {beta:g})")
        return with_mass(x, W, float(W @ r))

    return solve, lambda v: -inv_mass(K @ v), precondition, None


def _lumped_laplacian(a: Assembly) -> sp.csr_array:
    """L = -W^-1 K with the lumped mass: the operator itself for the lumped mass, its sparse
    approximation for the consistent one (whose inverse mass is dense)."""
    return (-sp.diags_array(1.0 / a.weights) @ a.stiffness).tocsr()


def discretize(scene: Scene) -> Discretization:
    layout = Layout.from_scene(scene)
    consistent = scene["fem"]["mass"] == "consistent"
    a = assemble(layout)
    stats = {"solves": 0, "cg_iterations": 0, "element": layout.element,
             "mass": scene["fem"]["mass"]}
    solve, lap, precondition, solve_lap = _lattice_resolvent(a, consistent, stats)
    K = a.stiffness
    return Discretization(
        method="fem",
        points=a.lattice * layout.h,
        weights=a.weights,
        wall_measure=a.wall_measure,
        lap_mu=lap,
        lap_c=lap,
        solve=solve,
        gradient_energy=lambda c: 0.5 * float(c @ (K @ c)),
        sample=_sampler(a, scene),
        lap_bound=_lap_bound(layout, consistent),
        stats=stats,
        precondition=precondition,
        solve_lap=solve_lap,
        matrices=squared(lambda: _lumped_laplacian(a)),
        matrices_exact=not consistent,
    )


METHOD = Method(
    name="fem",
    supports=supports,
    lap_bound=lap_bound,
    discretize=discretize,
    description="mixed (c, mu) P1/Q1 finite elements on scikit-fem, lumped or consistent mass",
)
