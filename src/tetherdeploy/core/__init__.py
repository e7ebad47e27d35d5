"""Pure NumPy and Numba functions on SI arrays: the law, the models, the integrator.

Importing this package first points Numba's disk cache at tetherdeploy's per-user,
per-version cache directory (:mod:`tetherdeploy.core.compile_cache`), before any of its
modules imports Numba.
"""

from tetherdeploy.core.compile_cache import configure as _configure_cache

_configure_cache()
