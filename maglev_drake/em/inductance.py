"""Mutual and self inductance of rectangular filament loops in parallel planes.

Geometry (paper frame: x along the track, z DOWN, y lateral). A loop is a rectangle in a plane
``y = const`` with edges along x and z. It is traversed x1→x2 along z = z1, z1→z2 along x = x2,
x2→x1 along z = z2 and z2→z1 along x = x1; two loops with this orientation that face each other
have M > 0.

Neumann's formula for two loops reduces to a sum over pairs of parallel edges (perpendicular
edges contribute nothing). Two parallel straight filaments spanning [a1, a2] and [b1, b2] at
distance d have

    M = mu0/4pi [F(a2-b1) - F(a1-b1) - F(a2-b2) + F(a1-b2)],
    F(u) = u asinh(u/d) - sqrt(u^2 + d^2),   dF/du = asinh(u/d),   dF/dd = -sqrt(u^2+d^2)/d.

Gradients with respect to a rigid translation of the second loop are exact (no finite
differences). Every kernel is pure numpy and broadcasts over any batch shape; it also runs on
object arrays of Drake ``AutoDiffXd`` (no float buffers, no ``math``).

A figure-eight null-flux coil is an upper loop (centre at z = -zc) and a lower loop (centre at
z = +zc) wound in opposition: M_8 = M_upper - M_lower, zero by symmetry for a source centred on
the null plane z = 0.

Self inductance of a rectangle a x b of round wire radius r << a, b (Grover, uniform current):

    L = mu0/pi [a ln(2a/r) + b ln(2b/r) + 2 sqrt(a^2+b^2) - a asinh(a/b) - b asinh(b/a)
                - (2 - 1/4)(a + b)]
"""

from __future__ import annotations

import numpy as np

MU0 = 4e-7 * np.pi
_K = MU0 / (4 * np.pi)
# Distance floor for collinear filaments (coplanar loops: the vertical edges of a figure-eight's
# two loops, the horizontal edges of neighbouring coils); the ln d terms cancel exactly for
# disjoint intervals, so any tiny value works.
_D_COLLINEAR = 1e-12


def _asinh(u):
    if getattr(u, "dtype", None) == object:
        a = np.abs(u)
        mag = np.log(a + np.sqrt(a * a + 1.0))
        sgn = np.vectorize(lambda e: 1.0 if e.value() >= 0 else -1.0, otypes=[float])(u)
        return sgn * mag
    return np.arcsinh(u)


def _F(u, d):
    return u * _asinh(u / d) - np.sqrt(u * u + d * d)


def _G(u, d):
    """dF/dd."""
    return -np.sqrt(u * u + d * d) / d


def filament_mutual(a1, a2, b1, b2, d):
    """Mutual inductance (H) of parallel co-directed filaments [a1, a2], [b1, b2] at distance d."""
    return _K * (_F(a2 - b1, d) - _F(a1 - b1, d) - _F(a2 - b2, d) + _F(a1 - b2, d))


def _filament_terms(a1, a2, b1, b2, d):
    """M, dM/d(shift of b), dM/dd for parallel filaments."""
    m = _K * (_F(a2 - b1, d) - _F(a1 - b1, d) - _F(a2 - b2, d) + _F(a1 - b2, d))
    ds = -_K * (_asinh((a2 - b1) / d) - _asinh((a1 - b1) / d)
                - _asinh((a2 - b2) / d) + _asinh((a1 - b2) / d))
    dd = _K * (_G(a2 - b1, d) - _G(a1 - b1, d) - _G(a2 - b2, d) + _G(a1 - b2, d))
    return m, ds, dd


def rect_mutual(dx, dy, dz, w1, h1, w2, h2, grad=True):
    """Mutual inductance of two parallel-plane rectangles and its gradient.

    Parameters
    ----------
    dx, dy, dz : array_like
        Centre of loop 2 minus centre of loop 1 (m); broadcast together. ``dy`` must be nonzero
        unless the loops' parallel edges never lie on one line.
    w1, h1, w2, h2 : float
        Widths (along x) and heights (along z) of loops 1 and 2 (m).
    grad : bool
        Also return the gradient with respect to the position of loop 2.

    Returns
    -------
    M or (M, dM/dx, dM/dy, dM/dz)
        Arrays of the broadcast shape, in H and H/m.
    """
    dx, dy, dz = np.broadcast_arrays(*(np.asarray(v) for v in (dx, dy, dz)))
    m = dmx = dmy = dmz = 0.0
    # edges along x: loop-1 edges at z = -+h1/2 (signs +,-), loop-2 at dz -+ h2/2
    for s1, z1 in ((1.0, -0.5 * h1), (-1.0, 0.5 * h1)):
        for s2, z2 in ((1.0, -0.5 * h2), (-1.0, 0.5 * h2)):
            ez = dz + z2 - z1
            d = np.sqrt(dy * dy + ez * ez + _D_COLLINEAR**2)
            t, ts, td = _filament_terms(-0.5 * w1, 0.5 * w1, dx - 0.5 * w2, dx + 0.5 * w2, d)
            s = s1 * s2
            m = m + s * t
            if grad:
                dmx = dmx + s * ts
                dmy = dmy + s * td * dy / d
                dmz = dmz + s * td * ez / d
    # edges along z: loop-1 edges at x = +-w1/2 (signs +,-)
    for s1, x1 in ((1.0, 0.5 * w1), (-1.0, -0.5 * w1)):
        for s2, x2 in ((1.0, 0.5 * w2), (-1.0, -0.5 * w2)):
            ex = dx + x2 - x1
            d = np.sqrt(dy * dy + ex * ex + _D_COLLINEAR**2)
            t, ts, td = _filament_terms(-0.5 * h1, 0.5 * h1, dz - 0.5 * h2, dz + 0.5 * h2, d)
            s = s1 * s2
            m = m + s * t
            if grad:
                dmx = dmx + s * td * ex / d
                dmy = dmy + s * td * dy / d
                dmz = dmz + s * ts
    if not grad:
        return m
    return m, dmx, dmy, dmz


def figure8_mutual(dx, dy, dz, scm_w, scm_h, loop_w, loop_h, loop_zc, grad=True):
    """Flux linkage per ampere of a figure-eight coil with a rectangular SCM.

    The coil is centred at the origin; its upper loop is centred at z = -loop_zc and its lower
    loop at z = +loop_zc (z down). The SCM centre is at (dx, dy, dz). Returns
    M_upper - M_lower (and its gradient with respect to the SCM position).
    """
    up = rect_mutual(dx, dy, dz + loop_zc, loop_w, loop_h, scm_w, scm_h, grad)
    lo = rect_mutual(dx, dy, dz - loop_zc, loop_w, loop_h, scm_w, scm_h, grad)
    if not grad:
        return up - lo
    return tuple(u - l for u, l in zip(up, lo))


def rect_self_inductance(w, h, r):
    """Self inductance (H) of a single-turn rectangle w x h of round wire radius r (Grover)."""
    if not (0 < r < 0.5 * min(w, h)):
        raise ValueError(f"wire radius {r} must be in (0, min(w, h)/2) for w={w}, h={h}")
    a, b = w, h
    return MU0 / np.pi * (a * np.log(2 * a / r) + b * np.log(2 * b / r)
                          + 2 * np.hypot(a, b) - a * np.arcsinh(a / b) - b * np.arcsinh(b / a)
                          - 1.75 * (a + b))


def figure8_self_inductance(loop_w, loop_h, loop_zc, r):
    """Self inductance of a figure-eight coil: L_up + L_low - 2 M_ul (loops in opposition)."""
    if 2 * loop_zc - loop_h < 2 * r:
        raise ValueError(f"figure-eight loops {2 * loop_zc - loop_h} m apart: conductors of "
                         f"radius {r} overlap")
    m_ul = rect_mutual(0.0, 0.0, 2 * loop_zc, loop_w, loop_h, loop_w, loop_h, grad=False)
    return 2 * rect_self_inductance(loop_w, loop_h, r) - 2 * float(m_ul)
