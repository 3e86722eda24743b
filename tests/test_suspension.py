"""Secondary suspension in the moving-frame route (dynamics/suspension.py, studies/stability.py).

Checks: disabled, every other key is ignored (bitwise the rigid numbers); the mass matrix's
kinetic energy of a rigid motion equals the rigid vehicle's; stiff springs give back the rigid
modes (the limit); the trim balances every bogie and the body, each spring carrying its share
of the body's weight; the mode solver returns distinct roots; bad [suspension] values exit 2.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.config import ConfigError
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.studies import stability as st

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def rigid_modes(ref_cfg):
    return st.harmonic_modes(ref_cfg, V, MMF)


def test_disabled_ignores_every_other_key(ref_cfg, rigid_modes):
    """enabled = false: the rigid vehicle exactly (same floating-point numbers)."""
    cfg = ref_cfg.replace(suspension={"k_z": 1.0, "c_z": 9e5, "bogie_mass": 900.0,
                                      "bogie_pitch": False})
    for a, b in zip(st.harmonic_modes(cfg, V, MMF), rigid_modes):
        assert a["f_hz"] == b["f_hz"] and a["sigma_per_s"] == b["sigma_per_s"]


def test_rigid_motion_has_the_rigid_kinetic_energy(ref_cfg):
    """Bogies following the body (z_b = z - X_b sin theta, phi_b = theta): q^T M q equals the
    rigid reduced mass matrix's, at a pitched pose (to rounding: same masses, moved)."""
    cfg = ref_cfg.replace(suspension={"enabled": True, "bogie_pitch": True})
    sv = SuspendedVehicle(cfg)
    theta = 3e-3
    q0 = sv.from_rigid(0.04, theta)
    dq = np.zeros(sv.n)
    dq[0], dq[1] = 0.7, -0.4                                 # body heave and pitch rates
    for b in range(sv.n_bogie):
        dq[sv.iz[b]] = dq[0] - sv.xb[b] * np.cos(theta) * dq[1]
        dq[sv.iphi[b]] = dq[1]
    rigid = np.array([0.7, -0.4])
    assert_allclose(dq @ sv.mass_matrix(q0) @ dq,
                    rigid @ st.mass_matrix(ref_cfg, theta) @ rigid, rtol=1e-12)


def test_stiff_springs_give_the_rigid_modes(ref_cfg, rigid_modes):
    """k_z = 1e10 N/m against a magnetic stiffness ~2e5 N/m per bogie: the compliance shifts
    the modes by ~1e-5 relative (measured: f 4e-6, sigma 2e-5); the bogie modes sit at > 1 kHz."""
    cfg = ref_cfg.replace(suspension={"enabled": True, "k_z": 1e10, "c_z": 0.0,
                                      "bogie_pitch": False})
    modes = st.harmonic_modes(cfg, V, MMF)
    assert len(modes) == 4
    for a, b in zip(modes[:2], rigid_modes):
        assert_allclose(a["f_hz"], b["f_hz"], rtol=1e-4)
        assert_allclose(a["sigma_per_s"], b["sigma_per_s"], rtol=1e-4)
    assert min(m["f_hz"] for m in modes[2:]) > 1e3


def test_trim_balances_body_and_bogies(ref_cfg):
    """Total lift = weight; each spring's load k d is the body weight share of its bogie
    (level body: the two loads balance the body's weight and moment about its C.G.)."""
    cfg = ref_cfg.replace(suspension={"enabled": True})
    tr = st.coupled_trim(cfg, V, MMF)
    assert tr["levitates"]
    veh, sp = cfg.vehicle, cfg.suspension
    assert_allclose(-2 * sum(tr["fz_n"]), veh.mass * veh.gravity, rtol=1e-8)
    sv = SuspendedVehicle(cfg)
    loads = sv.k * np.asarray(tr["deflection_m"])
    assert_allclose(loads.sum(), sv.m_body * veh.gravity, rtol=1e-6)
    # each bogie: its SCMs' lift carries the bogie and its spring load
    fz = np.asarray(tr["fz_n"])
    for b, grp in enumerate(sv.groups):
        assert_allclose(-2 * fz[grp].sum(), sv.m_b * veh.gravity + loads[b], rtol=1e-6)
    assert 0 < max(tr["deflection_m"]) < sp.stroke


def test_modes_are_distinct_and_sorted(ref_cfg):
    cfg = ref_cfg.replace(suspension={"enabled": True, "bogie_pitch": True})
    modes = st.harmonic_modes(cfg, V, MMF)
    om = np.array([complex(*m["omega"]) for m in modes])
    assert len(modes) == 6
    assert np.all(np.diff([m["f_hz"] for m in modes]) >= 0)
    gaps = np.abs(om[:, None] - om[None, :]) + np.eye(len(om))
    assert gaps.min() > 1e-3 * np.abs(om).min()
    # each is a root: det(K(Omega) - Omega^2 M) ~ 0 against det at a nearby Omega
    tr = st.coupled_trim(cfg, V, MMF)
    Kfun, M = st.dynamics_at(cfg, tr)
    for w in om:
        near = abs(np.linalg.det(Kfun(w * 1.01) - (1.01 * w) ** 2 * M))
        assert abs(np.linalg.det(Kfun(w) - w * w * M)) < 1e-6 * near


@pytest.mark.parametrize("changes, key", [
    ({"groups": [[1, 2], [2, 3, 4]]}, "suspension.groups"),
    ({"groups": [[1, 2]]}, "suspension.groups"),
    ({"enabled": True, "bogie_mass": 800.0}, "suspension.bogie_mass"),
    ({"k_z": 0.0}, "suspension.k_z"),
    ({"c_z": -1.0}, "suspension.c_z"),
    ({"stroke": 2.0}, "suspension.stroke"),
    ({"enabled": True, "bogie_inertia": 5e3}, "suspension.bogie_inertia"),
    ({"groups": [[1], [2], [3, 4]], "bogie_pitch": True}, "suspension.groups"),
])
def test_bad_suspension_values_name_the_key(ref_cfg, changes, key):
    with pytest.raises(ConfigError) as e:
        ref_cfg.replace(suspension=changes)
    assert e.value.key == key


def test_bad_suspension_config_exits_2(tmp_path, capsys):
    from maglev_drake.cli import main

    p = tmp_path / "s.toml"
    p.write_text("[suspension]\nenabled = true\nk_z = -5.0\n")
    assert main(["stability", "--config", str(p), "--v", "14"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "suspension.k_z" in err[0]


def test_digest_ignores_a_disabled_suspension(ref_cfg):
    """No result depends on a disabled [suspension]: the digest (sweep and design keys) does
    not either; enabled, every key counts."""
    off = ref_cfg.replace(suspension={"k_z": 3e5})
    assert off.digest() == ref_cfg.digest()
    on = ref_cfg.replace(suspension={"enabled": True})
    assert on.digest() != ref_cfg.digest()
    assert on.replace(suspension={"k_z": 3e5}).digest() != on.digest()


@pytest.mark.parametrize("command", [["simulate", "--duration", "0.1", "--out", "r.nc"],
                                     ["sweep", "--v", "14", "--mmf", "310", "--z0-mm",
                                      "40:40:1", "--out", "o"]])
def test_time_domain_runs_refuse_an_enabled_suspension(tmp_path, capsys, command):
    """simulate and sweep run the suspended vehicle in the coupled model only: with the default
    table model an enabled [suspension] is refused before any work, in one line naming the
    key, not silently ignored."""
    from maglev_drake.cli import main

    p = tmp_path / "s.toml"
    p.write_text("[suspension]\nenabled = true\n")
    *head, out = command
    assert main([*head, str(tmp_path / out), "--config", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "suspension.enabled" in err[0]
