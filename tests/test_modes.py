"""Trim and heave-pitch modes of the mean-force model: Drake Linearize against hand solutions."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.config import load_config
from maglev_drake.dynamics.mean_levitation import MeanForceCurves
from maglev_drake.studies.modes import hand_modes, linearize_modes, trim

CFG = load_config()
VEH = CFG.vehicle
Z = np.linspace(0.0, 0.1, 51)
K_UNEQUAL = np.array([5.5e4, 5.8e4, 6.4e4, 6.8e4])  # rear stiffer, per SCM per side, N/m


def softening_curves():
    """Unequal springs softening with depth: F = -k z + 1e6 z^3."""
    return MeanForceCurves(Z, -K_UNEQUAL[:, None] * Z + 1e6 * Z**3)


def test_trim_balances_weight_and_pitch_moment():
    curves = softening_curves()
    z, p = trim(CFG, curves)
    zi = z - np.asarray(VEH.scm_x) * np.sin(p)
    f = curves.force(zi)
    weight = VEH.mass * VEH.gravity
    # Paper-frame balances written out independently of the vehicle module; solver tolerance.
    assert_allclose(2 * f.sum(), -weight, rtol=1e-10)
    moment = -2 * np.cos(p) * (np.asarray(VEH.scm_x) * f).sum() - weight * VEH.cg_z * np.sin(p)
    assert_allclose(moment, 0.0, atol=1e-8 * weight)
    assert z > weight / (2 * K_UNEQUAL.sum())  # softening springs sink below the linear trim
    assert p < 0  # stiffer rear SCMs lift the tail: nose down (paper: mean pitch negative)


@pytest.mark.parametrize("cg_z", [-0.118, 0.3])
def test_drake_linearize_equals_hand_eigen_solution(cg_z):
    cfg = CFG.replace(vehicle={"cg_z": cg_z})
    curves = softening_curves()
    table = linearize_modes(cfg, curves)
    # Same model, two independent linearisations (AutoDiff through Drake vs hand K, M).
    assert_allclose([m.freq_hz for m in table.modes], hand_modes(cfg, curves), rtol=1e-6)
    assert table.real_eigenvalues == () and table.lateral_eigenvalues == ()


def test_equal_springs_without_cg_offset_match_analytic_modes():
    k = 6e4
    cfg = CFG.replace(vehicle={"cg_z": 0.0})
    table = linearize_modes(cfg, MeanForceCurves(Z, -k * np.ones((4, 1)) * Z))
    x = np.asarray(VEH.scm_x)
    f_heave = np.sqrt(8 * k / VEH.mass) / (2 * np.pi)
    f_pitch = np.sqrt(2 * k * (x**2).sum() / VEH.inertia[1]) / (2 * np.pi)
    pitch, heave = table.modes  # 1.81 Hz < 2.04 Hz for the paper's vehicle
    assert_allclose([pitch.freq_hz, heave.freq_hz], [f_pitch, f_heave], rtol=1e-9)
    # Conservative springs: no damping (rounding level), decoupled shapes.
    assert_allclose([pitch.damping_ratio, heave.damping_ratio], 0.0, atol=1e-12)
    assert_allclose([heave.heave, heave.pitch], [1.0, 0.0], atol=1e-9)
    assert_allclose([pitch.heave, np.abs(x).max() * pitch.pitch], [0.0, 1.0], atol=1e-9)
    assert_allclose(table.z_eq, VEH.mass * VEH.gravity / (8 * k), rtol=1e-10)
    assert table.pitch_eq == pytest.approx(0.0, abs=1e-12)


def test_6dof_with_stiff_wheels_matches_3dof():
    curves = softening_curves()
    three, six = linearize_modes(CFG, curves, 3), linearize_modes(CFG, curves, 6)
    # Brief: within 1 %; the left-right symmetry decouples the wheels exactly, so much tighter.
    assert_allclose([m.freq_hz for m in six.modes], [m.freq_hz for m in three.modes], rtol=1e-6)
    assert_allclose([six.z_eq, six.pitch_eq], [three.z_eq, three.pitch_eq], rtol=1e-9)
    # y, yaw (wheels) and roll (magnets): three lateral modes, all stable.
    assert len(six.lateral_eigenvalues) == 3
    assert all(e.real <= 1e-9 for e in six.lateral_eigenvalues)


def test_mode_table_dict():
    d = linearize_modes(CFG, softening_curves()).to_dict()
    assert set(d["trim"]) == {"z_eq", "pitch_eq"}
    assert [set(m) for m in d["modes"]] == [{"freq_hz", "damping_ratio", "heave", "pitch",
                                             "eigenvalue_re", "eigenvalue_im"}] * 2
    assert d["modes"][0]["freq_hz"] < d["modes"][1]["freq_hz"]


def test_trim_refuses_weight_beyond_grid():
    weak = MeanForceCurves(Z, -1e3 * np.ones((4, 1)) * Z)  # carries 800 N at most
    with pytest.raises(ValueError, match="cannot carry the weight"):
        trim(CFG, weak)


def test_trim_takes_the_stable_crossing_of_a_peaked_curve():
    a = 1.5e6
    peaked = MeanForceCurves(Z, -a * np.ones((4, 1)) * Z * (0.12 - Z))  # lift peaks at 60 mm
    z, p = trim(CFG, peaked)
    # 8 a z (0.12 - z) = m g has roots 60 -+ 34.7 mm; the shallow one is stable. Quadratic
    # curves are reproduced exactly by the spline: solver tolerance only.
    w = VEH.mass * VEH.gravity
    assert_allclose(z, 0.06 - np.sqrt(0.06**2 - w / (8 * a)), rtol=1e-10)
    assert p == pytest.approx(0.0, abs=1e-12)


SUSP = CFG.replace(suspension={"enabled": True})


def _oracle_modes(cfg, curves):
    """Damped modes (f Hz, zeta) of the moving-frame suspended vehicle on the mean springs:
    numpy mechanics (:class:`SuspendedVehicle`: reduced mass matrix, springs, dampers, lever
    arms) with H_z = diag(k_i) and no current response (the Omega -> 0 limit of the
    stability route), state-space eigenvalues, sorted by frequency."""
    from maglev_drake.dynamics.suspension import SuspendedVehicle
    from maglev_drake.studies.modes import suspended_statics

    sv = SuspendedVehicle(cfg)
    q = suspended_statics(cfg, curves)
    zk = sv.heights(q)
    n_scm = len(zk)
    K = sv.stiffness(q, curves.force(zk), np.diag(curves.stiffness(zk)),
                     np.zeros((n_scm, n_scm)), 0.0).real
    M, C = sv.mass_matrix(q), sv.spring_matrices(q)[1]
    A = np.block([[np.zeros((sv.n, sv.n)), np.eye(sv.n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = sorted((e for e in np.linalg.eigvals(A) if e.imag > 0), key=lambda e: e.imag)
    return np.array([[e.imag / (2 * np.pi), -e.real / abs(e)] for e in lam])


@pytest.mark.parametrize("extra", [{}, {"bogie_pitch": True, "k_pitch": 2e4}])
def test_suspended_modes_equal_moving_frame_mechanics(extra):
    """Drake (MultibodyPlant with bogie sliders, springs, dampers; forces at the SCMs on the
    bogies) against the numpy moving-frame mechanics, bogies pitching with the body or on
    their own. Measured: f 8e-5 relative, zeta 1.8e-4. Tolerances f 5e-4 relative, zeta 5e-4:
    the Drake spring and damper act along the body's z and the slider moves along x with the
    body pitch (6 mrad trim), second-order terms the moving-frame model leaves out."""
    from maglev_drake.studies.modes import suspended_modes

    cfg = SUSP.replace(suspension=extra)
    out = suspended_modes(cfg, softening_curves())
    want = _oracle_modes(cfg, softening_curves())
    got = np.array([[m["freq_hz"], m["damping_ratio"]] for m in out["modes"]])
    n_bogie = len(cfg.suspension.groups)
    assert len(got) == 2 + n_bogie * (2 if extra else 1) == len(want)
    assert_allclose(got[:, 0], want[:, 0], rtol=5e-4)
    assert_allclose(got[:, 1], want[:, 1], atol=5e-4)
    assert {m["name"] for m in out["modes"]} >= {"heave", "pitch", "bogie_1", "bogie_2"}


def test_stiff_suspension_gives_the_rigid_modes():
    """k_z -> 1e9 N/m: the body's heave and pitch return to the rigid vehicle's (the masses
    and inertias add up to the rigid vehicle's, config.body_pitch_inertia) within 0.5 %
    (measured 2.5e-5: the bogie modes sit near 400 Hz, their compliance k_mag / k_z ~ 1e-4);
    the bogie modes move far above."""
    from maglev_drake.studies.modes import suspended_modes

    curves = softening_curves()
    rigid = {m: f for m, f in zip(("pitch", "heave"),
                                  [m.freq_hz for m in linearize_modes(CFG, curves).modes])}
    stiff = suspended_modes(SUSP.replace(suspension={"k_z": 1e9}), curves)["modes"]
    body = {m["name"]: m["freq_hz"] for m in stiff if m["name"] in ("heave", "pitch")}
    for name, f in rigid.items():
        assert abs(body[name] / f - 1) < 0.005, (name, body[name], f)
    assert min(m["freq_hz"] for m in stiff if m["name"].startswith("bogie")) > 100


def test_cli_mean_modes_of_the_suspended_vehicle(tmp_path):
    """``modes`` composes with ``[suspension]`` (3-DOF: body and bogie modes); ``--dof 6``
    refuses in one line naming --dof."""
    import json

    from tests.conftest import run_cli

    path = tmp_path / "SUSP.toml"
    path.write_text("[suspension]\nenabled = true\n")
    r = run_cli("modes", "--config", path, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["suspended"] and [m["name"] for m in out["modes"]].count("heave") == 1
    assert {m["name"] for m in out["modes"]} == {"heave", "pitch", "bogie_1", "bogie_2"}
    r = run_cli("modes", "--dof", "6", "--config", path)
    assert r.returncode == 2 and "--dof" in r.stderr and r.stderr.count("\n") == 1
