"""Reference grid solvers: spectral (pyfftw), finite differences (py-pde), finite elements (scikit-fem)."""
