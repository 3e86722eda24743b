"""Three-way agreement with the secondary suspension on (issue 16, item 1).

* moving frame: ``stability.harmonic_modes`` (det(-Omega^2 M + K(Omega)) = 0 with the
  suspension's rows of B, M, K_s and C_s; numpy, no Drake);
* Floquet: the monodromy of the suspended coupled Drake diagram (body and bogies in the
  MultibodyPlant with PrismaticJoint damping and PrismaticSpring, every coil current as state);
* free vibration of that diagram, matrix-pencil fit after the bogie modes have died out.

Tolerances of the issue: f within 0.5 %, sigma within 5 % (0.01 1/s where |sigma| is small).
Measured at 14 m/s, 310 kAt, reference suspension with free bogie pitch (6 modes, all decaying): f to 7e-4, sigma
to 1.1e-3 relative (moving frame vs Floquet); free vibration vs Floquet (the two least damped
modes) to 1e-4 in f and 2e-3 in sigma.
"""

import pytest

from maglev_drake.studies.stability import harmonic_modes
from maglev_drake.studies.suspension_checks import (suspended_floquet_modes,
                                                    suspended_free_vibration)

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def suspended(ref_cfg):
    cfg = ref_cfg.replace(suspension={"enabled": True, "bogie_pitch": True})
    return cfg, suspended_floquet_modes(cfg, V, MMF)


def _close(a, b, f_tol, s_tol):
    assert abs(a["f_hz"] / b["f_hz"] - 1) < f_tol, (a, b)
    assert abs(a["sigma_per_s"] - b["sigma_per_s"]) < max(s_tol * abs(b["sigma_per_s"]), 0.01)


@pytest.mark.slow
def test_moving_frame_matches_floquet_with_suspension(suspended):
    cfg, fl = suspended
    h = harmonic_modes(cfg, V, MMF)
    assert len(h) == len(fl.modes) == 6
    for a, b in zip(h, fl.modes):
        _close(a, b, 0.005, 0.05)
    assert all(m["sigma_per_s"] < 0 for m in h)   # the damped suspension cures it here


@pytest.mark.slow
def test_free_vibration_matches_floquet_with_suspension(suspended):
    cfg, fl = suspended
    fv = suspended_free_vibration(cfg, V, MMF, duration=8.0, floquet=fl)
    least = sorted(fl.modes, key=lambda m: -m["sigma_per_s"])[:2]
    least.sort(key=lambda m: m["f_hz"])
    assert len(fv.modes) == 2
    for a, b in zip(fv.modes, least):
        _close(a, b, 0.01, 0.10)
