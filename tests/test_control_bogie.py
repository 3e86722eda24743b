"""The bogie actuators in time (issue 26): BogieControlSystem in the suspended Drake diagram
(dynamics/systems/control_system.py), its record and rules.

Oracles independent of the controller: the passive suspension damper (the plant's joint
damping) for equal gains, the force limit for saturation, the capability rules."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.config import ConfigError
from maglev_drake.vehicle_model import describe

MMF, V, Z0_MM, DURATION = 310.0, 14.0, 45.0, 0.3
C = 5000.0                       # N s/m per bogie and side: the reference c_z


def _suspended(cfg, c_z=0.0, **control):
    """The suspended vehicle with damper c_z; with ``control`` keys the controller enabled."""
    cfg = cfg.replace(suspension={"enabled": True, "c_z": c_z})
    return cfg.replace(control={"enabled": True, **control}) if control else cfg


def _lag_bandwidth(T):
    """bandwidth_hz giving the Drake system's one lag T (delay 0, sampling 1e5 Hz: 5 us)."""
    return 1.0 / (2 * np.pi * (T - 0.5e-5))


def _plant_log(cfg):
    """The suspended plant's states over a run from 45 mm at 14 m/s, the run loop's fixed
    5 ms RK5 step (the simulate command's at 14 m/s)."""
    from maglev_drake.studies import run_loop
    from maglev_drake.studies.run_settings import integrator_for

    m = run_loop.build(describe(cfg, v=V), MMF, DURATION)
    r = run_loop.run(m, integrator_for(cfg, "coupled", V), DURATION,
                     run_loop.start_at(m, 3, Z0_MM, 0.0, V), lambda ctx, x, k: False)
    assert r.status == "ok"
    p0 = run_loop.state_start(m.diagram, m.plant)
    return r.x_log[:, p0:p0 + m.plant.num_multibody_states()]


def test_equal_gains_are_the_passive_damper_in_time(ref_cfg):
    """c_s = c_g = c with c_z = 0 against the passive run with c_z = c: the actuator force is
    the damper's delayed by the lag T (and the tilt's second-order terms), so the difference
    of the two runs is first order in T. Measured per state as a fraction of the damper's own
    effect (passive c_z = c against c_z = 0): 2.4 % at T = 2 ms, 4.9 % at T = 4 ms (T = 0.32 ms
    with a 0.5 ms step: 0.4 %). Asserted: <= 4 % at 2 ms, and doubling T doubles it (1.7-2.3:
    first order; T below 2 ms leaves the 5 ms RK5 step's stability region)."""
    passive = _plant_log(_suspended(ref_cfg, c_z=C))
    effect = np.abs(passive - _plant_log(_suspended(ref_cfg))).max(axis=0)
    ratio = {}
    for T in (2e-3, 4e-3):
        loop = _plant_log(_suspended(ref_cfg, sky_gain=C, ground_gain=C, delay=0.0,
                                     sample_rate=1e5, bandwidth_hz=_lag_bandwidth(T)))
        ratio[T] = (np.abs(loop - passive).max(axis=0) / effect).max()
    assert ratio[2e-3] <= 0.04
    assert 1.7 <= ratio[4e-3] / ratio[2e-3] <= 2.3


@pytest.fixture(scope="module")
def limited(ref_cfg):
    from maglev_drake.studies.simulate import simulate

    return simulate(_suspended(ref_cfg, force_limit=100.0), "coupled", V, MMF, Z0_MM, DURATION)


def test_bogie_saturation_is_respected_in_time(limited):
    """A 100 N limit against a start 45 mm off trim (the default gains' command reaches
    ~1 kN): the applied force reaches the limit and never exceeds it, in the record and in
    peak_force_n; the actuators absorb on average (P < 0)."""
    ds, rep = limited.dataset, limited.report["control"]
    assert rep["where"] == "bogie" and rep["force_limit_n"] == 100.0
    assert ds["control_force_max"].max() <= 100.0
    assert 0.99 * 100.0 < rep["peak_force_n"] <= 100.0
    assert rep["mean_power_w"] < 0


def test_bogie_power_is_the_generalized_force_times_the_slider_rate(ref_cfg):
    """bogie_outputs at a tilted state: the pair's generalized force acts on the sliders only
    (-2 u_b, Drake up: the actuator pushes the bogie down for u_b > 0), the clip at F, and the
    power its product with the velocities (round-off)."""
    from maglev_drake.dynamics.suspended_builder import build_suspended_coupled_diagram
    from maglev_drake.dynamics.systems.control_system import bogie_outputs

    cfg = _suspended(ref_cfg, force_limit=300.0)
    diagram, h = build_suspended_coupled_diagram(cfg, V, MMF, n_coils=8)
    kin = diagram.GetSubsystemByName("control").kin
    state = np.zeros(kin.n_state)
    state[[1, 2, kin.nq + 1, kin.nq + 2]] = [-0.04, 3e-3, 0.02, -0.01]
    state[[kin.nq + i for i in kin.iz]] = [0.05, -0.03]
    Q, applied, power = bogie_outputs([500.0, -120.0], state, kin, 300.0)
    assert_allclose(applied, [300.0, -120.0, 300.0, -120.0])
    expected = np.zeros(kin.n_v)
    expected[kin.iz] = [-600.0, 240.0]
    assert_allclose(Q, expected)
    assert_allclose(power, -600.0 * 0.05 + 240.0 * -0.03, rtol=1e-12)


@pytest.mark.parametrize("route", ["simulate", "modes"])
def test_suspended_drake_routes_take_the_bogie_actuators(ref_cfg, route):
    """simulate and modes serve the suspended vehicle with its bogie actuators (auto or
    bogie) and refuse SCM actuators on it, naming control.where."""
    for where in ("auto", "bogie"):
        describe(_suspended(ref_cfg, where=where)).require(route)
    with pytest.raises(ConfigError) as e:
        describe(_suspended(ref_cfg, where="scm")).require(route)
    assert str(e.value).startswith("invalid value control.where =")


def test_suspended_closed_loop_floquet_agrees_with_the_moving_frame(ref_cfg, monkeypatch):
    """Floquet of the suspended closed-loop Drake diagram (bogie actuators as states, default
    gains, c_z = 0) against the moving-frame route with the Drake system's loop (the lumped
    lag) at 20 m/s: every mode's f within 5e-4 and sigma within 2e-3 relative (measured 1e-4
    and 4.3e-4; the actuator acts along the body's z in Drake, the world vertical in the
    moving frame: second order in the pitch, as the springs, tests/test_suspension_three_way)."""
    from maglev_drake.dynamics.control_law import ControlLaw
    from maglev_drake.studies import stability as st
    from maglev_drake.studies.suspension_checks import suspended_floquet_modes

    cfg = _suspended(ref_cfg, where="auto")
    fl = suspended_floquet_modes(cfg, 20.0, MMF)
    assert fl.period_map.n_control == 2
    monkeypatch.setattr(ControlLaw, "response", ControlLaw.lumped_response)
    moving = st.harmonic_modes(cfg, 20.0, MMF)
    assert len(moving) == len(fl.modes) == 4
    for a, b in zip(moving, fl.modes):
        assert abs(a["f_hz"] / b["f_hz"] - 1) < 5e-4
        assert abs(a["sigma_per_s"] / b["sigma_per_s"] - 1) < 2e-3
        assert b["zeta"] > 0.05
