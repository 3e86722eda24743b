"""The LQG controller on the moving-frame route (issue 26, dynamics/control_law.py): the
frequency-domain loop against the state-space design it comes from, the done means, the
estimator's observability and the rules (in time: tests/test_control_lqg_time.py)."""

import numpy as np
import pytest
import scipy.linalg

from maglev_drake.config import ConfigError
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.studies import stability as st
from maglev_drake.vehicle_model import describe

MMF = 310.0


def _lqg(cfg, **suspension):
    if suspension:
        cfg = cfg.replace(suspension={"enabled": True, **suspension})
    return cfg.replace(control={"enabled": True, "kind": "lqg"})


@pytest.mark.parametrize("suspension", [{}, {"c_z": 0.0}])
def test_loop_on_the_design_model_has_the_lqr_eigenvalues(ref_cfg, monkeypatch, suspension):
    """On the LTI model the LQR was designed on (K(Omega) replaced by K_0 + i Omega C_0) and an
    ideal loop (G = 1), every eigenvalue lambda of A - B [P D] is a root Omega = -i lambda of
    det(-Omega^2 M + K_0 + i Omega C_0 + K_c(Omega)): the route's K_c (factor 2, signs, the
    velocity term) is the design's feedback. The smallest singular value against the largest,
    1e-9 (round-off of the Riccati solution; measured ~1e-13)."""
    cfg = _lqg(ref_cfg, **suspension)
    trim = st.coupled_trim(cfg, 20.0, MMF)
    Kfun, M = st.dynamics_at(cfg.replace(control={"enabled": False}), trim)
    law = ControlLaw(cfg)
    sv = st._suspended(cfg)
    q = trim.get("_q")
    Bz = st.scm_maps(cfg, trim["pitch_rad"])[0] if sv is None else sv.scm_maps(q)[0]
    A, S = law.rows(Bz, sv, q)
    P, D = law.lqr_gains(Kfun, M, A, S, law.sensor_rows(Bz, sv, q))
    n = M.shape[0]
    lam0 = np.linalg.eigvals(np.linalg.solve(M, Kfun(0.0).real)).real
    w_r = np.sqrt(lam0[lam0 > 0].min())
    K0, C0 = Kfun(w_r).real, Kfun(w_r).imag / w_r
    Minv = np.linalg.inv(M)
    closed = np.block([[np.zeros((n, n)), np.eye(n)],
                       [-Minv @ (K0 + 2 * A.T @ P), -Minv @ (C0 + 2 * A.T @ D)]])
    monkeypatch.setattr(ControlLaw, "response", lambda self, w: 1.0)
    for lam in scipy.linalg.eigvals(closed):
        w = -1j * lam
        s = np.linalg.svd(-w * w * M + K0 + 1j * w * C0 + law.lqr_stiffness(A, P, D, w),
                          compute_uv=False)
        assert s[-1] <= 1e-9 * s[0]
        assert lam.real < 0


def test_lqg_damps_every_mode_rigid_and_suspended(ref_cfg):
    """Issue 26's done means for kind = "lqg" at the worst speed of each vehicle on 10:30:2
    m/s (measured: rigid 30 m/s, zeta 0.253; suspended with c_z = 0, 10 m/s, 0.071): every
    mode >= 5 %."""
    rigid = st.harmonic_modes(_lqg(ref_cfg), 30.0, MMF)
    susp = st.harmonic_modes(_lqg(ref_cfg, c_z=0.0), 10.0, MMF)
    assert len(rigid) == 2 and len(susp) == 4
    assert min(m["zeta"] for m in rigid + susp) >= 0.05


def test_lqg_needs_an_observable_state(ref_cfg):
    """Free bogie pitch adds two coordinates the bogie actuators' sensors do not see: the
    design is refused naming control.kind."""
    cfg = _lqg(ref_cfg, c_z=0.0, bogie_pitch=True, k_pitch=1e4)
    with pytest.raises(ConfigError) as e:
        st.harmonic_modes(cfg, 20.0, MMF)
    assert str(e.value).startswith("invalid value control.kind = ")


def test_the_schedule_does_not_depend_on_the_record_rate(ref_cfg):
    """A 200 Hz record limits the run's speed to 18 m/s, not the design on the 10-30 m/s grid:
    the schedule is that of the default 2000 Hz record, bit for bit (the record rate enters no
    term of the design)."""
    a = st.lqg_schedule(_lqg(ref_cfg), MMF)
    b = st.lqg_schedule(_lqg(ref_cfg).replace(numerics={"sample_rate": 200.0}), MMF)
    assert np.array_equal(a.speeds, b.speeds) and a.speeds[-1] == 30.0
    for k in ("P", "D", "q0"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


@pytest.mark.parametrize("route", ["simulate", "sweep", "montecarlo", "design"])
def test_lqg_runs_on_the_compiled_engine_as_the_skyhook(ref_cfg, route):
    """The compiled engine runs the LQG law too (ideal sensors, tests/test_compiled_lqg.py): the
    studies that default to it serve the LQG there, a controlled design's free-vibration check
    among them (its period map carries the actuator states, tests/test_design_engine.py), the
    skyhook's as the LQG's."""
    describe(_lqg(ref_cfg)).require("stability")
    assert describe(_lqg(ref_cfg), engine="compiled").require(route)
    skyhook = ref_cfg.replace(control={"enabled": True})
    assert describe(skyhook, engine="compiled").require(route)


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_the_nominal_robustness_row_is_the_lqg_of_the_comparison(ref_cfg, body):
    """The report's comparison takes the LQG's worst modes from the robustness table's nominal
    row: the schedule designed on the nominal vehicle (lqg_designed_on) and solved on it is the
    configured LQG's own (the same numbers, 1e-12)."""
    from maglev_drake.studies.control_robustness import lqg_worst_modes, vehicles, worst_modes

    vcfg, speeds = vehicles(ref_cfg)[body], [10.0, 30.0]
    nominal = lqg_worst_modes(vcfg, vcfg, speeds, MMF)
    own = worst_modes(vcfg.replace(control={"kind": "lqg"}), speeds, MMF)
    assert nominal["at_mps"] == own["at_mps"]
    for k in ("min_zeta", "max_sigma_per_s"):
        assert nominal[k] == pytest.approx(own[k], rel=1e-12), k
