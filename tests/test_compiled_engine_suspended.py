"""The compiled engine of the suspended vehicle against the Drake diagram
(dynamics/compiled_suspended.py, dynamics/compiled_engine.py, studies/engine_run.py).

The engine claims the suspended Drake run's equations, tableau and steps, so:

- its plant mechanics equal the MultibodyPlant's (forward dynamics, kinetic and gravitational
  energy) at random states to round-off (1e-12 relative; measured ~3e-16), with locked and free
  bogie pitch: an independent oracle (Drake's articulated-body solution, not our mass matrix);
- a run's record equals the Drake run's, every body and bogie state to 1e-9 (m, rad, m/s, rad/s:
  the issue's bound; measured ~1e-15 over 1 s) at every step time (records sampled at the
  step rate), forces and energies to 1e-9 of their largest value (the compiled coil kernel
  against the numpy one Drake calls: ~1e-11 measured), the energy balance's terms to 1e-9
  relative, at constant speed, on a profile from rest on the wheels, with a quench, with coil
  offsets, with free bogie pitch;
- the endless line equals the 200 m line while on it (bit for bit: the same window).
"""

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.scenarios import Quench, line_coils, random_offsets
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import describe

BASE = load_config()
STEP_RATE = {"numerics": {"sample_rate": 200.0}}     # one sample per 5 ms step
SUSP = BASE.replace(suspension={"enabled": True}, **STEP_RATE)
PITCH = BASE.replace(suspension={"enabled": True, "bogie_pitch": True, "k_pitch": 2e5},
                     **STEP_RATE)
STATES = ("z", "pitch", "x", "v", "z_dot", "pitch_dot", "bogie_z", "bogie_pitch",
          "spring_deflection", "y", "roll", "yaw")


def _pair(cfg, drive, scenario, duration=1.0):
    """The Drake and the compiled run of one combination."""
    profile = None
    z0 = 40.0
    if drive == "profile":   # from rest on the landing wheels: contact all along
        profile, z0 = SpeedProfile.parse("p", "0:0,1:5", cfg), None
    extra = {"quench": {"quench": Quench(2, 0.3, 0.2)},
             "offsets": {"offsets": 1e-3 * random_offsets(1.0, 3, line_coils(cfg)[1])}}
    return [run_vehicle(describe(cfg, "coupled", 3, v=14.0, profile=profile, engine=e,
                                 **extra.get(scenario, {})), 310.0, z0, duration)
            for e in ("drake", "compiled")]


def assert_same_record(drake, compiled):
    """Every variable of the two records: states to 1e-9 absolute, the rest to 1e-9 of its
    largest value (at least 1e-9 absolute, SI units: a centred 6-DOF run's F_y is round-off);
    the same variables, times, status and energy balance."""
    a, b = drake.dataset, compiled.dataset
    assert drake.status == compiled.status, (drake.message, compiled.message)
    assert set(a.data_vars) == set(b.data_vars)
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.data_vars:
        atol = 1e-9 if name in STATES else 1e-9 * max(float(np.abs(a[name]).max()), 1.0)
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=atol, err_msg=name)
    eb_a, eb_b = drake.report.get("energy_balance"), compiled.report.get("energy_balance")
    assert (eb_a is None) == (eb_b is None)
    for k, v in (eb_a or {}).items():
        assert eb_b[k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
    assert a.attrs["engine"] == "drake" and b.attrs["engine"] == "compiled"


@pytest.mark.parametrize("bogie_pitch", [False, True])
def test_plant_mechanics_equal_the_multibody_plant(bogie_pitch):
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics import compiled_suspended as cs
    from maglev_drake.dynamics.suspended_plant import add_suspended_vehicle
    from maglev_drake.dynamics.suspension import SuspendedVehicle

    cfg = PITCH if bogie_pitch else SUSP
    plant, handles = add_suspended_vehicle(DiagramBuilder(), cfg)
    s = cs.suspension_data(SuspendedVehicle(cfg), cfg.landing_wheels.x)
    assert s.iz.tolist() == [j.position_start() for j in handles.bogie_z]
    assert s.ip.tolist() == [-1 if j is None else j.position_start() for j in handles.bogie_pitch]
    ctx = plant.CreateDefaultContext()
    port = plant.get_applied_generalized_force_input_port()
    sv = SuspendedVehicle(cfg)
    for y in np.random.default_rng(3).uniform(-0.3, 0.3, (4, 2 * s.nq)):
        tau = np.random.default_rng(4).uniform(-3e4, 3e4, s.nq)
        plant.SetPositionsAndVelocities(ctx, y)
        port.FixValue(ctx, tau)
        ref = plant.EvalTimeDerivatives(ctx).CopyToVector()
        yd = np.empty(2 * s.nq)
        cs.forward(s, y, tau.copy(), yd)
        np.testing.assert_allclose(yd, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        ke, pe = cs.energies(s, y)
        springs = 0.5 * sv.k * ((y[s.iz] + sv.d0) ** 2).sum() + 0.5 * sv.k_p * (
            (y[s.ip[s.ip >= 0]] ** 2).sum())
        assert ke == pytest.approx(plant.CalcKineticEnergy(ctx), rel=1e-12)
        assert pe + springs == pytest.approx(plant.CalcPotentialEnergy(ctx), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("cfg, drive, scenario", [
    (SUSP, "constant", "none"), (SUSP, "profile", "none"), (SUSP, "constant", "quench"),
    (SUSP, "profile", "offsets"), (PITCH, "constant", "quench")],
    ids=["constant", "profile-wheels", "quench", "profile-offsets", "bogie-pitch-quench"])
def test_engine_equals_drake_step_for_step(cfg, drive, scenario):
    """1 s (200 steps of 5 ms in both), the records at every step time."""
    drake, compiled = _pair(cfg, drive, scenario)
    assert_same_record(drake, compiled)
    assert compiled.stats["steps"] == drake.stats["steps"] == 200
    if drive == "profile":
        assert float(drake.dataset.wheel_force.min()) > 0    # on the wheels all along


@pytest.mark.slow
def test_whole_run_lifts_off_lands_and_balances_energy_as_drake():
    """The reference whole run (20 s profile from rest on the wheels) of the suspended vehicle:
    lift-off, landing, touchdowns at the same sample, the energy balance's terms (springs and
    dampers included) to 1e-9 relative."""
    profile = SpeedProfile.parse("p", "0:0,6:14,14:14,20:0", SUSP)
    out = [run_vehicle(describe(SUSP, "coupled", 3, v=14.0, profile=profile, engine=e), 310.0,
                       None, 20.0).report for e in ("drake", "compiled")]
    for key in ("liftoff", "landing"):
        assert out[1][key]["t_s"] == out[0][key]["t_s"]
    assert out[1]["wheels"]["touchdowns"] == out[0]["wheels"]["touchdowns"] > 0
    balance = out[0]["energy_balance"]
    assert balance["dampers_j"] > 0
    for k, v in balance.items():
        assert out[1]["energy_balance"][k] == pytest.approx(v, rel=1e-9, abs=1e-9), k


def test_endless_line_equals_the_test_line_while_on_it():
    """The suspended vehicle on the endless line and on the 200 m line: the same run bit for
    bit over 3 s (42 m, the same window and coils)."""
    runs = [run_vehicle(describe(c, "coupled", 3, v=14.0, engine="compiled"), 310.0, 40.0, 3.0)
            for c in (SUSP, SUSP.replace(ground={"endless": True}))]
    for name in runs[0].dataset.data_vars:
        np.testing.assert_array_equal(runs[1].dataset[name], runs[0].dataset[name])
