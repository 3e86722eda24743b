"""Why the reference SCM is 0.30 m long: the harmonic content of the total heave force.

The paper (§5.1, Fig. 11) finds the levitation excitation dominated by the SECOND harmonic
2 v / p. SCMs 1-2 (and 3-4) are 1.5 p apart, so their first harmonics tend to cancel, but the
wake current each leading SCM leaves in the coils shifts the trailing SCM's phase; how much of
the first harmonic survives depends on the SCM length. For each length this prints the first two
harmonic amplitudes of the total vertical force (one side) at v = 14 m/s, 310 kAt, z = 38 mm,
with the lateral gap rescaled so the mean force stays that of the reference vehicle.

    python analyses/scm_length_harmonics.py
"""

import json
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from maglev_drake.config import load_config
from maglev_drake.em.force_tables import steady_forces

V, MMF, Z = 14.0, 310.0, 0.038


def harmonics(cfg):
    fz = steady_forces(cfg, V, [Z])["fz"][0] * (MMF * 1e3) ** 2
    c = np.abs(np.fft.rfft(fz.sum(0))) / fz.shape[-1] * 2
    return float(fz.sum(0).mean()), float(c[1]), float(c[2])


def main():
    ref = load_config()
    target = harmonics(ref)[0]
    rows = []
    for length in (0.26, 0.28, 0.30, 0.32, 0.36, 0.40, 0.45, 0.50):
        def mean_err(gap, length=length):
            return harmonics(ref.replace(scm={"length": length},
                                         ground={"lateral_gap": gap}))[0] - target
        gap = brentq(mean_err, 0.04, 0.2, xtol=1e-5)
        mean, a1, a2 = harmonics(ref.replace(scm={"length": length}, ground={"lateral_gap": gap}))
        rows.append({"scm_length_m": length, "lateral_gap_m": round(gap, 4),
                     "mean_N": round(mean), "A1_N": round(a1), "A2_N": round(a2),
                     "A2_over_A1": round(a2 / a1, 2)})
        print(rows[-1], flush=True)
    out = Path(__file__).parent / "results" / "scm_length_harmonics.json"
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
