"""Electromechanical modes three ways (issue 8): moving-frame H(Omega) against Floquet.

* ``stability.harmonic_modes``: det(-Omega^2 M + K(Omega)) = 0 with K from the moving-frame
  magnetic stiffness-damping matrix H(Omega) of the circuit equations (numpy, no Drake, no
  time stepping), about the static coupled trim;
* ``floquet.floquet_modes``: the monodromy of the coupled Drake diagram over one coil period
  about its periodic orbit (Simulator, finite differences);
* the free vibration of the same diagram: tests/test_floquet.py (1 % / 10 % against Floquet).

On the way to their results the first two share no code beyond the coil parameters and the
coupling closed form (the Drake model interpolates it by a spline; its mechanics is Drake's
plant, its integration Drake's RK5; the moving-frame side has its own mass matrix and exact
first-order current response). Tolerance
of the issue: frequencies within 0.5 %, sigma within 5 % (or 0.01 1/s where |sigma| is small);
measured: f to 2e-4, sigma to 8e-4 relative (100 m/s: sigma to 0.001 1/s). Mode shapes: the complex ratio
heave / pitch within 1 % in magnitude and 1 degree in phase (measured: 0.5 %, 0.2 degrees).
"""

import numpy as np
import pytest

from maglev_drake.studies.floquet import floquet_modes
from maglev_drake.studies.stability import harmonic_modes


@pytest.mark.slow
@pytest.mark.parametrize("v, mmf, damping", [(14.0, 310.0, 0.0), (14.0, 310.0, 450.0),
                                             (9.5, 310.0, 0.0), (100.0, 310.0, 0.0)])
def test_harmonic_matches_floquet(ref_cfg, v, mmf, damping):
    """At 100 m/s a coil period is 3.6 ms: with one RK5 step per period (the time-domain
    model's 5 ms) the Floquet sigma is wrong in sign (floquet.MIN_STEPS); this point guards
    that."""
    h = harmonic_modes(ref_cfg, v, mmf, damping)
    f = floquet_modes(ref_cfg, v, mmf, damping)
    for a, b in zip(h, f.modes):
        assert a["mode"] == b["mode"]
        assert abs(a["f_hz"] / b["f_hz"] - 1) < 0.005
        ds = abs(a["sigma_per_s"] - b["sigma_per_s"])
        assert ds < max(0.05 * abs(b["sigma_per_s"]), 0.01)
        ratio = complex(*a["shape"]["heave"]) / complex(*a["shape"]["pitch"])
        sh = b["shape"]
        assert abs(abs(ratio) / sh["heave_per_pitch_m_per_rad"] - 1) < 0.01
        assert abs(np.degrees(np.angle(ratio)) - sh["phase_deg"]) < 1.0


def test_coupled_trims_agree(ref_cfg):
    """The static coupled trim (each SCM at its own height, all wakes; moving-frame steady
    state) against the Floquet orbit's mean: they differ only by the ripple's nonlinear mean
    (measured 1.6 um, 0.2 urad), against 0.3 mm / 50 urad from the mean-force trim."""
    from maglev_drake.studies.stability import coupled_trim

    t = coupled_trim(ref_cfg, 14.0, 310.0)
    f = floquet_modes(ref_cfg, 14.0, 310.0).trim
    assert abs(t["z_m"] - f["z_m"]) < 1e-5
    assert abs(t["pitch_rad"] - f["pitch_rad"]) < 2e-6
    assert abs(f["mean_force_z_m"] - f["z_m"]) > 1e-4
