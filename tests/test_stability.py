"""Heave-pitch modes from H(Omega): trim, eigen solution, variants, energy balance, map, CLI."""

import json

import numpy as np
import pytest
from conftest import run_cli
import scipy.linalg
import xarray as xr
from numpy.testing import assert_allclose

from maglev_drake.em.harmonic_response import steady_mean_forces
from maglev_drake.output.plots_stability import plot_stability
from maglev_drake.studies import stability as st
from maglev_drake.studies.modes import trim as paper_trim
from maglev_drake.dynamics.mean_levitation import curves_for

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def trim(ref_cfg):
    return st.coupled_trim(ref_cfg, V, MMF)


def test_coupled_trim_balances_heave_and_pitch(ref_cfg, trim):
    """Forces recomputed at the trim heights balance the weight and the C.G. moment (1e-8 of
    m g asserted); the trim differs from the paper-style uniform-height trim by a few tenths of
    a mm and a few hundredths of a mrad (DESIGN §7), both nose down."""
    veh = ref_cfg.vehicle
    z = np.asarray(trim["z_scm_m"])
    assert_allclose(z, trim["z_m"] - np.asarray(veh.scm_x) * np.sin(trim["pitch_rad"]), rtol=1e-14)
    f = steady_mean_forces(ref_cfg, V, MMF, z)["fz"]
    w = veh.mass * veh.gravity
    p = trim["pitch_rad"]
    assert abs(2 * f.sum() + w) < 1e-8 * w
    assert abs(-2 * np.cos(p) * (np.asarray(veh.scm_x) * f).sum() - w * veh.cg_z * np.sin(p)) \
        < 1e-8 * w
    zp, pp = paper_trim(ref_cfg, curves_for(ref_cfg, V, MMF))
    assert 0.05e-3 < abs(trim["z_m"] - zp) < 1e-3
    assert 0.01e-3 < abs(trim["pitch_rad"] - pp) < 0.2e-3
    assert trim["pitch_rad"] < 0 and pp < 0


def test_modes_against_state_space_eigenvalues(ref_cfg, trim):
    """Without lag K is constant, a skyhook adds C = 2 c B^T B: the nonlinear eigen solution
    must give the eigenvalues of the first-order system [[0, I], [-M^-1 K, -M^-1 C]] (lambda =
    i Omega: sigma = Re lambda, 2 pi f = Im lambda); 1e-9 relative asserted."""
    c = 800.0
    modes = st.modes_at(ref_cfg, trim, c, lag=False)
    p = trim["pitch_rad"]
    M = st.mass_matrix(ref_cfg, p)
    K = st._stiffness(ref_cfg, trim["_op"], p, 0.0).real
    Bz = st.scm_maps(ref_cfg, p)[0]
    C = 2 * c * Bz.T @ Bz
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = scipy.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)]
    got = np.array([md["sigma_per_s"] + 2j * np.pi * md["f_hz"] for md in modes])
    assert_allclose(got, lam, rtol=1e-9)
    assert all(md["sigma_per_s"] < 0 and md["zeta"] > 0 for md in modes)
    for md in modes:  # the shape is a null vector of -Omega^2 M + K(Omega)
        w = complex(*md["omega"])
        q = np.array([complex(*md["shape"]["heave"]), complex(*md["shape"]["pitch"])])
        K_w = K + 1j * w * C
        assert np.linalg.norm((K_w - w * w * M) @ q) < 1e-9 * np.linalg.norm(K) * np.abs(q).max()


def test_growth_has_the_sign_the_energy_balance_gives(ref_cfg, trim):
    """Known sign: the coupled coil-current model in the time domain grows at 14 m/s, 310 kAt
    (envelope +0.17 1/s, README). Both modes must grow here, and the growth must be paid by the
    propulsion: extra propulsion power - extra Joule loss > 0, equal to the power the forces
    feed into the motion (1e-4), and fed / (2 E) within 5 % of sigma (first order in the
    damping; 2 % measured). The wake part feeds, the own currents' part takes energy out."""
    for md in st.modes_at(ref_cfg, trim, surge=False):
        assert md["sigma_per_s"] > 0.05 and md["zeta"] < 0
        e = st.oscillation_energy(ref_cfg, trim, md)
        assert e["fed_balance"] > 0
        assert_allclose(e["fed_balance"], e["fed_force"], rtol=1e-4)
        assert_allclose(e["fed_self"] + e["fed_wake"], e["fed_force"], rtol=1e-9)
        assert e["fed_wake"] > 0 > e["fed_self"]
        assert_allclose(e["sigma_energy"], md["sigma_per_s"], rtol=0.05)


def test_variants(ref_cfg, trim):
    """No lag: conservative (sigma = 0) at the quasi-static frequencies of K(0); no wake: the
    lag of each SCM's own currents damps both modes; the surge of the free x shifts sigma by a
    few per cent only; the paper's quasi-static frequencies lie within 10 %."""
    full = st.modes_at(ref_cfg, trim)
    no_lag = st.modes_at(ref_cfg, trim, lag=False)
    assert all(abs(md["sigma_per_s"]) < 1e-12 for md in no_lag)
    assert_allclose([md["f_hz"] for md in no_lag], st.quasi_static_frequencies(ref_cfg, trim),
                    rtol=1e-10)
    assert all(md["sigma_per_s"] < -0.1 for md in st.modes_at(ref_cfg, trim, wake=False))
    no_surge = st.modes_at(ref_cfg, trim, surge=False)
    for a, b in zip(full, no_surge):
        assert abs(a["sigma_per_s"] - b["sigma_per_s"]) < 0.05 * abs(a["sigma_per_s"])
        assert abs(a["f_hz"] - b["f_hz"]) < 1e-3 * a["f_hz"]
    assert [m["mode"] for m in full] == [1, 2] and full[0]["f_hz"] < full[1]["f_hz"]
    for f, ref in zip([md["f_hz"] for md in full], (2.0, 2.4)):
        assert abs(f - ref) < 0.1 * ref


@pytest.mark.slow
def test_skyhook_damping_and_minimum(ref_cfg):
    """Growth falls monotonically with the skyhook c; the minimum c for zeta >= 2 % over two
    points gives zeta >= 2 % at both and less than 2 % at the worst with 2 N s/m less."""
    sig = [st.harmonic_modes(ref_cfg, 20.0, MMF, c)[0]["sigma_per_s"] for c in (0, 200, 400)]
    assert sig[0] > sig[1] > sig[2]
    r = st.min_damping(ref_cfg, [14.0, 20.0], [MMF])
    c = r["c_ns_per_m"]
    for v in (14.0, 20.0):
        assert min(md["zeta"] for md in st.harmonic_modes(ref_cfg, v, MMF, c)) >= 0.02 - 1e-4
    assert min(md["zeta"] for md in st.harmonic_modes(ref_cfg, r["v_mps"], MMF, c - 2.0)) < 0.02


@pytest.mark.slow
def test_map_onset_and_levitation(ref_cfg, tmp_path):
    """8 m/s cannot carry the weight (marked, not dropped); the levitation speed and the onset
    of mode 1 lie between 8 and 12 m/s, found to 0.05 m/s; the figures are written."""
    ds = st.stability_map(ref_cfg, [8.0, 12.0], [MMF])
    assert ds.levitates.values.tolist() == [[False, True]]
    assert np.isnan(ds.f_hz.sel(v=8.0)).all() and np.isfinite(ds.f_hz.sel(v=12.0)).all()
    cross = st.crossings(ref_cfg, ds)
    lev = [c for c in cross if c["direction"] == "levitates"]
    assert len(lev) == 2 and 8.0 < lev[0]["v_mps"] < 12.0
    on = st.onset(ds, cross)
    v1 = on[0]["v_mps"]
    assert lev[0]["v_mps"] < v1 < 12.0
    for dv in (-0.05, 0.05):  # sigma changes sign across the reported onset
        s = st.harmonic_modes(ref_cfg, v1 + dv, MMF)[0]["sigma_per_s"]
        assert (s > 0) == (dv > 0)
    assert not st.coupled_trim(ref_cfg, 8.0, MMF)["levitates"]
    paths = plot_stability(ds, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)
    json.dumps(st.map_summary(ds, cross), allow_nan=False)


cli = run_cli


@pytest.mark.slow
def test_cli_stability_json_and_out(tmp_path):
    r = cli("stability", "--v", "8,14", "--mmf", "310", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    assert {"modes", "onset", "trim"} <= set(out)
    m14 = [m for m in out["modes"] if m["v_mps"] == 14.0]
    assert [m["mode"] for m in m14] == [1, 2] and m14[0]["f_hz"] < m14[1]["f_hz"]
    assert all(m["sigma_per_s"] > 0 and m["levitates"] for m in m14)
    m8 = [m for m in out["modes"] if m["v_mps"] == 8.0]
    assert all(m["levitates"] is False and m["f_hz"] is None for m in m8)
    assert {"v_mps", "mmf_kat", "z_mm", "pitch_mrad"} <= set(out["trim"][0])
    ds = xr.open_dataset(tmp_path / "stability_H.nc")
    H = ds.H_z_re + 1j * ds.H_z_im
    assert H.sel(v=14.0, mmf=310.0, freq=0.0).shape == (4, 4)
    assert (tmp_path / "stability_map.nc").exists()
    assert (tmp_path / "stability_root_locus.png").exists()


@pytest.mark.parametrize("args, field", [
    (("--v", "0"), "--v"), (("--v", "14", "--mmf", "-3"), "--mmf"),
    (("--v", "14", "--damping", "-1"), "--damping"), (("--v", "20:10:2",), "--v"),
])
def test_cli_stability_bad_input_exits_2(args, field, capsys):
    from maglev_drake.cli import main

    assert main(["stability", *args]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
