"""SPH engine: the seed's periodic run, solver iterations, operator application.

- ``paper_periodic.toml`` to t = 30000 (target: under 60 s on 2 cores), its Omega
  exponent, mass drift, the check against a 4x tighter tolerance, and the speed per
  unit simulated time against the seed's explicit dt = 0.001 on the same particles
  (``common.explicit_ratio``: both time loops over the same short span, side by side).
- Assembly time, memory and time per step against particle count (64^2 to 1024^2)
  are in ``bench_cost``, side by side with the grid methods.
- The same run at the seed's disorder +-5 %, side by side with it in pairs taken back to back:
  CPU time, the ratio of the minima with the pairs' spread (target: at most 1.5), the scheme's
  Newton-GMRES iterations and the resolvent's solves and
  iterations over the run (the implicit scheme preconditions with the lattice inverse and solves
  none: docs/schemes.md).
- CG (the default) and GMRES iterations per solve against disorder (0, 0.05, 0.1, 0.25) on
  100^2 particles, for the scheme's (a, b) at small and large dt, against the targets
  (at most 3 at +-5 %, 6 at +-25 %, for dt >= 1); the lattice-preconditioned solves against the
  sparse LU (factorisation once per dt, then a solve).
- One application of the engine's Laplacian (``lap_mu``, the stencil product of ``sph.stencil``)
  against a plain scipy CSR product with the same matrix on 100^2 and 256^2 particles at +-5 %,
  Newton's Jacobian (``jacobian``: the truncated stencil in single precision, both products in one
  pass) against its composition of ``lap_c`` and ``lap_mu``, and the biharmonic as L (L v) against the
  formed L^2 on 256^2.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from bench.common import EXPLICIT_SPAN, REPEAT, explicit_ratio, paper, run_rows, timed, tolerance_check
from sphch import sph
from sphch.run import simulate
from sphch.sph import kernels, operators, particles
from sphch.sph.resolvent import KrylovResolvent, LUResolvent

G = "sph"
S_AUTO, KAPPA = 10.44, 2.0  # stabilisation of the seed's free energy, and kappa


def _cpu(f, reps: int, rounds: int = 3) -> tuple[float, float]:
    """CPU seconds per call of f, (min, median) over a few rounds: the machine is shared, wall time is
    not ours."""
    f()
    per_call = []
    for _ in range(rounds):
        t = time.process_time()
        for _ in range(reps):
            f()
        per_call.append((time.process_time() - t) / reps)
    return min(per_call), statistics.median(per_call)


def _paper_periodic() -> list[dict]:
    sc = paper("paper_periodic")
    summary, wall = timed(sc, "sph")
    rows = run_rows(G, summary, wall, "paper_periodic t=30000")
    rows.append({"group": G, "name": "paper_periodic t=30000: under the 60 s target", "value": float(wall < 60),
                 "unit": "bool", "note": f"{wall:.1f} s on this machine"})
    rows += _disorder_side_by_side(sc)
    rows += explicit_ratio(sc, "sph", EXPLICIT_SPAN)
    rows += tolerance_check(sc, "sph", summary)
    return rows


RATIO_TARGET = 1.5  # the paper run at +-5 % should take at most 1.5 times the lattice run
ITERATION_TARGETS = {0.05: 3, 0.25: 6}  # the iterations per solve (dt >= 1) aimed at, by disorder


def _run_cpu(sc) -> tuple[dict, float]:
    """A whole run (set-up, time loop, metrics) of the SPH engine and its CPU seconds."""
    c0 = time.process_time()
    summary, _ = simulate(sc, "sph", progress=False)
    return summary, time.process_time() - c0


def _disorder_side_by_side(sc) -> list[dict]:
    """The paper run at +-5 % disorder and on the lattice, in pairs taken back to back in one process
    (``REPEAT`` pairs): the CPU time ratio of the minima, and the spread of the pairs' ratios. The
    machine is shared: single ratios, one a bench, moved by more than their distance to the target."""
    dis = sc.with_overrides({"sph.disorder": 0.05})
    lattice, disordered = [], []
    for _ in range(REPEAT):
        lattice.append(_run_cpu(sc)[1])
        summary, cpu = _run_cpu(dis)
        disordered.append(cpu)
    pairs = sorted(d / l for l, d in zip(lattice, disordered))
    ratio = min(disordered) / min(lattice)
    st = summary["solver_stats"]
    per_solve = st.get("iterations", 0) / max(st.get("solves", 1), 1)
    spread = f"pairs' ratios {', '.join(f'{r:.2f}' for r in pairs)}"
    return [
        {"group": G, "name": "paper_periodic t=30000, disorder 0.05: CPU time", "value": min(disordered),
         "unit": "s CPU",
         "note": f"min of {REPEAT}, median {statistics.median(disordered):.1f}; status {summary['status']}, "
                 f"{summary['steps']} steps, {summary.get('krylov_iterations', 0)} Newton-GMRES iterations; "
                 f"resolvent {st.get('solver')}: {st.get('solves', 0)} solves, {per_solve:.2f} iterations per "
                 f"solve, at most {st.get('iterations_max', 0)}"},
        {"group": G, "name": "paper_periodic t=30000: CPU time, disorder 0.05 / lattice", "value": ratio, "unit": "x",
         "note": f"minima; lattice min {min(lattice):.1f} s CPU, median {statistics.median(lattice):.1f}; "
                 f"{spread}; target at most {RATIO_TARGET:g}"},
        {"group": G, "name": f"paper_periodic: disorder 0.05 within {RATIO_TARGET:g}x the lattice time",
         "value": float(ratio <= RATIO_TARGET), "unit": "bool",
         "note": f"ratio of minima {ratio:.2f}; {spread}"},
    ]


def _solvers() -> list[dict]:
    rows = []
    k = kernels.Kernel("quintic", 3.1)
    r = 0.4 + 0.01 * np.random.default_rng(0).standard_normal(100 * 100)
    for d in (0.0, 0.05, 0.1, 0.25):
        p = particles.lattice((100, 100), 1.0, (True, True), d, 1)
        asm = operators.assemble_particles(p, k)
        worst = {}
        for method, label in (("cg", "CG"), ("gmres", "GMRES")):
            kr = KrylovResolvent(asm.laplacian, asm.volume, k, p, method=method)
            for dt in (0.01, 1.0, 100.0):
                before = kr.stats["iterations"]
                t, med = _cpu(lambda: kr(dt * S_AUTO, dt * KAPPA, r), 3)
                its = (kr.stats["iterations"] - before) / 10
                if dt >= 1:
                    worst[label] = max(worst.get(label, 0), its)
                rows.append({"group": G, "name": f"{label} solve 100^2, disorder {d:g}, dt = {dt:g}",
                             "value": t * 1e3, "unit": "ms CPU",
                             "note": f"min, median {med * 1e3:.3g}; {its:.0f} iterations to 1e-10"})
        target = ITERATION_TARGETS.get(d)
        rows.append({"group": G, "name": f"iterations per solve 100^2, disorder {d:g}, dt >= 1: CG", "value": worst["CG"],
                     "unit": "its", "note": f"GMRES {worst['GMRES']:.0f}"
                                            + (f"; target at most {target}" if target else "")})
        if target:
            rows.append({"group": G, "name": f"CG iterations at disorder {d:g} within the target {target}",
                         "value": float(worst["CG"] <= target), "unit": "bool", "note": f"{worst['CG']:.0f} iterations"})
        if d in (0.0, 0.05):
            lu = LUResolvent(asm.laplacian, asm.volume)
            t0 = time.process_time()
            lu.factor(S_AUTO, KAPPA)
            rows.append({"group": G, "name": f"sparse LU factorisation 100^2, disorder {d:g}",
                         "value": time.process_time() - t0, "unit": "s CPU", "note": "needed again at every new dt"})
            t, med = _cpu(lambda: lu(S_AUTO, KAPPA, r), 5)
            rows.append({"group": G, "name": f"sparse LU solve 100^2, disorder {d:g}",
                         "value": t * 1e3, "unit": "ms CPU", "note": f"min, median {med * 1e3:.3g}; dt = 1"})
    return rows


def _operator_application() -> list[dict]:
    rows = []
    for n in (100, 256):
        sc = paper("paper_periodic", **{"domain.size": [n, n], "sph.disorder": 0.05})
        disc = sph.discretize(sc)
        L, B = operators.matrices(sc)
        v = np.random.default_rng(0).standard_normal(disc.n)
        (t_lap, m_lap), (t_csr, m_csr) = (_cpu(f, 50) for f in (lambda: disc.lap_mu(v), lambda: L @ v))
        D = 1.0 + np.random.default_rng(1).random(disc.n)
        near, composed = (disc.newton_jacobian(1.5, 5.0, D, KAPPA, near) for near in (True, False))
        (t_near, m_near), (t_comp, m_comp) = (_cpu(lambda: f(v), 50) for f in (near, composed))
        note = f"{n}^2 particles, {L.nnz} non-zeros in L; min of 3 rounds"
        rows += [
            {"group": G, "name": f"Newton's Jacobian {n}^2: engine jacobian (truncated stencil, float32)",
             "value": t_near * 1e3, "unit": "ms CPU",
             "note": f"a v - hM Lmu (D v - kappa Lc v); median {m_near * 1e3:.3g}"},
            {"group": G, "name": f"Newton's Jacobian {n}^2: composed of lap_c and lap_mu", "value": t_comp * 1e3,
             "unit": "ms CPU", "note": f"median {m_comp * 1e3:.3g}; ratio engine / composed "
                                       f"{t_near / t_comp:.2f} (minima)"},
            {"group": G, "name": f"Laplacian {n}^2: engine lap_mu (stencil product + mass projection)",
             "value": t_lap * 1e3, "unit": "ms CPU", "note": f"{note}, median {m_lap * 1e3:.3g}"},
            {"group": G, "name": f"Laplacian {n}^2: plain scipy CSR product L @ v", "value": t_csr * 1e3,
             "unit": "ms CPU", "note": f"median {m_csr * 1e3:.3g}; ratio engine / plain {t_lap / t_csr:.2f} (minima)"}]
    (t_nested, m_nested), (t_formed, m_formed) = (_cpu(f, 50) for f in (lambda: L @ (L @ v), lambda: B @ v))
    note = f"256^2 particles, {L.nnz} non-zeros in L, {B.nnz} in L^2; min of 3 rounds"
    return rows + [
        {"group": G, "name": "biharmonic as L (L v)", "value": t_nested * 1e3, "unit": "ms CPU",
         "note": f"{note}, median {m_nested * 1e3:.3g}"},
        {"group": G, "name": "biharmonic as formed L^2 @ v", "value": t_formed * 1e3, "unit": "ms CPU",
         "note": f"median {m_formed * 1e3:.3g}; ratio nested / formed {t_nested / t_formed:.2f} (minima)"},
    ]


def run() -> list[dict]:
    return _paper_periodic() + _solvers() + _operator_application()

