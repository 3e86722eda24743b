"""The suspended vehicle in time (studies/suspended_run.py, dynamics/suspended_builder.py).

Physics checks, each against an oracle independent of the suspended diagram:

- static deflection: the start puts each spring at P_b / k (P_b the body weight share of the
  lever rule, two bogies: P_1 = W (X_2 - x_c) / (X_2 - X_1)); over a run the springs' mean
  force carries the body weight, each spring's mean deflection is the moving-frame trim's
  (:func:`maglev_drake.studies.stability.coupled_trim`, an independent route);
- rigid limit: with stiff springs the body follows the rigid run; the difference scales as
  1 / k (a compliance), so it must shrink by ~k_1 / k_2 when k grows;
- energy balance of a profile run with the dampers and springs: residual <= 1e-3 of the
  propulsion work (measured 1e-5);
- the free vibration's decay rates from the time run against the moving-frame ``stability``
  sigma at 14 m/s (10 %, the brief's; measured 0.2 % and 0.4 %);
- the Done-means commands of issue 22 exit 0 (``--dof 6``: tests/test_suspension_6dof.py).
"""

import json

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.studies.simulate import simulate

from conftest import run_cli

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def susp(tmp_path_factory):
    path = tmp_path_factory.mktemp("susp") / "SUSP.toml"
    path.write_text("[suspension]\nenabled = true\n")
    return path


@pytest.fixture(scope="module")
def cfg(susp):
    return load_config(susp)


def _lever_rule(cfg):
    """Body weight share per planar bogie from the body's force and moment balance."""
    sv = SuspendedVehicle(cfg)
    x1, x2 = sv.xb
    w = sv.m_body * cfg.vehicle.gravity
    return np.array([w * (x2 - sv.x_c) / (x2 - x1), w * (sv.x_c - x1) / (x2 - x1)])


def _trim(cfg):
    from maglev_drake.studies.stability import coupled_trim

    return coupled_trim(cfg, V, MMF)


def _trim_mm(cfg):
    return 1e3 * _trim(cfg)["z_m"]


@pytest.mark.slow
def test_static_deflection_of_the_trim(cfg):
    tr = _trim(cfg)
    ds = simulate(cfg, "coupled", V, MMF, 1e3 * tr["z_m"], 2.0,
                  pitch0_mrad=1e3 * tr["pitch_rad"]).dataset
    sv = SuspendedVehicle(cfg)
    p_b = _lever_rule(cfg)
    # the start: each spring at its static deflection P_b / k
    np.testing.assert_allclose(ds["spring_deflection"].values[0], p_b / sv.k, rtol=1e-12)
    mean = ds["spring_deflection"].values.mean(axis=0)
    # together the springs carry the body's weight: 1e-3 (the mean body acceleration over 2 s
    # of its start transient, measured 3e-5)
    assert abs(sv.k * mean.sum() / p_b.sum() - 1) < 1e-3
    # each spring: the moving-frame trim's deflection (the bogies pitch with the body, so the
    # unequal lifts of a bogie's SCMs move load between the springs: +-2.9 mm); 0.5 %
    # (measured 0.1 %: the time run's mean over 2 s includes its start transient)
    np.testing.assert_allclose(mean, tr["deflection_m"], rtol=5e-3)
    assert {"bogie_z", "damper_force", "suspension_damper_power",
            "landing_wheel_load"} <= set(ds.data_vars)


@pytest.mark.slow
def test_rigid_limit(cfg):
    rigid = simulate(cfg.replace(suspension={"enabled": False}), "coupled", V, MMF, 40, 1.0).dataset
    errors = []
    for k_z in (2e7, 5e7):   # bogie bounce ~45 and ~70 Hz; damping ratio ~0.5
        c_z = np.sqrt(k_z * cfg.suspension.bogie_mass)        # damping ratio 1/2
        stiff = cfg.replace(suspension={"k_z": k_z, "c_z": c_z})
        ds = simulate(stiff, "coupled", V, MMF, 40, 1.0).dataset
        errors.append((np.abs(ds.z.values - rigid.z.values).max(),
                       np.abs(ds.pitch.values - rigid.pitch.values).max()))
    dz, dp = errors[-1]
    # within 1 % of the rigid run's excursion at k_z = 5e7 (measured 0.5 %, 0.6 %)
    assert dz < 1e-2 * np.ptp(rigid.z.values)
    assert dp < 1e-2 * np.ptp(rigid.pitch.values)
    # a compliance: error ~ 1/k, so 2.5x stiffer gives ~0.4x (0.6: the margin of the fit)
    assert errors[1][0] < 0.6 * errors[0][0] and errors[1][1] < 0.6 * errors[0][1]


@pytest.mark.slow
def test_free_vibration_decay_matches_stability(cfg):
    from maglev_drake.studies.free_vibration import fit_modes
    from maglev_drake.studies.stability import harmonic_modes

    least = sorted(harmonic_modes(cfg, V, MMF), key=lambda m: -m["sigma_per_s"])[:2]
    # 0.5 mm off the trim: linear (the two modes to 0.5 % of sigma)
    ds = simulate(cfg, "coupled", V, MMF, _trim_mm(cfg) + 0.5, 8.0).dataset
    period = cfg.ground.pitch / V
    tk = np.arange(0.0, 8.0, period)     # once per coil period: no force harmonics
    z = np.interp(tk, ds.time.values, ds.z.values)
    p = np.interp(tk, ds.time.values, ds.pitch.values)
    # order 5: the two least damped pairs and the orbit's constant; skip the bogie modes
    modes, _ = fit_modes(tk, z - z.mean(), p - p.mean(), period, skip=1.5, order=5)
    fitted = sorted(modes, key=lambda m: -m["sigma_per_s"])[:2]
    for a, b in zip(sorted(fitted, key=lambda m: m["f_hz"]),
                    sorted(least, key=lambda m: m["f_hz"])):
        assert abs(a["sigma_per_s"] - b["sigma_per_s"]) <= 0.1 * abs(b["sigma_per_s"])


@pytest.mark.slow
def test_pitching_bogies_energy_balance(cfg):
    """Bogies on their own pitch joints with a pitch spring: the record has their pitch, and the
    balance (pitch springs in the springs' energy) closes to 1e-3 (measured 1.5e-5)."""
    from maglev_drake.speed_profile import SpeedProfile

    c = cfg.replace(suspension={"bogie_pitch": True, "k_pitch": 2e5})
    res = simulate(c, "coupled", 0.0, MMF, None, 3.0,
                   profile=SpeedProfile.parse("profile", "0:0,1:6,2:6,3:0", c))
    ds = res.dataset
    assert ds["bogie_pitch"].dims == ("time", "bogie")
    assert np.ptp(ds["bogie_pitch"].values - ds["pitch"].values[:, None]) > 1e-4  # they pitch
    eb = res.report["energy_balance"]
    assert eb["dampers_j"] > 0 and abs(eb["residual_rel"]) <= 1e-3


@pytest.mark.slow
def test_stroke_check_takes_the_scms_on_their_bogies(cfg):
    """Dropped from -118 mm the bogies land on their wheels while the body sinks on its springs
    (11.6 cm, no bump stops): the SCMs stay inside the coupled stroke (+160 mm), where the body's
    pose alone would put them beyond it (18.4 cm), and the run goes on."""
    res = simulate(cfg, "coupled", V, MMF, -118.0, 1.0)
    ds = res.dataset
    x = np.asarray(cfg.vehicle.scm_x)
    rigid_pose = ds.z.values[:, None] - x * np.sin(ds.pitch.values[:, None])
    assert res.status == "ok"
    assert rigid_pose.max() > 0.16 > ds["bogie_z"].values.max() + 0.01


BASE = ["simulate", "--model", "coupled", "--v", "14", "--mmf", "310", "--z0-mm", "40",
        "--json"]


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["--duration", "1"], ["--duration", "1", "--quench", "1:0.5"],
                                   ["--duration", "1", "--coil-offsets-mm", "1:1"]],
                         ids=["plain", "quench", "offsets"])
def test_done_means_commands(susp, tmp_path, extra):
    import xarray as xr

    r = run_cli(*BASE, "--config", susp, "--out", tmp_path / "run.nc", *extra)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "ok"
    ds = xr.load_dataset(tmp_path / "run.nc")
    assert {"bogie_z", "spring_deflection", "damper_force"} <= set(ds.data_vars)
    assert ds["bogie_z"].dims == ("time", "bogie") and ds.sizes["bogie"] == 2


@pytest.mark.slow
def test_done_means_profile_command_and_energy_balance(susp, tmp_path):
    """A short profile from rest on the wheels (under the bogies) to 13 m/s and back: lift-off,
    landing and the energy balance with the springs and dampers, residual <= 1e-3 of the
    propulsion work (measured 2.9e-5; the reference profile 0:0,6:14,14:14,20:0 gives 4.4e-5 and
    takes ~45 s: it is the issue's command, run by hand, not in the suite)."""
    r = run_cli("simulate", "--config", susp, "--model", "coupled", "--mmf", "310",
                "--profile", "0:0,4:13,6:13,9:0", "--duration", "9",
                "--out", tmp_path / "run.nc", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["liftoff"] is not None and out["landing"] is not None
    eb = out["energy_balance"]
    assert eb["dampers_j"] > 0 and eb["wheels_j"] > 0
    assert abs(eb["residual_rel"]) <= 1e-3


def test_refusals_name_the_option(susp, tmp_path):
    for extra, option in ((["--model", "coupled", "--dof", "6", "--quench", "1:0.5"], "--quench"),
                          (["--model", "coupled", "--damping", "500"], "--damping"),
                          (["--model", "table"], "--model")):
        r = run_cli("simulate", "--config", susp, "--duration", "1", "--out",
                    tmp_path / "run.nc", *extra)
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and option in r.stderr


@pytest.mark.slow
def test_animation_draws_the_bogies(cfg):
    from maglev_drake.output.animation import _scene, static_page

    ds = simulate(cfg, "coupled", V, MMF, 40, 0.2).dataset
    ds.attrs.update(v_mps=V, mmf_kat=MMF)

    def build(meshcat):
        _scene(meshcat, cfg, ds, 50.0, 30.0, 3)
        return [meshcat.HasPath(p) for p in ("/vehicle/bogie_1/scm_left_1",
                                             "/vehicle/bogie_2/scm_right_4",
                                             "/vehicle/bogie_1/wheel_left_1",
                                             "/vehicle/scm_left_1")]

    assert static_page(build)[1] == [True, True, True, False]
