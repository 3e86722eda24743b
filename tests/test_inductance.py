"""Independent-oracle verification of maglev_drake.em.inductance.

Oracles (none of them uses the closed form under test):

* a brute-force Neumann double integral M = mu0/4pi \\oint\\oint dl1.dl2/|r1 - r2| over the corner
  polylines of the loops, by composite Gauss-Legendre quadrature on every edge pair;
* magpylib's Biot-Savart field of a 1 A polyline, integrated over the other loop's area;
* central finite differences, symmetry/reciprocity of the geometry, Rosa's square-loop formula,
  the geometric-mean-distance (GMD) definition of self inductance, and AutoDiffXd.

Loop orientation (inductance.py docstring): x1 -> x2 along z = z1, then z1 -> z2 along x = x2, ...
i.e. +x then +z (z down), so the right-hand normal is e_x cross e_z = -e_y.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.em import inductance as ind

MU0 = 4e-7 * np.pi  # the module's convention (exact pre-2019 SI value)
K = MU0 / (4 * np.pi)
RNG_SEED = 20230917


# ---------------------------------------------------------------------------------------------
# Oracles
# ---------------------------------------------------------------------------------------------

def corners(centre, w, h):
    """Closed corner polyline (5 x 3) of a loop in the plane y = centre[1], module orientation."""
    cx, cy, cz = centre
    x1, x2, z1, z2 = cx - w / 2, cx + w / 2, cz - h / 2, cz + h / 2
    return np.array([[x1, cy, z1], [x2, cy, z1], [x2, cy, z2], [x1, cy, z2], [x1, cy, z1]])


def _gl_panels(a, b, panel, n):
    """Composite n-point Gauss-Legendre nodes/weights on [a, b] with panels no longer than panel."""
    m = max(1, int(np.ceil((b - a) / panel)))
    t, w = np.polynomial.legendre.leggauss(n)
    e = np.linspace(a, b, m + 1)
    half = 0.5 * (e[1:] - e[:-1])[:, None]
    return (0.5 * (e[:-1] + e[1:])[:, None] + half * t).ravel(), (half * w).ravel()


def neumann(P, Q, panel, n=12):
    """Neumann mutual inductance of polylines P, Q and the sum of |edge-pair terms| (a scale).

    The integrand's nearest complex singularity is at a distance >= the smallest edge-to-edge
    distance d_min; with panels <= d_min the Bernstein-ellipse parameter is >= 2 + sqrt(5), so a
    12-point rule per panel converges to ~(4.2)^-24 ~ 1e-15 relative (checked by refining).
    """
    total = scale = 0.0
    for i in range(len(P) - 1):
        for j in range(len(Q) - 1):
            a, b = P[i + 1] - P[i], Q[j + 1] - Q[j]
            la, lb = np.linalg.norm(a), np.linalg.norm(b)
            cos = a @ b / (la * lb)
            if cos == 0.0:  # perpendicular edges contribute nothing
                continue
            sa, wa = _gl_panels(0.0, 1.0, panel / la, n)
            sb, wb = _gl_panels(0.0, 1.0, panel / lb, n)
            ra = P[i] + sa[:, None] * a
            rb = Q[j] + sb[:, None] * b
            r = np.linalg.norm(ra[:, None, :] - rb[None, :, :], axis=-1)
            v = K * cos * la * lb * np.einsum("i,j,ij->", wa, wb, 1.0 / r)
            total += v
            scale += abs(v)
    return total, scale


def magpylib_flux(P, centre, w, h, panel, n=8):
    """Flux of the 1 A polyline P through the loop (centre, w, h), normal -e_y; in H per A.

    magpylib multiplies by scipy.constants.mu_0 (CODATA, 1.3e-10 below 4 pi 1e-7); the result
    is rescaled to the module's mu0 so that only the geometry is compared.
    """
    magpylib = pytest.importorskip("magpylib")
    from scipy.constants import mu_0

    src = magpylib.current.Polyline(current=1.0, vertices=P)
    cx, cy, cz = centre
    xs, wx = _gl_panels(cx - w / 2, cx + w / 2, panel, n)
    zs, wz = _gl_panels(cz - h / 2, cz + h / 2, panel, n)
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    pts = np.stack([X.ravel(), np.full(X.size, cy), Z.ravel()], axis=-1)
    B = src.getB(pts)
    return float(np.sum(-B[:, 1] * np.outer(wx, wz).ravel())) * (MU0 / mu_0)


def random_geometries(n, dy_range=(0.03, 0.3), seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        w1, h1, w2, h2 = rng.uniform(0.1, 0.6, 4)
        dx, dz = rng.uniform(-0.5, 0.5, 2)
        dy = rng.uniform(*dy_range) * rng.choice([-1.0, 1.0])
        out.append((dx, dy, dz, w1, h1, w2, h2))
    return out


GEOMS = random_geometries(10)


# ---------------------------------------------------------------------------------------------
# 1. Closed form vs Neumann double integral
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(5))
def test_filament_mutual_vs_neumann(seed):
    rng = np.random.default_rng(seed)
    a1, b1 = rng.uniform(-0.5, 0.0, 2)
    a2, b2 = a1 + rng.uniform(0.1, 0.6), b1 + rng.uniform(0.1, 0.6)
    d = rng.uniform(0.03, 0.3)
    P = np.array([[a1, 0, 0], [a2, 0, 0]])
    Q = np.array([[b1, d, 0], [b2, d, 0]])
    expected, _ = neumann(P, Q, panel=d)
    # quadrature converged to ~1e-15; closed form has a 4-term cancellation of O(1) F values
    assert_allclose(ind.filament_mutual(a1, a2, b1, b2, d), expected, rtol=1e-12)
    # anti-parallel second filament: M changes sign exactly
    assert_allclose(-ind.filament_mutual(a1, a2, b1, b2, d), neumann(P, Q[::-1], panel=d)[0],
                    rtol=1e-12)


@pytest.mark.parametrize("geom", GEOMS)
def test_rect_mutual_vs_neumann(geom):
    dx, dy, dz, w1, h1, w2, h2 = geom
    expected, scale = neumann(corners((0, 0, 0), w1, h1), corners((dx, dy, dz), w2, h2),
                              panel=abs(dy) / 2)
    m = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2, grad=False)
    # M is a sum of 8 edge-pair terms that cancel partly (M may be near a sign change), so the
    # error is bounded relative to the sum of |terms|; measured ~1e-16 x scale.
    assert_allclose(m, expected, rtol=1e-12, atol=1e-14 * scale)


# ---------------------------------------------------------------------------------------------
# 2. Closed form vs magpylib flux integral
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("geom", random_geometries(5, dy_range=(0.05, 0.3), seed=7))
def test_rect_mutual_vs_magpylib_flux(geom):
    dx, dy, dz, w1, h1, w2, h2 = geom
    flux = magpylib_flux(corners((0, 0, 0), w1, h1), (dx, dy, dz), w2, h2, panel=abs(dy) / 2)
    m = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2, grad=False)
    # B is analytic on loop 2's plane (|dy| from every wire): 8x8 Gauss per panel <= |dy|/2 gives
    # ~1e-15 (refinement changes it by < 1e-15 of M). M is not near a sign change for these seeds
    # (|M| > 1e-2 x sum of |edge terms|), so cancellation costs < 2 digits: measured <= 3e-14.
    assert_allclose(m, flux, rtol=1e-12)


def test_orientation_facing_loops_positive():
    # coaxial facing loops with the documented orientation: M > 0, and magpylib agrees in sign
    m = ind.rect_mutual(0.0, 0.1, 0.0, 0.4, 0.25, 0.3, 0.2, grad=False)
    assert m > 0
    assert_allclose(m, magpylib_flux(corners((0, 0, 0), 0.4, 0.25), (0, 0.1, 0), 0.3, 0.2, 0.05),
                    rtol=1e-12)  # same quadrature argument as above


# ---------------------------------------------------------------------------------------------
# 3. Exact gradients vs central finite differences
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("geom", GEOMS)
def test_rect_mutual_gradient_vs_finite_differences(geom):
    dx, dy, dz, w1, h1, w2, h2 = geom
    _, gx, gy, gz = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2)
    h = 1e-6
    p = np.array([dx, dy, dz])
    fd = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        mp = ind.rect_mutual(*(p + e), w1, h1, w2, h2, grad=False)
        mm = ind.rect_mutual(*(p - e), w1, h1, w2, h2, grad=False)
        fd.append((mp - mm) / (2 * h))
    g = np.array([gx, gy, gz], dtype=float)
    # central FD error: truncation h^2 M'''/6 ~ (h/|dy|)^2 |grad| <= 1.1e-9 |grad| for |dy| >= 0.03,
    # rounding eps x (sum of |terms| ~ 1e-7 H) / h ~ 2e-17 H/m vs |grad| ~ 1e-8..1e-6 H/m;
    # measured <= 6e-10 x max|grad|.
    assert_allclose(g, fd, rtol=1e-8, atol=1e-8 * np.max(np.abs(g)))


def test_figure8_gradient_vs_finite_differences():
    geo = dict(scm_w=0.4, scm_h=0.25, loop_w=0.3, loop_h=0.2, loop_zc=0.12)
    x = np.array([-0.31, 0.05, 0.2])
    z = np.array([0.04, -0.02, 0.0])
    _, gx, gy, gz = ind.figure8_mutual(x, 0.06, z, **geo)
    h = 1e-6
    fd = [(ind.figure8_mutual(x + h, 0.06, z, grad=False, **geo)
           - ind.figure8_mutual(x - h, 0.06, z, grad=False, **geo)) / (2 * h),
          (ind.figure8_mutual(x, 0.06 + h, z, grad=False, **geo)
           - ind.figure8_mutual(x, 0.06 - h, z, grad=False, **geo)) / (2 * h),
          (ind.figure8_mutual(x, 0.06, z + h, grad=False, **geo)
           - ind.figure8_mutual(x, 0.06, z - h, grad=False, **geo)) / (2 * h)]
    g = np.array([gx, gy, gz])
    scale = np.max(np.abs(g))
    assert_allclose(g, fd, rtol=1e-8, atol=1e-8 * scale)  # as for rect_mutual (|dy| = 0.06)


# ---------------------------------------------------------------------------------------------
# 4. Symmetries
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("geom", GEOMS[:5])
def test_mirror_symmetries(geom):
    dx, dy, dz, w1, h1, w2, h2 = geom
    m = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2, grad=False)
    # mirror x -> -x (or z -> -z, y -> -y) reverses both loops' circulation: M unchanged
    for args in ((-dx, dy, dz), (dx, dy, -dz), (dx, -dy, dz), (-dx, -dy, -dz)):
        # only rounding differs between the mirrored sums: eps x (sum of |terms|) ~ 1e-23 H
        assert_allclose(ind.rect_mutual(*args, w1, h1, w2, h2, grad=False), m,
                        rtol=1e-12, atol=1e-20)


@pytest.mark.parametrize("geom", GEOMS[:5])
def test_reciprocity(geom):
    dx, dy, dz, w1, h1, w2, h2 = geom
    m12, *g12 = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2)
    m21, *g21 = ind.rect_mutual(-dx, -dy, -dz, w2, h2, w1, h1)
    # M_12 = M_21 (Neumann's formula is symmetric); the gradient w.r.t. loop 2's position is
    # minus the gradient w.r.t. loop 1's position; same edge terms summed in another order.
    assert_allclose(m21, m12, rtol=1e-12, atol=1e-20)
    assert_allclose(g21, -np.array(g12), rtol=1e-10, atol=1e-12 * np.max(np.abs(g12)))


F8 = dict(scm_w=0.4, scm_h=0.25, loop_w=0.3, loop_h=0.2, loop_zc=0.12)


def test_figure8_null_on_null_plane():
    dx = np.linspace(-0.6, 0.6, 25)
    for dy in (0.04, 0.06, -0.1):
        m8 = ind.figure8_mutual(dx, dy, 0.0, grad=False, **F8)
        # exact cancellation up to rounding of terms ~1e-7 H: 1e-18 H is 1e-11 of the scale
        assert np.max(np.abs(m8)) < 1e-18


def test_figure8_antisymmetric_in_z():
    dx = np.linspace(-0.6, 0.6, 13)[:, None]
    dz = np.array([0.005, 0.02, 0.05, 0.1])[None, :]
    up = ind.figure8_mutual(dx, 0.06, dz, grad=False, **F8)
    down = ind.figure8_mutual(dx, 0.06, -dz, grad=False, **F8)
    assert np.min(np.abs(up)) > 0
    assert_allclose(down, -up, rtol=1e-12, atol=1e-20)  # rounding only


def test_figure8_dz_gradient_at_null():
    dx = np.array([-0.3, -0.1, 0.0, 0.07, 0.25])
    m8, _, _, g8z = ind.figure8_mutual(dx, 0.06, 0.0, **F8)
    _, _, _, gup = ind.rect_mutual(dx, 0.06, F8["loop_zc"], F8["loop_w"], F8["loop_h"],
                                   F8["scm_w"], F8["scm_h"])
    assert np.all(np.abs(g8z) > 1e-8)  # H/m: the coil is sensitive to heave at the null
    # lower-loop term is the z-mirror of the upper one, so dM8/dz = 2 dM_up/dz (rounding only)
    assert_allclose(g8z, 2 * gup, rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# 5. Self inductance
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("a", [0.1, 0.3, 1.0])
def test_square_self_inductance_rosa(a):
    r = 1e-3 * a
    # Rosa/Grover square of round wire, uniform current (low frequency):
    #   L = 2 mu0 a / pi [ln(a/r) + r/a - 0.524]
    # (the often-quoted -0.774 is the surface-current constant; -0.774 + 1/4 internal = -0.524).
    rosa = 2 * MU0 * a / np.pi * (np.log(a / r) + r / a - 0.524)
    surface = 2 * MU0 * a / np.pi * (np.log(a / r) + r / a - 0.774) + MU0 * 4 * a / (8 * np.pi)
    L = ind.rect_self_inductance(a, a, r)
    # the module drops Rosa's r/a term: relative difference (r/a)/(ln(a/r) - 0.52) = 1.6e-4, plus
    # rounding of the constant 0.524 (1.3e-5 / 6.4)
    assert_allclose(L, rosa, rtol=2e-4)
    assert_allclose(L, surface, rtol=2e-4)


@pytest.mark.parametrize("w, h, r", [(0.3, 0.2, 0.01), (0.25, 0.25, 0.008), (0.5, 0.15, 0.006)])
def test_rect_self_inductance_vs_gmd_neumann(w, h, r):
    # L (uniform current) = mutual inductance of the centre-line loop and a copy displaced by the
    # wire's self-GMD rho = r e^(-1/4). Each of the 4 straight edges then carries an extra
    # mu0 rho / 2pi that Grover's formula drops; after removing that first-order term the
    # remainder is O(mu0 rho^2 / a), i.e. relative <= (rho / min(w, h))^2.
    rho = r * np.exp(-0.25)
    m, _ = neumann(corners((0, 0, 0), w, h), corners((0, rho, 0), w, h), panel=rho)
    expected = m - 4 * MU0 * rho / (2 * np.pi)
    assert_allclose(ind.rect_self_inductance(w, h, r), expected, rtol=(rho / min(w, h)) ** 2)


@pytest.mark.parametrize("loop_w, loop_h, loop_zc", [(0.3, 0.2, 0.12), (0.35, 0.25, 0.14)])
def test_figure8_self_inductance(loop_w, loop_h, loop_zc):
    r = 0.01
    gap = 2 * loop_zc - loop_h  # the two loops' facing horizontal edges are this far apart
    m_ul, scale = neumann(corners((0, 0, -loop_zc), loop_w, loop_h),
                          corners((0, 0, loop_zc), loop_w, loop_h), panel=gap / 2)
    expected = 2 * ind.rect_self_inductance(loop_w, loop_h, r) - 2 * m_ul
    # the closed form puts the collinear vertical edges at a 1e-12 m distance floor; the ln d
    # terms cancel, leaving O(1e-24 m^2 / gap^2) relative, plus rounding of the ~28x larger
    # ln(1/1e-12) terms; measured 8e-15 on M_ul.
    assert_allclose(ind.figure8_self_inductance(loop_w, loop_h, loop_zc, r), expected, rtol=1e-12)
    assert m_ul < 0  # same-sense loops side by side in one plane couple negatively


@pytest.mark.parametrize("dx, dz", [(0.36, 0.0), (-0.36, 0.0), (0.0, 0.24), (0.36, 0.24)])
def test_coplanar_loops_vs_neumann(dx, dz):
    # dy = 0: neighbouring ground loops (dx = pitch) and a figure-eight's two loops (dz = 2 zc)
    # have collinear edges on disjoint intervals, handled with a distance floor in the closed form
    w, h = 0.3, 0.2
    gap = min(abs(dx) - w if dx else np.inf, abs(dz) - h if dz else np.inf)
    expected, scale = neumann(corners((0, 0, 0), w, h), corners((dx, 0, dz), w, h), panel=gap / 2)
    m = ind.rect_mutual(dx, 0.0, dz, w, h, w, h, grad=False)
    # quadrature ~1e-15; the ln(1/floor) ~ 28 terms cost about 1.5 digits of cancellation
    assert_allclose(m, expected, rtol=1e-12, atol=1e-14 * scale)


@pytest.mark.parametrize("floor", [1e-15, 1e-9])
def test_collinear_floor_is_immaterial_for_disjoint_edges(monkeypatch, floor):
    ref = (ind.figure8_self_inductance(0.3, 0.2, 0.12, 0.01),
           ind.rect_mutual(0.36, 0.0, 0.0, 0.3, 0.2, 0.3, 0.2, grad=False))
    monkeypatch.setattr(ind, "_D_COLLINEAR", floor)
    new = (ind.figure8_self_inductance(0.3, 0.2, 0.12, 0.01),
           ind.rect_mutual(0.36, 0.0, 0.0, 0.3, 0.2, 0.3, 0.2, grad=False))
    # ln d terms cancel analytically; the floor enters only as O(floor^2 / gap^2) ~ 1e-15
    assert_allclose(new, ref, rtol=1e-12)


def test_figure8_self_inductance_rejects_overlapping_conductors():
    # loop_zc = loop_h / 2: the two loops share their middle edge; with wire radius r the
    # conductors overlap whenever 2 loop_zc - loop_h < 2 r, so the filament model does not apply
    with pytest.raises(ValueError):
        ind.figure8_self_inductance(0.3, 0.2, 0.1, 0.01)


@pytest.mark.parametrize("r", [0.0, -1e-3, 0.1, 0.2, np.nan])
def test_bad_wire_radius_raises(r):
    with pytest.raises(ValueError):
        ind.rect_self_inductance(0.3, 0.2, r)
    with pytest.raises(ValueError):
        ind.figure8_self_inductance(0.3, 0.2, 0.12, r)


# ---------------------------------------------------------------------------------------------
# 6. AutoDiffXd
# ---------------------------------------------------------------------------------------------

def _ad(values, k, n=3):
    from pydrake.autodiffutils import AutoDiffXd

    seed = np.zeros(n)
    seed[k] = 1.0
    return np.array([AutoDiffXd(float(v), seed) for v in np.ravel(values)], dtype=object)


def _val(a):
    return np.array([e.value() for e in a])


def _der(a, n=3):
    return np.array([e.derivatives() if e.derivatives().size else np.zeros(n) for e in a])


# negative, zero and positive arguments so the hand-written AutoDiff asinh sees every sign branch
AD_X = np.array([-0.47, -0.2, -0.05, 0.0, 0.05, 0.33])
AD_Z = np.array([-0.21, 0.13, -0.02, 0.0, 0.08, -0.4])


def test_rect_mutual_autodiff():
    w1, h1, w2, h2 = 0.3, 0.2, 0.4, 0.25
    dy = np.array([0.06, -0.1, 0.04, 0.08, 0.2, -0.05])
    m, gx, gy, gz = ind.rect_mutual(AD_X, dy, AD_Z, w1, h1, w2, h2)
    ma, *ga = ind.rect_mutual(_ad(AD_X, 0), _ad(dy, 1), _ad(AD_Z, 2), w1, h1, w2, h2)
    scale = 1e-7  # sum of |edge terms|, H
    # same expressions with a different asinh (log form vs numpy arcsinh): a few ulp of the
    # O(1e-7 H) terms, so 1e-14 relative with an absolute floor of 1e-14 x scale
    assert_allclose(_val(ma), m, rtol=1e-14, atol=1e-14 * scale)
    g = np.stack([gx, gy, gz], axis=-1)
    # dual-number derivative of M vs the hand-derived gradient: rounding only
    assert_allclose(_der(ma), g, rtol=1e-12, atol=1e-12 * np.max(np.abs(g)))
    # the returned gradient itself is computable on AutoDiff too and has the float values
    assert_allclose(np.stack([_val(q) for q in ga], -1), g, rtol=1e-13,
                    atol=1e-13 * np.max(np.abs(g)))


def test_figure8_mutual_autodiff():
    m, gx, gy, gz = ind.figure8_mutual(AD_X, 0.06, AD_Z, **F8)
    ma, *_ = ind.figure8_mutual(_ad(AD_X, 0), _ad(np.full(6, 0.06), 1), _ad(AD_Z, 2), **F8)
    assert_allclose(_val(ma), m, rtol=1e-14, atol=1e-21)  # as above; note M8(dz=0) ~ 1e-23
    g = np.stack([gx, gy, gz], axis=-1)
    assert_allclose(_der(ma), g, rtol=1e-12, atol=1e-12 * np.max(np.abs(g)))


def test_autodiff_asinh_negative_arguments():
    from pydrake.autodiffutils import AutoDiffXd

    u = np.array([-30.0, -2.5, -1e-3, 0.0, 1e-3, 2.5, 30.0])
    a = ind._asinh(np.array([AutoDiffXd(v, np.array([1.0])) for v in u], dtype=object))
    # log form loses relative precision for small |u| (log(1 + u)): absolute 1e-16 there
    assert_allclose(_val(a), np.arcsinh(u), rtol=1e-14, atol=1e-16)
    assert_allclose(_der(a, 1)[:, 0], 1 / np.sqrt(1 + u * u), rtol=1e-14)


# ---------------------------------------------------------------------------------------------
# 7. Batch evaluation
# ---------------------------------------------------------------------------------------------

def test_batch_matches_pointwise():
    rng = np.random.default_rng(RNG_SEED + 1)
    dx = rng.uniform(-0.5, 0.5, (5, 7))
    dy = rng.uniform(0.03, 0.3, (5, 1))  # broadcast along the second axis
    dz = rng.uniform(-0.5, 0.5, (5, 7))
    geo = (0.3, 0.2, 0.4, 0.25)
    batch = ind.rect_mutual(dx, dy, dz, *geo)
    assert all(np.shape(b) == (5, 7) for b in batch)
    loop = np.array([[ind.rect_mutual(dx[i, j], dy[i, 0], dz[i, j], *geo) for j in range(7)]
                     for i in range(5)])  # (5, 7, 4)
    # elementwise identical arithmetic; allow SIMD-vs-scalar ulp differences of libm
    assert_allclose(np.moveaxis(np.array(batch), 0, -1), loop, rtol=1e-14, atol=1e-22)
    b8 = ind.figure8_mutual(dx, dy, dz, grad=False, **F8)
    l8 = np.array([[ind.figure8_mutual(dx[i, j], dy[i, 0], dz[i, j], grad=False, **F8)
                    for j in range(7)] for i in range(5)])
    assert_allclose(b8, l8, rtol=1e-14, atol=1e-22)
