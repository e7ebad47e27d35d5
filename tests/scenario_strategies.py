"""Hypothesis strategy of valid scenarios, shared by the property tests.

The turns are drawn relative to the mean spin, ``n = n_rel (w0 + wF) T / (4 pi)``, so
most draws are not singular; the tests skip (or expect) the singular ones.
"""

import numpy as np
from hypothesis import strategies as st

from tetherdeploy import Scenario

BASE = Scenario.default()

scenarios = st.builds(
    lambda L0, w0, ratio, n_rel, T, m, EF, mu: BASE.with_overrides({
        "deployment.initial_length": L0,
        "deployment.initial_spin_rate": w0,
        "deployment.final_spin_rate": w0 * ratio,
        "deployment.turns": n_rel * (w0 + w0 * ratio) / 2 * T / (2 * np.pi),
        "deployment.duration": T,
        "tether.end_mass": m,
        "tether.axial_stiffness": EF,
        "orbit.mu": mu,
    }),
    L0=st.floats(0.5, 50.0),
    w0=st.floats(0.5, 30.0),
    ratio=st.floats(0.02, 0.9),
    n_rel=st.floats(0.3, 1.5),
    T=st.floats(10.0, 300.0),
    m=st.floats(0.5, 500.0),
    EF=st.floats(1e3, 1e8),
    mu=st.sampled_from([0.0, 3.986004418e14, 4.9e12]),
)
