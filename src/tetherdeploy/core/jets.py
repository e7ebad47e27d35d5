"""Derivatives from a jet (normalised Taylor coefficients).

A *jet* of order K holds ``f[k] = f^(k)(t) / k!``, ``k = 0..K``, along its leading
axis, as :func:`tetherdeploy.core.pitch_program.pitch_jet` returns for the pitch
polynomial. The jet arithmetic of the law itself is written out in the compiled
:mod:`tetherdeploy.core.deployment_law` (its NumPy form, the tests' reference, is in
``tests/reference_law.py``).
"""

from __future__ import annotations

import math

import numpy as np


def derivatives(f: np.ndarray) -> np.ndarray:
    """Return ``f, f', f'', ...`` (unnormalised) from a jet."""
    k = np.array([math.factorial(i) for i in range(len(f))], dtype=float)
    return f * k.reshape((-1,) + (1,) * (f.ndim - 1))
