"""Pure NumPy and Numba functions on SI arrays: the law, the models, the integrator.

The core imports nothing of tetherdeploy above it. Numba's disk cache is pointed at
tetherdeploy's per-user, per-version directory before any core module imports Numba: by
the import hook that ``import tetherdeploy`` installs (:mod:`tetherdeploy.compile_cache`),
which runs just before this package is first imported.
"""
