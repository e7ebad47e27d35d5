"""Print the table of docs/orbits.md: the slow deployment of issue 17 flown in REBOUND
at several eccentricities, with the law written for the orbit and with the circular law.

Run by hand: ``python tests/orbit_table.py`` (about a minute). Nothing imports it.
"""

from __future__ import annotations

import numpy as np
from test_orbit_rebound import SLOW, fly

from tetherdeploy.core.orbit_law import orbit_law


def main() -> None:
    print("| e | nu0 (rad) | designed: length error (m) | designed: angle (rad) "
          "| circular law: length error (m) | circular law: angle (rad) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for e in (0.0, 0.001, 0.005, 0.01, 0.02, 0.05):  # e = 0.1: perigee inside the Earth
        for nu0 in (0.0, 2.0):
            law = orbit_law(eccentricity=e, true_anomaly=nu0, **SLOW)
            L_F = float(law.evaluate(np.array([law.duration]))["length"][0])
            L1, a1, _ = fly(law, e, nu0)
            L2, a2, _ = fly(orbit_law(eccentricity=0.0, true_anomaly=nu0, **SLOW), e, nu0)
            print(f"| {e:g} | {nu0:g} | {L1 - L_F:.1e} | {a1:.1e} | {L2 - L_F:+.2e} "
                  f"| {a2:+.2e} |", flush=True)


if __name__ == "__main__":
    main()
