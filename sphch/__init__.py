"""sphch: a verification and benchmark harness for the Cahn-Hilliard equation.

The SPH method of the seed paper (Math. Probl. Eng. 2014, 694894) against finite
differences, spectral and finite-element reference solvers; see DESIGN.md.
"""

__version__ = "0.1.0"
