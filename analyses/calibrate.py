"""Calibrate the two unknown coil parameters to the paper's theory equilibrium heights.

Fitted: the lateral gap between SCM and ground-coil planes (sets the coupling, hence the force
scale) and the coil time constant tau = L/R (sets how the lift grows with speed, through
omega tau). Targets (paper §3): z0 = 43.5, 41.4, 39.8 mm at v = 13, 14, 15 m/s, 300 kAt. Every
other coil dimension is a documented estimate in maglev_drake/data/reference.toml.

    python analyses/calibrate.py [--write]     # --write stores the result in reference.toml

Prints (and writes to analyses/results/calibration.json) the fitted values, the residuals and,
for validation (not fitted), the six z0 at 310 and 320 kAt.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from maglev_drake.config import load_config, reference_path
from maglev_drake.em.equilibrium import equilibria
from maglev_drake.em.force_tables import compute_tables

TARGET_V = (13.0, 14.0, 15.0)
TARGET_Z0_MM = np.array([43.5, 41.4, 39.8])


def z0_mm(cfg, gap, tau, mmfs=(300.0,)):
    c = cfg.replace(ground={"lateral_gap": float(gap), "time_constant": float(tau)},
                    numerics={"speeds": list(TARGET_V), "mmfs_kat": list(mmfs)})
    eqs = equilibria(compute_tables(c), c.vehicle.mass, c.vehicle.gravity)
    return np.array([np.nan if e.z0 is None else 1e3 * e.z0 for e in eqs])


def calibrate(cfg, x0=(0.095, 0.025)):
    """Least-squares fit of (lateral gap in m, tau in s) from the start x0."""
    def resid(p):
        r = z0_mm(cfg, p[0], p[1] * 1e-3) - TARGET_Z0_MM
        return np.where(np.isfinite(r), r, 50.0)

    sol = least_squares(resid, [x0[0], x0[1] * 1e3], bounds=([0.04, 2.0], [0.15, 100.0]),
                        x_scale=[0.01, 5.0], diff_step=1e-3, xtol=1e-6)
    return sol.x[0], sol.x[1] * 1e-3, sol


def write_reference(gap, tau):
    path = reference_path()
    text = path.read_text()
    text = re.sub(r"^time_constant = [0-9.eE+-]+", f"time_constant = {tau:.5f}", text, flags=re.M)
    text = re.sub(r"^lateral_gap = [0-9.eE+-]+", f"lateral_gap = {gap:.5f}", text, flags=re.M)
    path.write_text(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--write", action="store_true", help="store the fit in reference.toml")
    args = ap.parse_args()
    cfg = load_config()
    gap, tau, sol = calibrate(cfg, (cfg.ground.lateral_gap, cfg.ground.time_constant))
    fit = z0_mm(cfg, gap, tau, (300.0, 310.0, 320.0)).reshape(3, 3)
    out = {
        "lateral_gap_m": gap, "time_constant_s": tau, "evaluations": int(sol.nfev),
        "target_z0_mm_300kAt": TARGET_Z0_MM.tolist(),
        "model_z0_mm": {f"{m:.0f}kAt": fit[:, j].round(3).tolist()
                        for j, m in enumerate((300, 310, 320))},
        "residual_mm_300kAt": (fit[:, 0] - TARGET_Z0_MM).round(3).tolist(),
    }
    print(json.dumps(out, indent=2))
    res = Path(__file__).parent / "results" / "calibration.json"
    res.parent.mkdir(exist_ok=True)
    res.write_text(json.dumps(out, indent=2) + "\n")
    if args.write:
        write_reference(gap, tau)
        print(f"wrote {reference_path()}")


if __name__ == "__main__":
    main()
