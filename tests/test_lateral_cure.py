"""The lateral suspension (``[suspension] k_y, c_y, k_roll, c_roll``) in the 6-DOF routes.

Each check against an oracle independent of the code under test:

- zero lateral springs (the bogies locked in sway and roll) give back today's 6-DOF modes: the
  suspended lateral block's mass, SCM map and geometric stiffness are the rigid block's
  (:func:`lateral_stability.lateral_mass`, ``lateral_map``, ``geometric_stiffness``, written
  independently in closed form), and the modes are :func:`lateral_stability.lateral_modes` and
  :func:`stability.modes_at` at the same trim;
- very stiff lateral springs tend to that locked limit (the error of a series compliance,
  ~ K_body / k);
- Drake's own mass matrix and SCM Jacobians of the 6-DOF plant with the bogies' sway and roll
  joints equal the moving-frame block's (its numpy kinematics);
- three routes agree at one point (14 m/s, 310 kAt, reference suspension, guide wheels): the
  moving frame, Floquet of the suspended two-wall Drake diagram and its free vibration;
- config validation names the key and the allowed range (library and CLI);
- the optimiser's surrogate response is the exact one near the real axis (1 %), its design
  file reads back, and the stored design of ``design --optimize --dof 6`` gives back its stored
  exact result (every mode decays); the report section tabulates the stored designs.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.studies import lateral_stability as ls
from maglev_drake.studies import stability as st

from conftest import run_cli

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def susp():
    return load_config().replace(suspension={"enabled": True})


@pytest.fixture(scope="module")
def locked(susp):
    """The bogies locked in sway and roll: (config, coupled trim, six_dof_modes)."""
    cfg = susp.replace(suspension={"k_y": 0.0, "k_roll": 0.0})
    return cfg, st.coupled_trim(cfg, V, MMF), ls.six_dof_modes(cfg, V, MMF)


def _lateral_numbers(modes):
    return sorted((m["f_hz"], m["sigma_per_s"]) for m in modes)


def test_locked_bogies_give_the_rigid_lateral_block(locked):
    # exact identities (round-off, and the central differences of the Jacobian: ~1e-9)
    cfg, tr, _ = locked
    sl = ls.SuspendedLateral(cfg)
    assert sl.names == ["y", "roll", "yaw"]
    np.testing.assert_allclose(sl.mass_matrix(), ls.lateral_mass(cfg), rtol=0, atol=1e-6)
    np.testing.assert_allclose(sl.scm_map(), ls.lateral_map(cfg), rtol=0, atol=1e-8)
    op = ls.LateralOperating(cfg, V, MMF, tr["z_scm_m"])
    rigid = ls.geometric_stiffness(cfg, op.forces)
    mine = sl.geometric(op.forces)
    # diagonal exact; off the diagonal the closed form (the torque derivative) and the Hessian
    # differ by the pitch moment sum_k X_k F_z,k of these forces (2 walls), which the lateral
    # route's mean forces leave unbalanced by ~0.1 % of the trim's (the Hessian has no roll-yaw
    # term: F_x, the drag, is left out)
    moment = abs(2 * np.dot(cfg.vehicle.scm_x, op.forces[:, 2]))
    scale = np.max(np.abs(rigid))
    assert moment < 2e-3 * scale
    np.testing.assert_allclose(np.diag(mine), np.diag(rigid), rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(mine, rigid, rtol=0, atol=moment + 1e-6 * scale)


def test_zero_lateral_springs_give_back_todays_six_dof_modes(locked):
    cfg, tr, r = locked
    today = ls.lateral_modes(cfg, tr, MMF, V)["modes"]           # the rigid lateral block
    lat = [m for m in r["modes"] if m["name"] in ls.LATERAL]
    assert len(r["modes"]) == st.n_modes(cfg) + 3
    # the symmetrised geometric stiffness (above) moves the roots by < 1e-4 relative
    np.testing.assert_allclose(_lateral_numbers(lat), _lateral_numbers(today), rtol=1e-4)
    vert = st.modes_at(cfg, tr)
    np.testing.assert_allclose(
        _lateral_numbers([m for m in r["modes"] if m["name"] not in ls.LATERAL]),
        _lateral_numbers(vert), rtol=1e-12)


@pytest.mark.slow
def test_stiff_lateral_springs_tend_to_the_locked_bogies(susp, locked):
    stiff = ls.six_dof_modes(susp.replace(suspension={"k_y": 1e11, "k_roll": 1e11}), V, MMF)
    want = {m["name"]: m for m in locked[2]["modes"] if m["name"] in ls.LATERAL}
    got = {m["name"]: m for m in stiff["modes"] if m["name"] in ls.LATERAL}
    assert set(got) == set(want)
    for name, m in want.items():
        # series compliance: the guide wheels' 8e7 N/m and the magnets' ~1e6 N m/rad against
        # 2e11: relative shifts ~1e-3 of the frequency; sigma to 1e-3 of |Omega|
        assert got[name]["f_hz"] == pytest.approx(m["f_hz"], rel=2e-3)
        assert abs(got[name]["sigma_per_s"] - m["sigma_per_s"]) < 2e-3 * 2 * math.pi * m["f_hz"]
    bogie = [m for m in stiff["modes"] if m["name"].startswith("bogie sway")]
    assert len(bogie) == 2 and min(m["f_hz"] for m in bogie) > 500.0   # sqrt(2e11 / 500 kg)


def _drake_lateral(cfg):
    """Drake's mass matrix and left-SCM Jacobians of the lateral coordinates, in paper units."""
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics.suspended_plant_6dof import (SuspendedKinematics6,
                                                            add_suspended_vehicle_6dof)

    plant, handles = add_suspended_vehicle_6dof(DiagramBuilder(), cfg)
    kin = SuspendedKinematics6(cfg)
    kin.bind(plant, handles)
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    # paper (y, phi, psi, u_1, r_1, u_2, r_2) -> Drake v: y_d = -y, w_x = phi, w_z = -psi,
    # the bogie's y slider along the body's y_d (-u), its roll about x (r)
    T = np.zeros((nq, 7))
    T[4, 0], T[0, 1], T[2, 2] = -1.0, 1.0, -1.0
    for b in range(2):
        T[plant.GetJointByName(f"bogie_{b + 1}_y").velocity_start(), 3 + 2 * b] = -1.0
        T[plant.GetJointByName(f"bogie_{b + 1}_roll").velocity_start(), 4 + 2 * b] = 1.0
    M = T.T @ plant.CalcMassMatrix(ctx) @ T
    jac = kin.motion(np.zeros(2 * nq)).jac[:4] @ T                # left SCMs (4, 3, 7)
    return M, jac


def test_drake_plant_has_the_moving_frame_mass_and_kinematics(susp):
    M, jac = _drake_lateral(susp)
    sl = ls.SuspendedLateral(susp)
    assert sl.names == ["y", "roll", "yaw", "bogie_1_y", "bogie_1_roll", "bogie_2_y",
                        "bogie_2_roll"]
    np.testing.assert_allclose(sl.mass_matrix(), M, rtol=0, atol=1e-6 * np.max(M))
    B = sl.scm_map()
    n = len(susp.vehicle.scm_x)
    for c in range(3):
        np.testing.assert_allclose(B[c * n:(c + 1) * n], jac[:, c, :], rtol=0, atol=1e-8)


def _matched(mf, others, omega_p):
    """Each moving-frame root nearest among ``others`` (Floquet: mod i omega_p, either sign)."""
    out = []
    for f, s in mf:
        lam = complex(s, 2 * math.pi * f)
        cands = []
        for g, t in others:
            for mu in (complex(t, 2 * math.pi * g), complex(t, -2 * math.pi * g)):
                k = round((lam - mu).imag / omega_p)
                cands.append(mu + 1j * k * omega_p)
        out.append(min(cands, key=lambda mu: abs(mu - lam)))
    return out


@pytest.mark.slow
def test_three_routes_agree_on_the_suspended_lateral_modes(susp):
    from maglev_drake.studies.lateral_floquet import floquet_lateral, free_vibration_lateral

    mf = ls.six_dof_modes(susp, V, MMF)
    lat = [(m["f_hz"], m["sigma_per_s"]) for m in mf["modes"]
           if not m["name"].startswith(("heave", "pitch", "bogie vertical"))]
    fl = floquet_lateral(susp, V, MMF)
    omega_p = 2 * math.pi * V / susp.ground.pitch
    # Floquet against the moving frame: every lateral mode decaying slower than 40 1/s (the
    # moving frame's single-harmonic response is exact at the Floquet orbit to the coil
    # ripple; measured agreement <= 1 % in |lambda|): 2 % of |lambda|
    near = [x for x in lat if abs(x[1]) < 40.0]
    assert len(near) >= 5
    for (f, s), mu in zip(near, _matched(near, [(m["f_hz"], m["sigma_per_s"])
                                                for m in fl["modes"]], omega_p)):
        lam = complex(s, 2 * math.pi * f)
        assert abs(mu - lam) < 0.02 * abs(lam), (f, s, mu)
    # free vibration (body channels, matrix pencil) against the least damped mode (the body's
    # roll on its springs): sigma to 5 %, f to 2 % (fit over 2.7 s of a mode decaying 2.7 1/s)
    least = max(lat, key=lambda x: x[1])
    fv = free_vibration_lateral(fl, duration=3.0)
    got = min(fv["modes"], key=lambda m: abs(m["f_hz"] - least[0]))
    assert got["f_hz"] == pytest.approx(least[0], rel=0.02)
    assert got["sigma_per_s"] == pytest.approx(least[1], rel=0.05)


@pytest.mark.parametrize("key, value", [("k_y", -1.0), ("c_y", -5.0), ("k_roll", 2e12),
                                        ("c_roll", 2e9)])
def test_lateral_keys_are_validated(key, value):
    with pytest.raises(ConfigError) as e:
        load_config().replace(suspension={"enabled": True, key: value})
    assert e.value.key == f"suspension.{key}"
    assert ">=" in str(e.value) or "<=" in str(e.value)


def test_cli_refuses_a_bad_lateral_key_in_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[suspension]\nenabled = true\nk_roll = -3.0\n")
    r = run_cli("stability", "--dof", "6", "--config", p, "--v", "14", "--json")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "suspension.k_roll" in r.stderr


@pytest.mark.slow
def test_grid_response_matches_the_exact_response_near_the_axis(susp):
    # the optimiser's surrogate: linear in Re Omega between nodes 1 Hz apart, Taylor series
    # off the axis; its error at a weakly damped root (sigma = -2 1/s) is O(h^2 H'') + O(b^3
    # H''') ~ 1e-3 relative; 1 % allowed
    tr = st.coupled_trim(susp, V, MMF)
    op = ls.LateralOperating(susp, V, MMF, tr["z_scm_m"])
    grid = ls.GridResponse(op, 2 * math.pi * 40.0, 41)
    for w in (2 * math.pi * 0.94 + 2.0j, 2 * math.pi * 7.3 + 2.0j, 2 * math.pi * 19.5 - 1.0j):
        exact = op.H(w)
        assert np.linalg.norm(grid.H(w) - exact) < 1e-2 * np.linalg.norm(exact)


@pytest.mark.parametrize("extra, key", [((), "--dof"),
                                        (("--optimize", "--vary", "ground.time_constant=0.01:0.02"),
                                         "--vary")])
def test_design_dof6_refusals_in_one_line(tmp_path, extra, key):
    r = run_cli("design", "--dof", "6", "--out", tmp_path / "d", *extra)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and key in r.stderr


def test_design_overlay_gives_back_the_design(susp, tmp_path):
    from maglev_drake.studies.design import toml_text
    from maglev_drake.studies.optimize import design_overlay

    cfg = susp.replace(suspension={"k_y": 3.3e5, "c_roll": 7.0e3}, guide_wheels={"enabled": False},
                       ground={"cross_connected": True})
    p = tmp_path / "d.toml"
    p.write_text(toml_text(design_overlay(cfg)))
    assert load_config(p) == cfg


STORED = Path(__file__).resolve().parents[1] / "analyses" / "results"


@pytest.mark.slow
def test_stored_guided_design_holds_at_its_worst_speed():
    # the stored design file gives back the stored exact result (the same route, deterministic:
    # 1e-9)
    d = json.loads((STORED / "lateral_design_guided.json").read_text())
    cfg = load_config(STORED / "design_guided.toml")
    rows = [r for r in d["exact"]["rows"] if r["sigma_per_s"] is not None]
    worst = max(rows, key=lambda r: r["sigma_per_s"])
    r = ls.six_dof_modes(cfg, worst["v_mps"], d["mmf_kat"])
    got = max(m["sigma_per_s"] for m in r["modes"] if m["sigma_per_s"] is not None)
    assert got == pytest.approx(worst["sigma_per_s"], rel=1e-9)
    # every resolved mode decays with zeta >= 1 %; what is left is at most a root the route
    # does not resolve (measured: one at 10 m/s), never a direction without static stiffness
    assert got < 0 and d["exact"]["min_zeta"] >= 0.01
    assert all(r["name"] == "unresolved" for r in d["exact"]["no_mode"])


def test_report_section_tabulates_the_stored_designs(tmp_path):
    from maglev_drake.output.report_lateral_cure import lateral_cure_section, load_designs

    designs = load_designs()
    assert set(designs) == {"guided", "cross"}
    res = {}
    lateral_cure_section(load_config(), tmp_path, res, quick=True)
    text = (tmp_path / "report.md").read_text()
    for key, d in designs.items():
        assert f"{d['exact']['worst_sigma_per_s']:+.3f}" in text
        assert res["lateral_cure"][key]["min_zeta"] == d["exact"]["min_zeta"]
    assert designs["guided"]["command"] in text


def test_floquet_check_of_unresolved_roots_is_judged_by_its_worst_mode():
    """The report's Floquet paragraph says "every one decays" only when every stored sigma < 0;
    the stored check of the guided design (10 m/s) is such a case."""
    from maglev_drake.output import report_lateral_cure as rl

    check = rl.load_floquet("guided")
    assert check is not None and all(m["sigma_per_s"] < 0 for r in check["results"]
                                     for m in r["modes"])
    assert "every one decays" in rl.floquet_lines("guided", check)[1]
    grown = {"command": "x", "results": [{"v_mps": 10.0, "modes": [
        {"name": "roll", "sigma_per_s": -1.0}, {"name": "yaw", "sigma_per_s": 0.01}]}]}
    assert "not every one decays (worst sigma +0.010" in rl.floquet_lines("guided", grown)[1]
