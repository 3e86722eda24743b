"""Sway, roll and yaw three ways: moving-frame K(Omega) (numpy, no time stepping), Floquet of
the two-wall Drake diagram (monodromy over one coil period about its periodic orbit) and its
free vibration (kicked orbit sampled once per period, matrix pencil). Cross-connected coils,
no guide wheels, 30 m/s, 310 kAt: the vehicle guides itself and every lateral mode oscillates.

The routes share the coupling closed form and the circuit equations, nothing of their
solution: the moving frame has its own mass matrix, maps and first-order current response; the
other two integrate the nonlinear Drake model. Measured (2026-12-17): f within 5e-4 relative,
sigma within 1e-4 1/s (Floquet) and 8e-3 1/s (free vibration, sway: two and a half cycles).
Tolerances: f 0.5 %, sigma 5 % or 0.01 1/s (the vertical three-way test's)."""

import pytest

from maglev_drake.studies.lateral_floquet import floquet_lateral, free_vibration_lateral
from maglev_drake.studies.lateral_stability import LATERAL, six_dof_modes


@pytest.mark.slow
def test_lateral_modes_three_ways(ref_cfg):
    cfg = ref_cfg.replace(ground={"cross_connected": True}, guide_wheels={"enabled": False})
    mf = {m["name"]: m for m in six_dof_modes(cfg, 30.0, 310.0)["modes"]}
    assert mf["sway"]["f_hz"] > 0.1 and mf["sway"]["reason"] is None   # it guides itself
    fl = floquet_lateral(cfg, 30.0, 310.0)
    fv = free_vibration_lateral(fl, duration=3.0)["modes"]
    assert sorted(m["name"] for m in fl["modes"]) == sorted(LATERAL)
    assert len(fv) == 3
    for m in fl["modes"]:
        a = mf[m["name"]]
        b = min(fv, key=lambda x: abs(x["f_hz"] - m["f_hz"]))
        for other in (m, b):
            assert abs(a["f_hz"] / other["f_hz"] - 1) < 0.005
            assert abs(a["sigma_per_s"] - other["sigma_per_s"]) < max(
                0.05 * abs(other["sigma_per_s"]), 0.01)
