"""The LQG controller in time (issue 26): the gain schedule over the measured speed
(dynamics/gain_schedule.py) in both routes, the LqgSystem in the coupled Drake diagram against
the law in paper axes, the open loop, the force limit, Floquet against the moving frame and
the whole run."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.dynamics.gain_schedule import GainSchedule
from maglev_drake.studies import stability as st
from maglev_drake.vehicle_model import describe

MMF = 310.0


def _lqg(cfg, **control):
    return cfg.replace(control={"enabled": True, "kind": "lqg", **control})


def _suspended(cfg):
    return cfg.replace(suspension={"enabled": True, "c_z": 0.0})


# ------------------------------------------------------------------ the schedule

def test_schedule_is_each_speeds_design_and_linear_between(ref_cfg):
    """At a grid speed the schedule gives the LQR designed on that speed's trim (assembled
    here from the trim, 1e-12: the same arithmetic); halfway between two grid speeds the mean
    of their gains and trims (linear interpolation, 1e-12); outside the grid the end designs
    (clamped)."""
    cfg = _lqg(ref_cfg)
    sched = st.lqg_schedule(cfg, MMF)
    plant = ref_cfg
    trim = st.coupled_trim(plant, 20.0, MMF)
    Kfun, M = st.dynamics_at(plant, trim)
    Bz = st.scm_maps(plant, trim["pitch_rad"])[0]
    law = ControlLaw(cfg)
    A, S = law.rows(Bz)
    P, D = law.lqr_gains(Kfun, M, A, S, law.sensor_rows(Bz))
    P20, D20, q20 = sched.gains(20.0)
    assert_allclose(P20, P, rtol=1e-12)
    assert_allclose(D20, D, rtol=1e-12)
    assert_allclose(q20, [trim["z_m"], trim["pitch_rad"]], rtol=1e-12)
    mid, a, b = sched.gains(21.0), sched.gains(20.0), sched.gains(22.0)
    for m, x, y in zip(mid, a, b):
        assert_allclose(m, 0.5 * (x + y), rtol=1e-12)
    for lo, hi in zip(sched.gains(3.0), sched.gains(10.0)):
        assert_allclose(lo, hi, rtol=0)
    for lo, hi in zip(sched.gains(45.0), sched.gains(30.0)):
        assert_allclose(lo, hi, rtol=0)


def test_force_noise_from_the_filters_full_covariance(ref_cfg):
    """The filter's steady covariance in closed form equals scipy's Riccati solution (1e-6,
    as tests/test_control.py's gains: the Schur solver on weights ten decades apart), and the
    LQG's force noise per actuator is diag(G Sigma G^T) for u = -G (e_p, e_v) stacked over the
    sensed points, Sigma = I (x) C (independent filters; 1e-12)."""
    import scipy.linalg

    cfg = _lqg(ref_cfg)
    law = ControlLaw(cfg)
    A, C = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]])
    X = scipy.linalg.solve_continuous_are(A.T, C.T, np.diag([0.0, law.q]), np.array([[law.r]]))
    assert_allclose(law.covariance(), X, rtol=1e-6)
    sched = st.lqg_schedule(cfg, MMF)
    trim = st.coupled_trim(ref_cfg, 20.0, MMF)
    R = st.scm_maps(ref_cfg, trim["pitch_rad"])[0]
    P, D, _ = sched.gains(20.0)
    Rp = np.linalg.pinv(R)
    G = np.stack([P @ Rp, D @ Rp], axis=-1).reshape(len(P), -1)      # (e_p1, e_v1, e_p2, ...)
    var = np.diag(G @ np.kron(np.eye(len(R)), law.covariance()) @ G.T)
    assert_allclose(sched.noise[sched.speeds.tolist().index(20.0)], np.sqrt(var), rtol=1e-12)


@pytest.mark.parametrize("susp", [False, True])
def test_scheduled_gains_damp_every_mode_off_the_grid(ref_cfg, susp):
    """Between grid speeds (11, 15, 23 m/s) the moving-frame route with the interpolated gains
    keeps every mode at zeta >= 5 % (issue 26's bar; rigid and suspended with c_z = 0, bogie
    actuators). Measured: rigid >= 0.26, suspended >= 0.08 (11 m/s)."""
    cfg = _lqg(_suspended(ref_cfg) if susp else ref_cfg)
    zeta = [m["zeta"] for v in (11.0, 15.0, 23.0) for m in st.harmonic_modes(cfg, v, MMF)]
    assert len(zeta) == 3 * (4 if susp else 2)
    assert min(zeta) >= 0.05


def test_stability_json_states_the_schedule(tmp_path):
    from conftest import run_cli
    import json

    path = tmp_path / "c.toml"
    path.write_text('[control]\nenabled = true\nkind = "lqg"\n')
    r = run_cli("stability", "--config", path, "--v", "15", "--mmf", "310", "--json")
    assert r.returncode == 0, r.stderr
    sched = json.loads(r.stdout)["control"]["schedule"]
    assert sched[0]["speeds_mps"][0] == 10.0 and sched[0]["speeds_mps"][-1] == 30.0
    assert sched[0]["mmf_kat"] == 310.0


# ------------------------------------------------------------------ the Drake system

def _system(cfg, sched):
    from maglev_drake.dynamics.systems.lqg_system import LqgSystem

    return LqgSystem(cfg, sched)


def test_system_applies_the_law_in_paper_axes_through_the_clipped_lag(ref_cfg):
    """The system's rate at a plant state made from paper coordinates (z down, pitch nose up;
    dynamics/vehicle.paper_state) equals (clip(-P(v) (q - q0(v)) - D(v) q_dot) - u) / T with
    P, D, q0 the schedule's at v = 15 m/s (1e-12); a state 20 mm off trim saturates the command
    at the limit (the clip before the lag), and the applied forces it outputs never exceed it."""
    from maglev_drake.dynamics.vehicle import paper_state

    cfg = _lqg(ref_cfg, force_limit=100.0)
    sched, law = st.lqg_schedule(cfg, MMF), ControlLaw(cfg)
    system = _system(cfg, sched)
    P, D, q0 = sched.gains(15.0)
    ctx = system.CreateDefaultContext()
    for dz, u in ((1e-3, [5.0, -3.0, 2.0, 1.0]), (20e-3, [150.0, -150.0, 0.0, 90.0])):
        q, qd = q0 + [dz, -1e-3], np.array([0.02, -0.01])
        system.get_input_port(0).FixValue(ctx, paper_state(3, *q, x_dot=15.0, z_dot=qd[0],
                                                            pitch_dot=qd[1]))
        ctx.SetContinuousState(u)
        r = -P @ (q - q0) - D @ qd
        rate = system.EvalTimeDerivatives(ctx).CopyToVector()
        assert_allclose(rate, (np.clip(r, -100.0, 100.0) - u) / law.lag, rtol=1e-12)
        applied = system.get_output_port(1).Eval(ctx)
        assert np.abs(applied).max() <= 100.0
    assert np.abs(r).max() > 100.0                     # the second state does saturate


def _zero(sched):
    return GainSchedule(sched.speeds, 0 * sched.P, 0 * sched.D, sched.q0, sched.mmf_kat)


@pytest.fixture(scope="module")
def runs(ref_cfg):
    """0.6 s at 14 m/s from 45 mm (7 mm below the trim): open loop, the LQG with zero gains,
    the LQG with a 40 N limit."""
    from maglev_drake.studies import control_run
    from maglev_drake.studies.simulate import simulate

    args = ("coupled", 14.0, MMF, 45.0, 0.6)
    zero = _zero(st.lqg_schedule(_lqg(ref_cfg), MMF))
    out = {"open": simulate(ref_cfg, *args), "limited": simulate(_lqg(ref_cfg, force_limit=40.0),
                                                                  *args)}
    mp = pytest.MonkeyPatch()
    mp.setattr(control_run, "control_schedule", lambda cfg, mmf: zero)
    try:
        out["zero"] = simulate(_lqg(ref_cfg), *args)
    finally:
        mp.undo()
    return out


def test_zero_gains_give_the_open_loop_run(runs):
    """Zero gains: the actuators start at 0 and stay there, the same steps and record (1e-12)."""
    a, b = runs["open"].dataset, runs["zero"].dataset
    assert_allclose(b["z"].values, a["z"].values, rtol=1e-12, atol=1e-15)
    assert_allclose(b["pitch"].values, a["pitch"].values, rtol=1e-12, atol=1e-15)
    assert b["control_force_max"].max() == 0.0


def test_force_limit_holds_in_time(runs):
    """A 40 N limit against a start 7 mm off trim (|P dz| alone ~ 40 N, plus the velocity
    terms): the applied force, what the record and peak_force_n report, reaches and never
    exceeds the limit; the loop absorbs on average; the JSON names the schedule."""
    ds, rep = runs["limited"].dataset, runs["limited"].report["control"]
    assert ds["control_force_max"].max() <= 40.0
    assert 0.99 * 40.0 < rep["peak_force_n"] <= 40.0 and rep["force_limit_n"] == 40.0
    assert rep["mean_power_w"] < 0
    assert rep["kind"] == "lqg" and rep["schedule"]["speeds_mps"][0] == 10.0


def test_lqg_rules_lifted_for_time_and_modes(ref_cfg):
    for route in ("simulate", "animate", "modes", "stability"):
        describe(_lqg(ref_cfg), force="coupled").require(route)
    describe(_lqg(_suspended(ref_cfg)), force="coupled").require("simulate")


def test_suspended_system_reads_the_moving_frame_coordinates(ref_cfg):
    """In the suspended diagram the LqgSystem (bogie actuators) reads back the moving-frame
    coordinates q (body z, theta, bogie heights; paper axes) of a plant state made from them
    (SuspendedKinematics.plant_state, its independent inverse; 1e-12), the speed from x_dot,
    and at rest commands -P(v) (q - q0(v)); its state is one force per bogie."""
    from maglev_drake.dynamics.suspended_builder import build_suspended_coupled_diagram

    cfg = _lqg(_suspended(ref_cfg))
    sched = st.lqg_schedule(cfg, MMF)
    diagram, h = build_suspended_coupled_diagram(cfg, 14.0, MMF, n_coils=40, schedule=sched)
    system = diagram.GetSubsystemByName("control")
    sv = system.kin.sv
    assert system.num_continuous_states() == sv.n_bogie
    P, D, q0 = sched.gains(17.0)
    q = q0 + 1e-3 * np.arange(1, sv.n + 1)
    v, q_read, qd = system.coordinates(system.kin.plant_state(h.vehicle, q, x_dot=17.0))
    assert v == 17.0
    assert_allclose(q_read, q, rtol=1e-12, atol=1e-15)
    assert_allclose(qd, 0.0, atol=1e-15)
    assert_allclose(system.command(system.kin.plant_state(h.vehicle, q, x_dot=17.0)),
                    -P @ (q - q0), rtol=1e-12)


# ------------------------------------------------------------------ slow: Floquet, the whole run

@pytest.mark.slow
@pytest.mark.parametrize("susp, f_tol, sigma_tol", [(False, 1e-4, 5e-4), (True, 5e-4, 2e-3)])
def test_closed_loop_floquet_agrees_with_the_moving_frame_off_the_grid(ref_cfg, monkeypatch,
                                                                      susp, f_tol, sigma_tol):
    """Floquet of the closed-loop Drake diagram (the LqgSystem's actuator forces in the period
    map) at 15 m/s, between grid speeds, against the moving frame with the same scheduled gains
    and the Drake system's lumped lag. Rigid: f within 1e-4, sigma within 5e-4 relative
    (measured 2.5e-5 and 1.5e-4; the skyhook's agreement is 1e-5: here the finite-difference
    period map also sees the gains' change with the measured speed, dP/dv (q - q0), which the
    moving frame at fixed speed does not). Suspended, c_z = 0, bogie actuators: 5e-4 and 2e-3
    (measured 1e-4 and 8e-4), the bound of tests/test_control_bogie.py (the actuator along the
    body's z in Drake, the world vertical in the moving frame). Every mode zeta >= 5 %."""
    from maglev_drake.studies.floquet import floquet_modes
    from maglev_drake.studies.suspension_checks import suspended_floquet_modes

    cfg = _lqg(_suspended(ref_cfg) if susp else ref_cfg)
    fl = (suspended_floquet_modes if susp else floquet_modes)(cfg, 15.0, MMF)
    n_act = 2 if susp else len(cfg.vehicle.scm_x)
    assert fl.period_map.n_control == n_act
    monkeypatch.setattr(ControlLaw, "response", ControlLaw.lumped_response)
    moving = st.harmonic_modes(cfg, 15.0, MMF)
    assert len(moving) == len(fl.modes) == (4 if susp else 2)
    for key, tol in (("f_hz", f_tol), ("sigma_per_s", sigma_tol)):
        assert_allclose([m[key] for m in fl.modes], [m[key] for m in moving], rtol=tol)
    assert min(m["zeta"] for m in fl.modes) >= 0.05


LIFTOFF_CHATTER_S = 0.05


@pytest.mark.slow
def test_whole_run_with_the_lqg(ref_cfg):
    """The test line's whole run, shortened (0 -> 14 m/s in 6 s, 2 s at 14, down to 0 at 12 s):
    the LqgSystem, its gains following the measured speed through the schedule (clamped at
    10 m/s below the grid), lifts off and lands; the peak force stays within the limit, the
    actuators absorb on average and the energy balance closes (residual < 1e-3, measured
    3.1e-5). Between lift-off and landing no wheel contact after the lift-off's chatter: one
    1.5 ms contact 21 ms after the first separation (measured), while the lift crosses the
    weight with the coils' ripple (the skyhook controller shows the same at 315 kAt), so
    contacts are allowed only within LIFTOFF_CHATTER_S of lift-off."""
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import simulate

    cfg = _lqg(ref_cfg)
    prof = SpeedProfile.parse("profile", "0:0,6:14,8:14,12:0", cfg)
    r = simulate(cfg, "coupled", prof.v_max, MMF, None, 12.0, profile=prof)
    rep = r.report
    assert r.status == "ok" and rep["liftoff"] is not None and rep["landing"] is not None
    lo, la = rep["liftoff"]["t_s"], rep["landing"]["t_s"]
    late = [a for a, _ in rep["wheels"]["contact_intervals"] if lo + LIFTOFF_CHATTER_S < a < la]
    assert late == []
    c = rep["control"]
    assert 0 < c["peak_force_n"] <= c["force_limit_n"] and c["mean_power_w"] < 0
    assert rep["energy_balance"]["residual_rel"] < 1e-3


@pytest.mark.slow
def test_design_check_runs_the_scheduled_closed_loop(ref_cfg):
    """The design map's free-vibration check of an LQG vehicle on the Drake diagram: the
    lengthened diagram carries the schedule of the Floquet map (the same gains), and its fitted
    sigma agree with the moving-frame closed loop within the check's 10 % (measured 0.04 % and
    0.3 % at 14 m/s). (The compiled check's: tests/test_design_engine.py.)"""
    from maglev_drake.studies import design as de
    from maglev_drake.studies import optimize as op

    cfg = _lqg(ref_cfg)
    out = op.verify(cfg, de.evaluate_point(cfg, {}, [14.0], MMF), MMF, 10.0, engine="drake")
    assert out["engine"] == "drake" and out["agrees"], out
    assert all(m["sigma_fitted"] < -3.0 for m in out["modes"])
