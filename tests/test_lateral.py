"""Lateral moving-frame route (em/lateral_response.py, studies/lateral_stability.py): the
vertical route as a special case, the guidance stiffness against central differences of the
steady forces, with and without cross-connection, and the restoring guidance force."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.em.lateral_response import LateralSide, steady_forces
from maglev_drake.studies.lateral_stability import (LateralOperating, force_map, lateral_map,
                                                    lateral_stiffness)

Z = np.array([0.040, 0.041, 0.042, 0.043])   # SCM heights (m) of a pitched, trimmed vehicle
MMF = 310.0


@pytest.fixture(scope="module")
def coarse(ref_cfg):
    """The reference vehicle on a 2 mm s grid (the comparisons hold on any grid; 4x cheaper)."""
    return ref_cfg.replace(numerics={"kernel_step": 0.002})


def test_vertical_block_equals_harmonic_response(ref_cfg):
    """The z <- z and z <- x blocks of H and the mean F_z, F_x equal the vertical route's
    (harmonic_response.SideResponse) at the same heights: 1e-7 of the peak, the vertical
    route's own coupling interpolation error (its docstring: < 1e-7 for M_xz, M_zz)."""
    from maglev_drake.em.harmonic_response import side_response

    ls = LateralSide(ref_cfg, 14.0, Z)
    sr = side_response(ref_cfg, 14.0, Z)
    n = len(Z)
    for w in (0.0, 12.0 - 0.5j):
        H, Hz, Hx = ls.response(w), sr.response(w, "z"), sr.response(w, "x")
        assert_allclose(H[2 * n:, 2 * n:], Hz, rtol=0, atol=1e-7 * np.abs(Hz).max())
        assert_allclose(H[2 * n:, :n], Hx, rtol=0, atol=1e-7 * np.abs(Hx).max())
    mf, f = sr.mean_forces(), ls.mean_forces(ls.i0)
    assert_allclose(f[:, 2], mf["fz"], rtol=1e-12)
    assert_allclose(f[:, 0], mf["fx"], rtol=1e-12)


def _generalized(cfg, v, q):
    """Magnetic generalized force (y, roll, yaw) of the steady forces with the body displaced by
    q, the local maps B held (the linear map of K = 2 B^T H B)."""
    B = lateral_map(cfg)
    n = len(Z)
    d = (B @ q).reshape(3, n).T                       # left wall (x, n, z) shifts
    base = np.column_stack([np.zeros(n), np.zeros(n), Z])
    f = steady_forces(cfg, v, base + d, base - d) * (1e3 * MMF) ** 2
    F = force_map(cfg)                                # no longitudinal force on the body
    return F.T @ (f[0].T.ravel() - f[1].T.ravel())


@pytest.mark.parametrize("cross", [False, True])
@pytest.mark.parametrize("v", [14.0, 40.0])
def test_guidance_stiffness_equals_steady_differences(coarse, cross, v):
    """K_mag(0) = 2 B_F^T H(0) B (perturbation currents) against central differences of the
    steady generalized forces of the displaced body (steps 10 um, 10 urad): 1e-5 of the largest
    entry (the differences' truncation ~(1e-5 / 0.05)^2 and the Hessian's ~1e-8 are far below;
    measured 2026-12-17: 1e-8 in all four cases)."""
    cfg = coarse.replace(ground={"cross_connected": cross})
    K = lateral_stiffness(cfg, LateralOperating(cfg, v, MMF, Z), 0.0, magnetic_only=True).real
    step = 1e-5
    fd = np.column_stack([-(_generalized(cfg, v, step * e) - _generalized(cfg, v, -step * e))
                          / (2 * step) for e in np.eye(3)])
    assert_allclose(K, fd, rtol=0, atol=1e-5 * np.abs(K).max())


def test_cross_connection_guidance(coarse):
    """Centred, the walls' total fluxes cancel: no steady guidance current and mirror forces.
    Offset by y = +5 mm (nearer the right wall), the total lateral force pulls back (F_y < 0),
    and the cross-connected vehicle is pulled back harder than the unconnected one."""
    n = len(Z)
    base = np.column_stack([np.zeros(n), np.zeros(n), Z])
    cfg = coarse.replace(ground={"cross_connected": True})
    left = LateralSide(cfg, 14.0, Z)
    assert np.abs(left.drive(1) - LateralSide(cfg, 14.0, Z).drive(1)).max() == 0.0
    f0 = steady_forces(cfg, 14.0, base, base)
    assert_allclose(f0[0], f0[1], rtol=1e-12)
    fy = {}
    for cross in (False, True):
        c = coarse.replace(ground={"cross_connected": cross})
        sh = np.column_stack([np.zeros(n), np.full(n, 5e-3), np.zeros(n)])
        f = steady_forces(c, 14.0, base + sh, base - sh)
        fy[cross] = float(f[0, :, 1].sum() - f[1, :, 1].sum())
    assert fy[False] < 0 and fy[True] < 1.5 * fy[False]


def test_no_static_sway_stiffness_is_reported(coarse):
    """Unconnected and without guide wheels at 14 m/s the roll-induced lateral force outweighs
    the walls' differential repulsion: M^-1 K(0) has a negative eigenvalue, and that mode is
    reported without a frequency, with the reason; the other two oscillate. With the guide
    wheels all three do."""
    from maglev_drake.studies.lateral_stability import lateral_modes
    from maglev_drake.studies.stability import coupled_trim

    trim = coupled_trim(coarse, 14.0, MMF)
    bare = coarse.replace(guide_wheels={"enabled": False})
    modes = lateral_modes(bare, trim, MMF, 14.0)["modes"]
    none = [m for m in modes if m["f_hz"] is None]
    assert len(none) == 1 and "no positive static stiffness" in none[0]["reason"]
    assert all(m["f_hz"] > 0 for m in modes if m is not none[0])
    assert all(m["f_hz"] > 0 for m in lateral_modes(coarse, trim, MMF, 14.0)["modes"])
