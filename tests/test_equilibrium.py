"""Theory equilibrium (paper §3) and the validation statements of the calibrated vehicle."""

import json

import numpy as np
import pytest
from conftest import run_cli
from numpy.testing import assert_allclose

from maglev_drake.em.equilibrium import cubic_equilibrium, equilibria, total_levitation

PAPER_Z0_300 = {13.0: 43.5, 14.0: 41.4, 15.0: 39.8}


def test_cubic_is_exact_for_a_cubic_force():
    z = np.arange(0, 0.101, 0.002)
    a = (-2e7, 1e5, 9e5)
    f = a[0] * z**3 + a[1] * z**2 + a[2] * z
    w = 30e3
    z0, coeffs, zp, why = cubic_equilibrium(z, f, w)
    assert_allclose(coeffs, a, rtol=1e-9)
    assert_allclose(a[0] * z0**3 + a[1] * z0**2 + a[2] * z0, w, rtol=1e-12)
    assert zp[0] < z0 < zp[-1] and why == ""


def test_linear_spring_gives_mg_over_k():
    z = np.arange(0, 0.101, 0.002)
    z0, *_ = cubic_equilibrium(z, 7e5 * z, 2935 * 9.81)
    assert_allclose(z0, 2935 * 9.81 / 7e5, rtol=1e-12)


def test_too_weak_has_no_equilibrium():
    z = np.arange(0, 0.101, 0.002)
    z0, _, _, why = cubic_equilibrium(z, 1e3 * z, 2935 * 9.81)
    assert z0 is None and "never reaches" in why


def test_total_levitation_is_both_sides_upward():
    fz = -np.ones((4, 3))
    assert_allclose(total_levitation(fz), 8.0)


@pytest.fixture(scope="module")
def z0(ref_tables, ref_cfg):
    eqs = equilibria(ref_tables, ref_cfg.vehicle.mass, ref_cfg.vehicle.gravity)
    return {(e.v, e.mmf): e.z0 * 1e3 for e in eqs}


def test_calibrated_z0_at_300kat(z0):
    """The fitted targets: within +-0.5 mm of the paper's 43.5, 41.4, 39.8 mm."""
    for v, target in PAPER_Z0_300.items():
        assert abs(z0[(v, 300.0)] - target) <= 0.5


def test_validation_z0_range_and_trends(z0):
    """Not fitted: all nine z0 within 33-45 mm (paper 34-44), decreasing with v and MMF."""
    vals = np.array([[z0[(v, m)] for m in (300.0, 310.0, 320.0)] for v in (13.0, 14.0, 15.0)])
    assert np.all((vals > 33.0) & (vals < 45.0))
    assert np.all(np.diff(vals, axis=0) < 0)
    assert np.all(np.diff(vals, axis=1) < 0)


def test_rear_scms_carry_more_than_front(ref_tables):
    """Paper §4: the mean forces on SCMs 3, 4 exceed those on 1, 2 (the wake of the front
    bogie's coils has not decayed when the rear bogie arrives, v tau ~ 0.35 m)."""
    m = -ref_tables.fz_mean.sel(z=slice(0.03, 0.05))
    assert bool((m.sel(scm=[3, 4]).sum("scm") > m.sel(scm=[1, 2]).sum("scm")).all())


def test_equilibrium_cli_json():
    r = run_cli("equilibrium", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    rows = out["z0_mm"]
    assert len(rows) == 9
    assert {(r["v_mps"], r["mmf_kat"]) for r in rows} == {
        (v, m) for v in (13.0, 14.0, 15.0) for m in (300.0, 310.0, 320.0)}
    for r in rows:
        if r["mmf_kat"] == 300.0:
            assert abs(r["z0_mm"] - PAPER_Z0_300[r["v_mps"]]) <= 0.5
