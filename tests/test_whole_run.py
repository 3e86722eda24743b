"""The whole run: landing wheels as a unilateral contact, the speed profile, lift-off and landing,
and the energy balance (DESIGN §9)."""

import io
import json
import subprocess
import sys
from contextlib import redirect_stderr

import numpy as np
import pytest
import xarray as xr

from maglev_drake.config import ConfigError, load_config
from maglev_drake.dynamics.landing_wheels import (rest_pose, wheel_generalized_force3,
                                                 wheel_loads, wheel_parameters, wheel_tau3)
from maglev_drake.dynamics.planar_body import planar_accelerations
from maglev_drake.dynamics.vehicle import paper_state
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.simulate import simulate
from maglev_drake.studies.whole_run import contact_summary

CFG = load_config(None)
MMF = 310.0


def cli(*args):
    return subprocess.run([sys.executable, "-m", "maglev_drake.cli", *args],
                          capture_output=True, text=True)


def test_compiled_wheels_equal_the_reference():
    """Random poses and rates around the contact height: the numba 3-DOF force equals the numpy
    reference (1e-12 relative: the same arithmetic), and is zero off the track."""
    p = wheel_parameters(CFG)
    rng = np.random.default_rng(1)
    for _ in range(50):
        z, th = rng.uniform(0.08, 0.11), rng.uniform(-0.02, 0.02)
        zd, thd = rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)
        ref = wheel_generalized_force3(p, wheel_loads(p, z, th, zd, thd), th)
        tau = np.empty(3)
        wheel_tau3(p.packed(), paper_state(3, z, th, 0.0, 5.0, zd, thd), tau)
        np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-9)
    assert not wheel_loads(p, 0.05, 0.0, -1.0, 0.0).any()            # gap open: no force
    assert not wheel_loads(p, 0.096, 0.0, -1.0, 0.0).any()           # pulling away: no pull


@pytest.fixture(scope="module")
def resting():
    """At v = 0 (profile 0:0) on asymmetric wheel sets (the loads then differ front to rear and
    the body pitches), released 3 mm above its rest pose: 2 s settles it (the load's error is
    2e-3 at 0.5 s, 3e-5 at 1 s, 2e-6 at 1.5 s, 3e-8 at 2 s: measured)."""
    cfg = CFG.replace(landing_wheels={"x": [1.35, -0.81]})
    prof = SpeedProfile.from_points("p", [(0, 0), (2, 0)], cfg)
    z_rest, th_rest = rest_pose(cfg)
    r = simulate(cfg, "coupled", 1.0, MMF, 1e3 * z_rest - 3.0, 2.0, profile=prof)
    return cfg, r, z_rest, th_rest


def test_static_wheel_loads_carry_the_weight_with_the_pitch_balance(resting):
    """The settled loads sum to m g and balance gravity's moment about the body origin to 1e-6;
    the pose equals the rest pose solved independently (Newton on the statics) and the plant's
    accelerations there are zero. At rest only the settling heave induces currents (motional
    EMF): settled, the magnets carry nothing."""
    cfg, r, z_rest, th_rest = resting
    ds = r.dataset
    veh, p = cfg.vehicle, wheel_parameters(cfg)
    mg = veh.mass * veh.gravity
    z, th = ds.z.values[-1], ds.pitch.values[-1]
    loads = wheel_loads(p, z, th, ds.z_dot.values[-1], ds.pitch_dot.values[-1])
    assert 2 * loads.sum() == pytest.approx(mg, rel=1e-6)
    moment = 2 * np.cos(th) * (p.x @ loads) - mg * veh.cg_z * np.sin(th)
    assert abs(moment) < 1e-6 * mg * np.abs(p.x).max()
    assert loads[0] != pytest.approx(loads[1], rel=0.1)               # really asymmetric
    assert z == pytest.approx(z_rest, abs=1e-9) and th == pytest.approx(th_rest, abs=1e-9)
    tau = wheel_generalized_force3(p, wheel_loads(p, z_rest, th_rest, 0, 0), th_rest)
    acc = planar_accelerations(veh, paper_state(3, z_rest, th_rest), tau)
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    assert np.abs(ds.fz_scm.values[-1]).max() < 1e-6 * mg
    assert r.report["liftoff"] is None and r.report["wheels"]["time_on_wheels_s"] > 1.99


def test_constant_profile_equals_the_constant_speed_run():
    """A constant profile adds a zero feed-forward force: the same run to 1e-9."""
    a = simulate(CFG, "coupled", 14.0, MMF, 40.0, 1.0)
    b = simulate(CFG, "coupled", 14.0, MMF, 40.0, 1.0, profile=SpeedProfile.constant(14.0, 1.0))
    for name in ("z", "pitch", "z_ddot", "fz_scm", "drag"):
        ref = a.dataset[name].values
        np.testing.assert_allclose(b.dataset[name].values, ref, rtol=0,
                                   atol=1e-9 * np.abs(ref).max(), err_msg=name)
    assert np.abs(b.dataset.propulsion_force.values + a.dataset.drag.values).max() < 1e-9 * \
        np.abs(a.dataset.drag.values).max()                         # propulsion balances drag


@pytest.fixture(scope="module")
def accelerating():
    """Levitated at 45 mm, accelerated 10 -> 14 m/s over 2 s, then held 1 s."""
    prof = SpeedProfile.from_points("p", [(0, 10), (2, 14), (3, 14)], CFG)
    return simulate(CFG, "coupled", 10.0, MMF, 45.0, 3.0, profile=prof), prof


def test_energy_balance_closes_to_1e3_of_the_propulsion_work(accelerating):
    """W_prop = Delta(KE + PE) + Joule + Delta E_mag + wheels + rolling, each term from the
    record (trapezoid at 2000 Hz); the kinetic energy gained is a large share (1/2 m (14^2 -
    10^2) = 141 kJ), so a wrong propulsion force would not close."""
    r, prof = accelerating
    b = r.report["energy_balance"]
    assert abs(b["residual_rel"]) < 1e-3
    assert b["delta_kinetic_j"] == pytest.approx(0.5 * CFG.vehicle.mass * (14 ** 2 - 10 ** 2),
                                                 rel=1e-3)
    assert b["delta_kinetic_j"] > 0.1 * b["propulsion_work_j"]


def test_profile_is_followed_and_coils_see_the_real_speed(accelerating):
    """The C.G. moves at v(t) (x prescribed by the feed-forward force; the body origin differs
    by cg_z pitch_dot, mm/s); the drag follows the speed (EDS drag falls with v above its peak)."""
    r, prof = accelerating
    ds = r.dataset
    t = ds.time.values
    v_cg = ds.v.values + CFG.vehicle.cg_z * np.cos(ds.pitch.values) * ds.pitch_dot.values
    np.testing.assert_allclose(v_cg, prof.speed(t), atol=1e-6)
    assert ds.v.values[0] == pytest.approx(10.0) and ds.v.values[-1] == pytest.approx(14.0, abs=1e-2)
    d0, d1 = -ds.drag.values[t < 0.2].mean(), -ds.drag.values[t > 2.8].mean()
    assert d1 < d0


def test_contact_summary_events():
    """Start on the wheels, lift off at 1 s, a bounce at 2 s, land for good at 3 s."""
    t = np.arange(0, 4.0005, 0.001)
    fw = np.where((t <= 1.0) | ((t >= 2.0) & (t <= 2.1)) | (t >= 3.0), 1e4, 0.0)
    ds = xr.Dataset({"wheel_force": ("time", fw), "v": ("time", 5 * t),
                     "z": ("time", 0.05 + 0 * t), "pitch": ("time", 0 * t)},
                    coords={"time": t})
    s = contact_summary(ds)
    assert s["liftoff"] == {"t_s": pytest.approx(1.0), "v_mps": pytest.approx(5.0)}
    assert s["landing"]["t_s"] == pytest.approx(3.0)
    assert s["first_touchdown"]["t_s"] == pytest.approx(2.0) and s["touchdowns"] == 2
    assert len(s["contact_intervals"]) == 3
    assert s["time_on_wheels_s"] == pytest.approx(1.0 + 0.1 + 1.0, abs=5e-3)


@pytest.mark.parametrize("args, match", [
    (("--profile", "0:0,6"), "--profile"),
    (("--profile", "1:0,6:14"), "--profile"),
    (("--profile", "0:0,6:-1"), "--profile"),
    (("--profile", "0:0,5:5,3:5"), "--profile"),
    (("--profile", "0:0,20:25", "--duration", "20"), "--profile"),    # 250 m: off the line
    (("--profile", "0:0,6:14", "--model", "table"), "--profile"),
    (("--z0-mm", "500", "--model", "coupled"), "--z0-mm"),
])
def test_bad_profile_exits_2_with_one_line(args, match):
    from maglev_drake.cli import main

    argv = ["simulate", *(() if "--model" in args else ("--model", "coupled")), *args]
    err = io.StringIO()
    with redirect_stderr(err):
        rc = main(argv)
    lines = err.getvalue().strip().splitlines()
    assert rc == 2 and len(lines) == 1 and match in lines[0], err.getvalue()


def test_profile_config_is_validated():
    with pytest.raises(ConfigError, match="profile.points"):
        CFG.replace(profile={"points": [[0, 0], [0, 5]]})
    with pytest.raises(ConfigError, match="landing_wheels.stiffness"):
        CFG.replace(landing_wheels={"stiffness": 1e9})


@pytest.mark.slow
def test_profile_run_json_reports_liftoff_and_landing_keys():
    r = cli("simulate", "--model", "coupled", "--profile", "0:0,1:2", "--duration", "1",
            "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["liftoff"] is None and out["landing"] is None        # too slow to lift off
    assert out["wheels"]["time_on_wheels_s"] == pytest.approx(1.0, abs=1e-3)
    assert abs(out["energy_balance"]["residual_rel"]) < 1e-3


@pytest.mark.parametrize("dof", [3, 6])
def test_fused_wheels_equal_the_wheel_system(dof):
    """The coil system's fused wheel force (the fast path) and the LandingWheelSystem element
    give the same time derivatives of the whole diagram in contact (1e-12 of their scale)."""
    from maglev_drake.dynamics.builders import build_coupled_diagram

    out = []
    for wheels in (True, "system"):
        diagram, h = build_coupled_diagram(CFG, 5.0, MMF, dof, wheels=wheels, n_coils=40)
        ctx = diagram.CreateDefaultContext()
        h.initialize(ctx, 0.1, 0.004)                  # pressed, pitched
        pctx = h.plant.GetMyMutableContextFromRoot(ctx)
        v = h.plant.GetVelocities(pctx)
        v[1 if dof == 3 else 5] -= 0.2                 # pressing: Drake z (up) falling at 0.2 m/s
        h.plant.SetVelocities(pctx, v)
        out.append(diagram.EvalTimeDerivatives(ctx).CopyToVector())
    assert np.abs(out[0]).max() > 1.0
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12 * np.abs(out[1]).max())


@pytest.mark.slow
def test_animate_profile_shows_the_wheels(tmp_path):
    """animate --profile: the whole run on one page, the landing wheels drawn (red while
    loaded: the run starts on them), true to size by default."""
    page = tmp_path / "run.html"
    r = cli("animate", "--profile", "0:0,1:2", "--duration", "1", "--out", str(page))
    assert r.returncode == 0, r.stderr
    text = page.read_text()
    assert "Landing wheels" in text and "profile 0:0,1:2" in text and "x1;" in text
    r = cli("animate", "--profile", "0:0,1:2", "--model", "table", "--out", str(page))
    assert r.returncode == 2 and "--profile" in r.stderr


def test_whole_run_figure_and_section(accelerating, tmp_path):
    """The report's figure (four panels, PNG written) and the section's lines from a run's
    summary keys."""
    from maglev_drake.output.plots_run import plot_whole_run
    from maglev_drake.output.report_whole_run import section_lines

    r, _ = accelerating
    fig = plot_whole_run(r.dataset, CFG.vehicle.touchdown_z, r.report, tmp_path / "w.png")
    assert len(fig.axes) == 4 and (tmp_path / "w.png").stat().st_size > 10_000
    run = {"mmf_kat": MMF, "profile": "0:10,2:14,3:14", "figure": "w.png", **r.report}
    text = "\n".join(section_lines(run, None))
    assert "lift-off none" in text and "residual" in text and "analyses/bifurcation.py" in text
