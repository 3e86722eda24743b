"""Steady-state force tables: analytic single-harmonic limit, power balance, periodicity,
null flux, symmetry, convergence, caching and the finite-line transient."""

import numpy as np
import pytest
import xarray as xr
from numpy.testing import assert_allclose

from maglev_drake.em import force_tables as ft
from maglev_drake.em.circuit import coil_parameters, coupling
from maglev_drake.config import ConfigError


def test_single_harmonic_lift_and_drag_match_analytic():
    """M = M0 exp(-kz) cos(kx): <F_lift> = k (I M0 e^-kz)^2/(2L) (wt)^2/(1+(wt)^2), drag/lift = R/(wL)."""
    L, tau, v, I, M0, kz = 1.2e-6, 0.02, 14.0, 3e5, 2e-7, 0.6
    lam = 0.72
    k = 2 * np.pi / lam
    a = 1 / (v * tau)
    h = lam / 4000
    s = np.arange(0, 40 * lam, h)                    # 40 periods: transient e^-a*s gone
    M = M0 * np.exp(-kz) * np.cos(k * s)
    dMx = -k * M0 * np.exp(-kz) * np.sin(k * s)
    dMz = -k * M
    i = ft.relaxation_filter(-I * dMx / L, a, h)
    last = s >= 30 * lam
    lift = np.mean(I * i[last] * dMz[last])
    drag = np.mean(I * i[last] * dMx[last])
    wt = k * v * tau
    expect = k * (I * M0 * np.exp(-kz)) ** 2 / (2 * L) * wt**2 / (1 + wt**2)
    # second-order exact integrator at 4000 samples per period: error ~ (2 pi / 4000)^2 ~ 2e-6
    assert_allclose(lift, expect, rtol=1e-5)           # z down: repulsion is +F_z here
    assert_allclose(drag / lift, -1 / wt, rtol=1e-5)   # R/(omega L) = 1/(omega tau)


def test_relaxation_filter_exact_for_linear_forcing():
    """di/ds = -a i + f with f = c s from i(0) = 0 has i = c (s/a - (1 - e^-as)/a^2)."""
    a, h, c = 3.0, 0.01, 2.0
    s = np.arange(0, 2, h)
    i = ft.relaxation_filter(c * s, a, h)
    assert_allclose(i, c * (s / a - (1 - np.exp(-a * s)) / a**2), atol=1e-13)


@pytest.fixture(scope="module")
def forces14(ref_cfg):
    z = np.array([0.0, 0.02, 0.04, 0.06])
    return z, ft.steady_forces(ref_cfg, 14.0, z)


def test_power_balance(forces14):
    """Steady state: drag power v sum<-F_x> equals the mean Joule loss (R/p) int i^2 ds."""
    z, r = forces14
    drag_power = -14.0 * r["fx"].mean(-1).sum(-1)
    # trapezoid-free Riemann sum of a smooth i^2 on a 0.5 mm grid vs exact filter: ~1e-6
    assert_allclose(drag_power[1:], r["joule"][1:], rtol=1e-5)


def test_null_flux_gives_no_force(forces14):
    """SCM centres on the null plane link no net flux: no current, no force (rounding only)."""
    z, r = forces14
    scale = np.abs(r["fz"][2]).max()
    assert np.abs(r["fz"][0]).max() < 1e-12 * scale
    assert np.abs(r["fx"][0]).max() < 1e-12 * scale


def test_levitation_is_upward_and_grows_with_z(forces14):
    z, r = forces14
    mean = r["fz"].mean(-1)                       # (nz, scm), paper sign: up is negative
    assert np.all(mean[1:] < 0)
    assert np.all(np.diff(mean[1:], axis=0) < 0)  # more lift the lower the SCM sits


def test_periodic_in_pitch(ref_cfg):
    p = ref_cfg.ground.pitch
    x = np.array([0.013, 0.1, 0.25])
    a = ft.steady_forces(ref_cfg, 13.0, [0.04], x)
    b = ft.steady_forces(ref_cfg, 13.0, [0.04], x + 7 * p)
    assert_allclose(b["fz"], a["fz"], rtol=1e-10, atol=1e-12 * np.abs(a["fz"]).max())


def test_left_equals_right(ref_cfg):
    """The right wall is the mirror image y -> -y: M, dM/dx, dM/dz unchanged, dM/dy flips."""
    par = coil_parameters(ref_cfg)
    left = coupling(par, np.linspace(-0.4, 0.4, 9), 0.03)
    mirror = type(par)(**{**par.__dict__, "gap": -par.gap})
    right = coupling(mirror, np.linspace(-0.4, 0.4, 9), 0.03)
    for k in (0, 1, 3):
        assert_allclose(right[k], left[k], rtol=1e-13, atol=1e-20)
    assert_allclose(right[2], -left[2], rtol=1e-13, atol=1e-20)


@pytest.mark.slow
def test_converged_in_grid_and_truncation(ref_cfg, monkeypatch):
    """Halving the kernel step, doubling the x samples or the coil margin leaves the mean put."""
    z = [0.04]
    base = ft.steady_forces(ref_cfg, 14.0, z)["fz"].mean(-1)
    fine = ft.steady_forces(ref_cfg.replace(numerics={"kernel_step": 0.25e-3}), 14.0, z)
    assert_allclose(fine["fz"].mean(-1), base, rtol=1e-5)   # second-order scheme, h^2 ~ 1e-7 m^2
    dense = ft.steady_forces(ref_cfg.replace(numerics={"x_points": 360}), 14.0, z)
    assert_allclose(dense["fz"].mean(-1), base, rtol=1e-6)  # spectral convergence of the mean
    monkeypatch.setattr(ft, "FRONT_MARGIN", 2 * ft.FRONT_MARGIN)
    wide = ft.steady_forces(ref_cfg.replace(numerics={"kernel_span": 7.0}), 14.0, z)
    assert_allclose(wide["fz"].mean(-1), base, rtol=1e-5)  # quadrupole tail, measured 1e-6


def test_line_run_converges_to_steady_state(ref_cfg):
    """Far from the line start the transient has decayed: the finite-line forces equal the
    periodic table; near the start they differ (Fig. 5's start transient)."""
    line = ft.line_forces(ref_cfg.replace(ground={"track_length": 12.0}), 13.0, 300.0,
                          [0.04], x_step=0.02)
    p = ref_cfg.ground.pitch
    x = line.x.values
    far = (x > 6.0) & (x < 8.0)
    steady = ft.steady_forces(ref_cfg, 13.0, [0.04], np.mod(x[far], p))["fz"] * 300e3**2
    # both truncate the coupling tail differently (FRONT_MARGIN): measured 7e-6
    assert_allclose(line.fz.values[:, :, far], steady, rtol=2e-5)
    start = x < x[0] + 0.1
    assert np.abs(line.fz.values[:, :, start] - steady[..., :start.sum()]).max() > 1.0


def test_fourier_decomposition_reconstructs_table(ref_tables):
    t = ref_tables.sel(v=14.0, mmf=310.0).sel(z=0.04, method="nearest")
    x, p = t.x.values, ref_tables.attrs["pitch"]
    n = t.harmonic.values
    rec = t.fz_mean.values[:, None] + np.sum(
        t.fz_amp.values[:, :, None] * np.sin(2 * np.pi * n[None, :, None] * x / p
                                             + t.fz_phase.values[:, :, None]), axis=1)
    # 8 harmonics of a smooth periodic force: the rest is below 1e-3 of the mean
    assert_allclose(rec, t.fz.values, atol=1e-3 * np.abs(t.fz_mean.values).max())


def test_tables_scale_with_mmf_squared(ref_tables):
    a = ref_tables.fz.sel(v=13.0, mmf=300.0)
    b = ref_tables.fz.sel(v=13.0, mmf=320.0)
    assert_allclose(b, a * (320 / 300) ** 2, rtol=1e-12)


def test_cache_roundtrip_and_key(ref_cfg, tmp_path):
    small = ref_cfg.replace(numerics={"speeds": [14.0], "mmfs_kat": [310.0],
                                      "z_grid_mm": [0.0, 10.0, 20.0, 30.0, 40.0]})
    a = ft.load_tables(small, tmp_path)
    files = list(tmp_path.glob("tables-*.nc"))
    assert len(files) == 1
    b = ft.load_tables(small, tmp_path)
    xr.testing.assert_identical(a, b)
    other = small.replace(ground={"time_constant": 0.02})
    assert ft.table_key(other) != ft.table_key(small)
    # what the tables do not depend on does not change the key
    assert ft.table_key(small.replace(vehicle={"mass": 3000.0})) == ft.table_key(small)
    files[0].write_bytes(b"damaged")
    xr.testing.assert_allclose(ft.load_tables(small, tmp_path), a)


def test_table_for_rejects_bad_speed(ref_cfg):
    with pytest.raises(ConfigError, match="v"):
        ft.table_for(ref_cfg, -1.0, 300.0)
    with pytest.raises(ConfigError, match="mmf"):
        ft.table_for(ref_cfg, 14.0, 0.0)
