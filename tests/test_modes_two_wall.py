"""Modes of the 6-DOF vehicle from both walls (issue 22 item 3).

``modes --dof 6 --model coupled`` runs the Floquet analysis of the two-wall Drake diagram
(:func:`maglev_drake.studies.lateral_floquet.two_wall_modes`); ``stability --dof 6`` runs the
moving-frame quasi-static route (:mod:`maglev_drake.studies.lateral_stability`). The two share
the coupling closed form and the circuit equations, not their solution (one integrates the
nonlinear Drake model over a period, the other solves det(-Omega^2 M + K(Omega)) = 0).
Cross-connected coils without guide wheels: the one-side model has no sway or roll stiffness
there (it ended in a singular matrix), so only the two walls can give these modes.
"""

import json

import pytest

from tests.conftest import run_cli

CROSS = "[ground]\ncross_connected = true\n[guide_wheels]\nenabled = false\n"


@pytest.fixture
def cross_toml(tmp_path):
    path = tmp_path / "CROSS.toml"
    path.write_text(CROSS)
    return path


@pytest.mark.slow
def test_coupled_six_dof_modes_equal_quasi_static(cross_toml):
    """All five modes named once; each frequency within 1 % of ``stability --dof 6``.

    Tolerance: measured 5e-4 relative (sway, 2026-12-22), the three-way lateral test's
    agreement; 1 % is the issue's bound and leaves room for the fixed RK5 step (8 per period)
    and the finite-difference monodromy, far below any physical change (cross-connection
    triples the sway stiffness). The growth rates agree to 5 % or 0.01 1/s as in that test."""
    args = ("--dof", "6", "--v", "30", "--mmf", "310", "--config", cross_toml, "--json")
    fl = run_cli("modes", "--model", "coupled", *args)
    qs = run_cli("stability", *args)
    assert fl.returncode == 0 and qs.returncode == 0, fl.stderr + qs.stderr
    fl_modes = {m["name"]: m for m in json.loads(fl.stdout)["modes"]}
    qs_modes = {m["name"]: m for m in json.loads(qs.stdout)["modes"]}
    assert sorted(fl_modes) == sorted(qs_modes) == ["heave", "pitch", "roll", "sway", "yaw"]
    for name, a in qs_modes.items():
        b = fl_modes[name]
        assert abs(b["f_hz"] / a["f_hz"] - 1) < 0.01, (name, a, b)
        assert abs(b["sigma_per_s"] - a["sigma_per_s"]) < max(0.05 * abs(a["sigma_per_s"]), 0.01)


def test_coupled_six_dof_refuses_skyhook(cross_toml):
    """The two-wall diagram has no skyhook dampers: one line naming --damping, exit 2."""
    r = run_cli("modes", "--model", "coupled", "--dof", "6", "--damping", "100")
    assert r.returncode == 2 and "--damping" in r.stderr and r.stderr.count("\n") == 1


def test_coupled_six_dof_without_levitation():
    """Below the lift-off speed there is no orbit: exit 0, ``levitates`` false, no modes."""
    r = run_cli("modes", "--model", "coupled", "--dof", "6", "--v", "5", "--json")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["levitates"] is False and out["modes"] == []


@pytest.fixture(scope="module")
def cross_mean(ref_cfg):
    """The 6-DOF mean model with both walls, cross-connected, no guide wheels, 30 m/s, 310 kAt."""
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.lateral_stability import two_wall_curves
    from maglev_drake.studies.modes import linearize_modes

    cfg = ref_cfg.replace(ground={"cross_connected": True}, guide_wheels={"enabled": False})
    plain = curves_for(cfg, 30.0, 310.0)
    return cfg, plain, linearize_modes(cfg, two_wall_curves(cfg, 30.0, 310.0, plain), 6)


def test_mean_six_dof_lateral_modes_equal_static_stiffness(cross_mean):
    """Drake ``Linearize`` of the mean diagram against an independent oracle: the moving-frame
    static stiffness K(0) = 2 B_F^T H(0) B + K_geo (lifts, wall repulsion, weight) at the same
    SCM heights and the hand lateral mass matrix, eig(K, M). The Drake side gets K_geo of the
    lifts and the weight from its own world-vertical forces and the roll stiffness of the
    vertical springs from the curves, so this checks the subtraction in ``two_wall_curves`` and
    the paper-to-Drake mapping of the lateral spring. Measured 4e-5 relative; tolerance 2e-4:
    the numpy maps neglect the 1.2 mrad trim pitch (its products with 1e6 N/m stiffnesses)."""
    import numpy as np
    import scipy.linalg

    from maglev_drake.studies.lateral_stability import (geometric_stiffness, lateral_mass,
                                                        static_lateral)

    cfg, _, table = cross_mean
    z_scm = table.z_eq - np.asarray(cfg.vehicle.scm_x) * np.sin(table.pitch_eq)
    K_mag, f_local = static_lateral(cfg, 30.0, 310.0, z_scm)
    w2 = scipy.linalg.eigvals(K_mag + geometric_stiffness(cfg, f_local), lateral_mass(cfg))
    oracle = np.sort(np.sqrt(w2.real)) / (2 * np.pi)
    drake = np.sort([abs(e.imag) / (2 * np.pi) for e in table.lateral_eigenvalues])
    np.testing.assert_allclose(drake, oracle, rtol=2e-4)
    assert sorted(table.lateral_names) == ["roll", "sway", "yaw"]
    assert max(abs(e.real) for e in table.lateral_eigenvalues) < 1e-9   # springs: no damping


def test_mean_six_dof_one_wall_has_no_guidance(cross_mean):
    """Without the walls' lateral spring the mean model has no sway or yaw stiffness (what the
    one-side model gave): only the magnets' roll remains, so the spring is what guides."""
    from maglev_drake.studies.modes import linearize_modes

    cfg, plain, _ = cross_mean
    assert linearize_modes(cfg, plain, 6).lateral_names == ("roll",)


@pytest.mark.slow
def test_mean_six_dof_modes_near_quasi_static(cross_toml):
    """``modes --dof 6`` (mean) against ``stability --dof 6`` (moving frame, quasi-static).

    Measured (2026-12-22): sway -1.3 %, yaw +0.2 %, roll +0.4 %. Tolerance 2 %: the mean
    model's trim is 0.11 mm deeper (the force tables' Fourier mean against the coupled trim),
    and the sway stiffness is the small difference of the sway-roll block (its determinant
    moves 2.7 % with that height); the current lag that the mean model lacks moves them by
    0.1-0.4 % (K(Omega) against K(0) at the coupled trim)."""
    args = ("--dof", "6", "--v", "30", "--mmf", "310", "--config", cross_toml, "--json")
    mean, qs = run_cli("modes", *args), run_cli("stability", *args)
    assert mean.returncode == 0 and qs.returncode == 0, mean.stderr + qs.stderr
    got = {m["name"]: m["freq_hz"] for m in json.loads(mean.stdout)["lateral_modes"]}
    want = {m["name"]: m["f_hz"] for m in json.loads(qs.stdout)["modes"]}
    assert sorted(got) == ["roll", "sway", "yaw"]
    for name, f in got.items():
        assert abs(f / want[name] - 1) < 0.02, (name, f, want[name])


def test_six_dof_time_runs_take_both_walls(cross_mean):
    """The 6-DOF table and mean models of a time run carry the walls' lateral spring: their
    generalized forces at a small sway, roll and yaw (from the symmetric trim) differ from the
    symmetric state's by -K q with K the spring of :func:`two_wall_curves`, the same for both
    models (the vertical tables add the roll stiffness of the per-side heights only, as the
    mean curves do). Sway and yaw are restoring for the cross-connected walls (K_yy, K_psipsi >
    0). Tolerance: the table's roll-dependent height terms, 1e-6 of the force."""
    import numpy as np

    from maglev_drake.dynamics.frames import paper_to_drake
    from maglev_drake.studies.run_loop import build, mean_curves
    from maglev_drake.em.force_tables import table_for
    from maglev_drake.vehicle_model import describe

    cfg = cross_mean[0]
    ds = table_for(cfg, 30.0, 310.0)
    K = mean_curves(describe(cfg, "mean", 6, v=30.0), 310.0, ds).lateral.stiffness
    assert K[0, 0] > 0 and K[2, 2] > 0
    s0 = np.zeros(12)
    s0[5], s0[9] = -0.04, 30.0      # [rpy, xyz, w, v]: paper z = 40 mm, moving at 30 m/s
    dy = 1e-4
    s1 = s0.copy()
    s1[4] = paper_to_drake(np.array([0.0, dy, 0.0]))[1]   # a sway of 0.1 mm
    for force in ("table", "mean"):
        m = build(describe(cfg, force, 6, v=30.0), 310.0, tables=ds)
        lat = m.levitation(np.array([s1]))[1][0] - m.levitation(np.array([s0]))[1][0]
        np.testing.assert_allclose(lat[4], paper_to_drake(np.array([0.0, -K[0, 0] * dy, 0.0]))[1],
                                   rtol=1e-6)
