"""Benchmarks behind `make bench`: speed measured as ratios, side by side, in one run.

Each module ``bench/bench_<name>.py`` defines ``run() -> list[dict]``; a row has
``group``, ``name``, ``value``, ``unit`` and ``note``. ``python -m bench`` runs them
all, prints the rows and writes ``reports/bench.json`` and ``reports/bench.html``.
Timings are never asserted: machines are shared and noisy.
"""
