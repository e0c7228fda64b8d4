"""Spectral method on the seed's periodic scene: wall time, explicit-Euler ratio, dt convergence."""

from .common import explicit_ratio, paper, run_rows, timed, tolerance_check


def run() -> list[dict]:
    sc = paper("paper_periodic")
    summary, wall = timed(sc, "spectral")
    rows = run_rows("spectral", summary, wall, "paper_periodic to t=30000")
    rows += explicit_ratio(sc, "spectral", 5.0, summary)
    rows += tolerance_check(sc, "spectral", summary)
    return rows
