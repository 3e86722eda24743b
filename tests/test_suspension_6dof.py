"""The 6-DOF suspended vehicle between both walls (dynamics/suspended_plant_6dof.py,
dynamics/suspended_builder.build_suspended_two_wall_diagram, studies/suspended_run).

Each check against an oracle independent of the code under test:

- masses: the plant's own composite spatial inertia (Drake's ``CalcSpatialInertia`` of body and
  bogies) is the whole vehicle's mass, C.G. and inertia tensor (``vehicle.*``);
- SCM kinematics: at s_b = psi_b = 0 the SCMs move as the rigid body's points
  (:func:`maglev_drake.em.two_side_circuit.scm_kinematics`, a closed form); at any state the
  Jacobian's velocities equal the central difference of the plant's positions along q_dot;
- symmetry: a centred start keeps y, roll and yaw at round-off, and then heave and pitch are
  the 3-DOF suspended run's (the two-wall meshes carry the one-side currents exactly);
- rigid limit: stiff springs give back the rigid 6-DOF run (lateral start, guide wheels);
- the Done-means command of issue 22 with ``--dof 6`` exits 0 with the bogie variables.
"""

import json

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.dynamics.suspended_builder import build_suspended_two_wall_diagram
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.studies.simulate import simulate

from conftest import run_cli

V, MMF = 14.0, 310.0


# pitching bogies (k_pitch: a 13 Hz bogie pitch mode) so that every bogie variable is exercised
SUSP = "[suspension]\nenabled = true\nbogie_pitch = true\nk_pitch = 2.0e5\n"


@pytest.fixture(scope="module")
def cfg():
    return load_config().replace(suspension={"enabled": True, "bogie_pitch": True,
                                             "k_pitch": 2.0e5})


@pytest.fixture(scope="module")
def built(cfg):
    return build_suspended_two_wall_diagram(cfg, V, MMF, n_coils=40)


def _random_state(kin, seed=1):
    s = np.random.default_rng(seed).uniform(-0.05, 0.05, kin.n_state)
    s[3], s[kin.nq + 3] = 2.0, V
    return s


def test_masses_give_back_the_rigid_vehicle(cfg, built):
    diagram, h = built
    plant = h.plant
    ctx = plant.CreateDefaultContext()
    bodies = [h.vehicle.body.index(), *(b.index() for b in h.vehicle.bogies)]
    m_total = plant.CalcSpatialInertia(ctx, plant.world_frame(), bodies)
    veh = cfg.vehicle
    com = m_total.get_com()
    central = m_total.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    # sums of a few kg m^2 terms: round-off 1e-12 relative
    assert m_total.get_mass() == pytest.approx(veh.mass, rel=1e-12)
    np.testing.assert_allclose(com, [0.0, 0.0, -veh.cg_z], atol=1e-12)
    np.testing.assert_allclose(central, np.diag(veh.inertia), rtol=1e-12, atol=1e-9)


def test_scm_kinematics_rigid_at_rest_sliders_and_jacobian(cfg, built):
    from maglev_drake.dynamics.systems.two_side_coil_current_system import paper_pose_twist
    from maglev_drake.em.two_side_circuit import body_points, scm_kinematics

    _, h = built
    kin = h.kinematics
    s = _random_state(kin)
    rigid = s.copy()
    rigid[6:kin.nq] = rigid[kin.nq + 6:] = 0.0     # sliders and bogie pitch at rest
    mo = kin.motion(rigid)
    body = kin.body_state(rigid)
    pos, vel, _ = scm_kinematics(body_points(cfg.vehicle.scm_x, cfg.vehicle.scm_y),
                                 *paper_pose_twist(body))
    # the same rigid motion by two formulas: round-off
    np.testing.assert_allclose(mo.pos, pos, atol=1e-12)
    np.testing.assert_allclose(mo.vel, vel, atol=1e-10)
    # at any state: velocity J v = d pos / dt along q_dot (central difference, h = 1e-6:
    # truncation ~ h^2 |d3 pos| ~ 1e-10 m/s)
    mo = kin.motion(s)
    ctx = h.plant.CreateDefaultContext()
    h.plant.SetPositionsAndVelocities(ctx, s)
    qdot = h.plant.MapVelocityToQDot(ctx, s[kin.nq:])
    step = 1e-6
    plus, minus = s.copy(), s.copy()
    plus[:kin.nq] += step * qdot
    minus[:kin.nq] -= step * qdot
    fd = (kin.motion(plus).pos - kin.motion(minus).pos) / (2 * step)
    np.testing.assert_allclose(mo.vel, fd, atol=1e-7)
    # Q = J^T F is the virtual power: Q . v = sum F_k . v_k (F_x left out), round-off
    f = np.random.default_rng(2).normal(0, 1e4, mo.pos.shape)
    q = kin.generalized_force(mo, f)
    f[..., 0] = 0.0
    assert q @ s[kin.nq:] == pytest.approx(np.sum(f * mo.vel), rel=1e-12)


@pytest.fixture(scope="module")
def centred(cfg):
    return simulate(cfg, "coupled", V, MMF, 40, 0.5, dof=6).dataset


@pytest.mark.slow
def test_symmetric_start_keeps_the_lateral_motion_zero(centred):
    # every lateral force cancels between mirror SCMs: only round-off can drive y, roll, yaw
    for name, tol in (("y", 1e-12), ("roll", 1e-12), ("yaw", 1e-12), ("fy_total", 1e-6)):
        assert np.abs(centred[name].values).max() < tol, name
    assert {"bogie_z", "bogie_pitch", "spring_deflection", "damper_force"} <= set(centred)


@pytest.mark.slow
def test_heave_and_pitch_equal_the_3dof_suspended_run(cfg, centred):
    planar = simulate(cfg, "coupled", V, MMF, 40, 0.5).dataset
    # the same equations in two parametrisations (planar joint chain, floating joint), the same
    # fixed-step integrator; the differences: the one-side model's spline coupling table
    # against the two-wall closed form (forces 1e-7 of their range, measured 1.3e-7 -> 1e-6)
    # and the resampling between steps, quintic for the planar pitch, cubic for the floating
    # joint's (its rate is no plant velocity): pitch 3e-6 of its range (measured) -> 2e-5
    for name, rel in (("z", 1e-7), ("spring_deflection", 1e-7), ("pitch", 2e-5),
                      ("bogie_z", 2e-5), ("bogie_pitch", 2e-5), ("fz_scm", 1e-6)):
        ref = planar[name].values
        np.testing.assert_allclose(centred[name].values, ref, rtol=0, atol=rel * np.ptp(ref),
                                   err_msg=name)


@pytest.mark.slow
def test_stiff_springs_give_back_the_rigid_6dof_run(cfg):
    lateral0 = (1e-3, 0.0, 1e-3)        # 1 mm sway, 1 mrad yaw: the guide wheels' modes
    rigid = simulate(cfg.replace(suspension={"enabled": False}), "coupled", V, MMF, 40, 0.5,
                     dof=6, lateral0=lateral0).dataset
    errors = []
    for k_z in (2e7, 5e7):                              # bogie bounce ~45 and ~70 Hz
        stiff = cfg.replace(suspension={"k_z": k_z, "bogie_pitch": False, "k_y": 0.0,
                                        "k_roll": 0.0,     # bogies laterally locked
                                        "c_z": np.sqrt(k_z * cfg.suspension.bogie_mass)})
        ds = simulate(stiff, "coupled", V, MMF, 40, 0.5, dof=6, lateral0=lateral0).dataset
        assert ds.attrs["status"] == "ok" and ds.sizes["time"] == rigid.sizes["time"]
        errors.append({name: np.abs(ds[name].values - rigid[name].values).max()
                       / np.ptp(rigid[name].values) for name in ("z", "pitch", "y", "roll", "yaw")})
    # within 1 % of the rigid run's excursion at k_z = 5e7 (the 3-DOF rigid limit's tolerance;
    # measured z 0.27 %, pitch 0.38 %, y, roll, yaw <= 0.01 %)
    assert max(errors[1].values()) < 1e-2
    # a compliance: error ~ 1/k, 2.5x stiffer gives ~0.4x (measured 0.43, 0.41; 0.6 the margin)
    assert errors[1]["z"] < 0.6 * errors[0]["z"] and errors[1]["pitch"] < 0.6 * errors[0]["pitch"]


@pytest.mark.slow
def test_done_means_command_6dof(tmp_path):
    import xarray as xr

    path = tmp_path / "SUSP.toml"
    path.write_text("[suspension]\nenabled = true\n")
    r = run_cli("simulate", "--config", path, "--model", "coupled", "--v", "14", "--mmf", "310",
                "--z0-mm", "40", "--duration", "4", "--dof", "6", "--out", tmp_path / "run.nc",
                "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "ok"
    ds = xr.load_dataset(tmp_path / "run.nc")
    assert {"bogie_z", "spring_deflection", "damper_force", "y", "roll", "yaw"} <= set(ds)
    assert ds["bogie_z"].dims == ("time", "bogie") and ds.sizes["bogie"] == 2
    # the springs carry the body's weight on average: 2 % over 4 s of a start transient
    sv = SuspendedVehicle(load_config(path))
    mean = sv.k * ds["spring_deflection"].values.mean(axis=0).sum()
    assert mean == pytest.approx(sv.m_body * sv.g, rel=2e-2)


def test_refusals_of_the_6dof_suspended_vehicle(tmp_path):
    susp = tmp_path / "SUSP.toml"
    susp.write_text(SUSP)
    for extra, option in ((["--quench", "1:0.5"], "--quench"),
                          (["--profile", "0:0,1:14"], "--profile"),
                          (["--damping", "500"], "--damping")):
        r = run_cli("simulate", "--config", susp, "--model", "coupled", "--dof", "6",
                    "--duration", "1", "--out", tmp_path / "run.nc", *extra)
        assert r.returncode == 2
        assert len(r.stderr.strip().splitlines()) == 1 and option in r.stderr


@pytest.mark.slow
def test_stiff_springs_give_back_the_rigid_two_wall_floquet_modes():
    """``modes --dof 6 --model coupled`` of the suspended vehicle: its sway, roll and yaw
    Floquet exponents with stiff springs are the rigid two-wall model's (an independent
    diagram and orbit): 1e-3 relative in f and sigma (measured 1e-5: the bogies are laterally
    rigid, the springs only move the orbit by the compliance)."""
    from maglev_drake.studies.lateral_floquet import two_wall_modes

    base = load_config()
    rigid = {m["name"]: m for m in two_wall_modes(base, 30.0, MMF)["modes"]}
    k_z = 5e7
    stiff = base.replace(suspension={"enabled": True, "k_z": k_z, "k_y": 0.0, "k_roll": 0.0,
                                     "c_z": np.sqrt(k_z * base.suspension.bogie_mass)})
    out = two_wall_modes(stiff, 30.0, MMF)
    assert out["suspended"] and {m["name"] for m in out["modes"]} == {"sway", "roll", "yaw"}
    for m in out["modes"]:
        ref = rigid[m["name"]]
        assert m["f_hz"] == pytest.approx(ref["f_hz"], rel=1e-3), m["name"]
        assert m["sigma_per_s"] == pytest.approx(ref["sigma_per_s"], rel=1e-3), m["name"]
