"""The cure on the test line (studies/cure.py): the suspended vehicle's whole run, its comfort,
the rigid limit and the suspended sweep.

Oracles, each independent of the code under test:

- the done-means run of issue 24 on a shorter profile (the same accelerations, a 5 s plateau
  at 14 m/s, landing): no wheel contact between lift-off and landing, the whole record's envelope rate of z
  negative, the energy balance with the dampers closed to 1e-3 of the propulsion work, and the
  plateau's free decay against the moving-frame ``stability`` modes (another route: the
  frequency-domain eigenproblem, no time integration) within the brief's 10 %;
- comfort of a pure sine on the plateau against the closed forms: Sperling Wz = 0.896 (b^3
  F(f) / f)^(1/10) (b in cm/s^2) and ISO 2631 a_w = |Wk(f)| A / sqrt 2 with ISO 2631-1 Table 3's
  Wk(2 Hz) = 0.531, the stations' accelerations by the pitch lever a_X = z'' - X gamma'';
- the rigid limit: with very stiff, well-damped springs the suspended vehicle lifts off when the
  rigid one does (within a few 5 ms steps; measured 0.5 ms at 4e7 N/m), and the difference
  shrinks as the springs stiffen (a compliance);
- the suspended sweep: a case is the suspended vehicle's own single run, not the rigid one's.
"""

import math

import numpy as np
import pytest
import xarray as xr

from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies import cure

MMF = 310.0


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_plateau_is_the_longest_top_speed_segment(cfg):
    prof = SpeedProfile.parse("profile", "0:0,2:14,3:14,4:10,5:14,9:14,12:0", cfg)
    assert cure.plateau(prof) == (5.0, 9.0, 14.0)
    with pytest.raises(ValueError, match="no constant top-speed segment"):
        cure.plateau(SpeedProfile.parse("profile", "0:0,6:14,12:0", cfg))


def test_events_count_only_contacts_between_liftoff_and_landing():
    report = {"liftoff": {"t_s": 2.0, "v_mps": 9.0}, "landing": {"t_s": 18.0, "v_mps": 8.0},
              "wheels": {"contact_intervals": [[0, 2.0], [2.1, 2.2], [7.0, 7.1], [18.0, 20]],
                         "peak_wheel_force_n": 1.0}}
    ev = cure.events(report, (6.0, 14.0))
    assert ev["touchdowns_levitated"] == 2 and ev["touchdowns_plateau"] == 1
    assert ev["last_contact_after_liftoff_s"] == 7.1


def test_plateau_comfort_of_a_pure_sine_against_the_closed_form():
    fs, f, a, b = 2000.0, 2.0, 0.5, 0.2          # 2 Hz: heave 0.5 m/s^2, pitch 0.2 rad/s^2
    t = np.arange(0, 20.0 * fs + 1) / fs
    on = (t >= 6.0) & (t <= 14.0)
    s = np.sin(2 * math.pi * f * t + 0.3)
    # outside the plateau a large 3 Hz line the plateau's indices must not see
    zdd = np.where(on, a * s, 5.0 * np.sin(2 * math.pi * 3.0 * t))
    ds = xr.Dataset({"z_ddot": ("time", zdd), "pitch_ddot": ("time", np.where(on, b * s, 0.0))},
                    coords={"time": t})
    c = cure.plateau_comfort(ds, (6.0, 14.0), [1.35, -1.35])
    for where, amp in (("centre", a), ("front", abs(a - 1.35 * b)), ("rear", a + 1.35 * b)):
        wz = 0.896 * ((100 * amp) ** 3 * 0.325 * f ** 2 / f) ** 0.1   # b in cm/s^2
        # 1e-4: the plateau's 16 001 samples are 8 s and one sample, not whole periods
        assert c[where]["sperling_wz"] == pytest.approx(wz, rel=1e-4)
        # Table 3 is rounded to 3 digits: 1 % (the Wk filter itself: tests/test_comfort.py)
        assert c[where]["iso_aw_mps2"] == pytest.approx(0.531 * amp / math.sqrt(2), rel=1e-2)
    assert (c["x_front_m"], c["x_rear_m"]) == (1.35, -1.35)


@pytest.mark.slow
def test_done_means_suspended_whole_run(cfg):
    """Reference suspension on the issue's profile with a 5 s plateau, braking at the same
    2.33 m/s^2 to 4.67 m/s (landing at ~8.3 m/s, 13.4 s). The acceleration matters: lifting off
    at 3.5 m/s^2 (0:0,4:14,...) the body overshoots and touches its wheels twice (measured)."""
    prof = SpeedProfile.parse("profile", "0:0,6:14,11:14,15:4.6667", cfg)
    car = cure.vehicles(cfg)["reference"]
    r = cure.whole_run(car, prof, MMF)
    assert r.status == "ok", r.message
    s = cure.summarize(r.dataset, r.report, car, prof, MMF, [1.35, -1.35])
    assert s["liftoff"] is not None and s["landing"] is not None
    assert s["touchdowns_levitated"] == 0                 # no contact while levitated
    assert s["envelope_rate_whole_per_s"]["z"] < 0
    eb = s["energy_balance"]
    assert eb["dampers_j"] > 0 and abs(eb["residual_rel"]) <= 1e-3
    # the plateau's free decay: each of the two least damped modes within 10 % of stability's
    assert s["plateau"]["fit_agrees"], s["plateau"]["fitted"]
    su = s["suspension"]
    # the damper force, both sides, is 2 c_z s' (c_z per bogie and side): its peak against the
    # record's spring rate by central differences at 2000 Hz (their error at the 78 Hz ripple
    # is ~1 %: 2 %)
    rate = np.gradient(r.dataset["spring_deflection"].values, r.dataset.time.values, axis=0)
    assert su["damper_force_peak_n"] == pytest.approx(
        2 * car.suspension.c_z * np.abs(rate).max(), rel=2e-2)


@pytest.mark.slow
def test_rigid_limit_lifts_off_with_the_rigid_vehicle(cfg):
    prof = SpeedProfile.parse("profile", "0:0,4:14", cfg)
    rigid = cure.whole_run(cfg, prof, MMF).report["liftoff"]["t_s"]
    late = []
    # bogie bounce ~32 and ~64 Hz, damping ratio 1/2; the 5 ms explicit step bounds the
    # bounce: with 100 kg bogies 4e7 N/m (100 Hz) ends "numerical" (measured)
    for k_z in (1e7, 4e7):
        m = 250.0
        stiff = cfg.replace(suspension={"enabled": True, "k_z": k_z, "c_z": math.sqrt(k_z * m),
                                        "bogie_mass": m, "bogie_inertia": m / 20})
        late.append(rigid - cure.whole_run(stiff, prof, MMF).report["liftoff"]["t_s"])
    step = 5e-3
    assert abs(late[-1]) <= 3 * step, late        # within three steps of the rigid lift-off
    assert abs(late[1]) < 0.6 * abs(late[0])      # a compliance: 4x stiffer, ~1/4 the lag


def test_suspended_sweep_case_is_the_suspended_run(cfg):
    """The Drake sweep of the suspended vehicle runs its cases one by one (the coupled batch
    holds rigid vehicles and refuses the suspended one)."""
    from maglev_drake.studies.batch_simulate import simulate_batch_coupled
    from maglev_drake.studies.simulate import run_case
    from maglev_drake.studies.sweep import Case, run_task

    susp = cfg.replace(suspension={"enabled": True})
    [(out, _)] = run_task(None, susp, "coupled", (Case(40.0, 14.0, MMF),), 1.0, False, "drake")
    own = run_case(susp, "coupled", 14.0, MMF, 40.0, 1.0)
    rigid = run_case(cfg, "coupled", 14.0, MMF, 40.0, 1.0)
    assert out["z_mean"] == own["z_mean"] and out["z_amp"] == own["z_amp"]
    assert abs(out["z_mean"] - rigid["z_mean"]) > 1e-5
    with pytest.raises(ValueError, match="rigid vehicles"):
        simulate_batch_coupled(susp, [14.0], [MMF], [40.0], 1.0)
