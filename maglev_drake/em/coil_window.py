"""Which ground coils an SCM couples with, and that coupling, fast, for the coupled model.

The line of one side has coils at x_j = x_first + j p, j = 0..n-1 (paper axes, x forward). The
figure-eight coupling of SCM k with coil j falls off fast with dx = x_k - x_j beyond the
overlap (about 7e-5 of its peak at |dx| = reach + 1 m for the reference geometry), so SCM k
is coupled with the ``n_slots`` consecutive coils starting at the rearmost one with
dx < reach + margin (:func:`first_slot`). The window is a discrete choice made from float
positions; a coil leaves it where the coupling is negligible, and enters it with no current.
The coupling is tapered to zero over the last ``taper_width`` at both window ends by a
C-infinity step, so that coils enter and leave without a jump in di/dt, force or any of their
derivatives: an error-controlled integrator rejects steps at such jumps (a C2 taper, or none,
roughly doubled the RK5 steps at accuracy 1e-5; bench/bench_coupled.py).

Coupling dM/dx and dM/dz of the window:

* :func:`window_coupling`: the closed form of :mod:`maglev_drake.em.inductance`
  (``circuit.coupling``) regrouped for speed: the edge-pair sums of both rectangles of a
  figure-eight are one broadcast over all 32 terms (the distance of the horizontal edges
  depends only on the SCM height, the abscissa of the vertical edges only on dx), and
  asinh(u/d) is sign(u) ln((|u| + r)/d) with r = sqrt(u^2 + d^2), which the other half of the
  gradient needs anyway. Float only; equal to ``circuit.coupling`` to 1e-12.
* :class:`CouplingTable`: a bicubic spline (C2) interpolation of the same, and of M itself
  (the transformer EMF of changing SCM currents needs it), on a fine (dx, z) grid, a few
  numpy calls per evaluation instead of ~30 on 1000-element arrays; the coupled model's
  derivative uses it (error < 1e-5 of the peak, tested; typically 1e-7). With vertical coil
  offsets every slot has its own height (:meth:`CouplingTable.per_slot`).

Stroke (:func:`stroke`): the table covers SCM heights :data:`COUPLING_Z_RANGE` = -120..+160 mm
(paper z, down; the null plane at 0), the whole stroke of the reference vehicle: above the null
plane, where M_8 = M_upper - M_lower (odd in z for equal loops) changes sign and the steady
force pushes the SCM down, and below it down to the landing wheels (``vehicle.touchdown_z``,
95 mm) and past them by the tyre deflection and the pitch. The closed form holds at any height;
the coupled model's natural limit is geometric, the SCM centre leaving the coil wall at
+-(loop_zc + loop_h / 2) (+-220 mm for the reference: wider than the table, so the table's
range is the edge a coupled run stops at, status ``out_of_range``). The on-disk cache key
(:meth:`CouplingTable.cached`) holds the z range and a format version.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maglev_drake.em.circuit import CoilParameters
from maglev_drake.em.inductance import MU0

_K = MU0 / (4 * np.pi)
# filament endpoint combinations (a2-b1, a1-b1, a2-b2, a1-b2) of _filament_terms: weights
_Q = np.array([1.0, -1.0, -1.0, 1.0])
# SCM heights (m, paper z down) the coupling table covers: the coupled model's stroke
COUPLING_Z_RANGE = (-0.12, 0.16)
# version of the cached table's layout and extent (part of its cache key)
TABLE_FORMAT = 2


@dataclass(frozen=True)
class CoilLine:
    """Coils of one side at ``x_first + j * pitch``, ``j = 0, ..., n_coils - 1`` (m)."""

    x_first: float
    pitch: float
    n_coils: int

    def positions(self) -> np.ndarray:
        return self.x_first + self.pitch * np.arange(self.n_coils)


def window_slots(par: CoilParameters, margin: float) -> int:
    """Coils per SCM: every coil with |dx| < reach + margin fits in this many slots."""
    return int(np.floor(2 * (par.reach + margin) / par.pitch)) + 1


def first_slot(line: CoilLine, x_scm: float, cut: float):
    """Index j0 of the rearmost coil with x_scm - x_j < cut, and delta = x_scm - x_j0 (floats).

    The SCM's window is coils j0 .. j0 + n_slots - 1, at dx = delta - m pitch; j0 may lie
    outside the line (the caller masks such slots).
    """
    j0 = math.ceil((x_scm - cut - line.x_first) / line.pitch)
    return j0, x_scm - line.x_first - line.pitch * j0


def stroke(par: CoilParameters) -> tuple[float, float]:
    """SCM heights (m, paper z down) the coupled model holds: :data:`COUPLING_Z_RANGE` within the
    coil wall's geometric limit +-(loop_zc + loop_h / 2) (the SCM centre on the wall's outer
    edge)."""
    wall = par.loop_zc + 0.5 * par.loop_h
    return max(COUPLING_Z_RANGE[0], -wall), min(COUPLING_Z_RANGE[1], wall)


@dataclass(frozen=True)
class _Terms:
    """Constant offsets and weights of the regrouped edge-pair sums (32 = 8 edge pairs x 4
    filament endpoint combinations, edge pairs of both loops of the figure-eight)."""

    gap2: float
    cx: np.ndarray      # (32,) u = cx - dx, horizontal edges
    oz: np.ndarray      # (32,) ez = z + oz, their height offset
    wx: np.ndarray      # (32,) their weights (loop sign x pair sign x endpoint weight)
    cz: np.ndarray      # (32,) u = cz - z, vertical edges
    ox: np.ndarray      # (32,) ex = dx + ox, their lateral offset
    wz: np.ndarray      # (32,) their weights


def coupling_terms(par: CoilParameters) -> _Terms:
    """Precompute the constant part of :func:`window_coupling` for one geometry."""
    w1, h1, w2, h2, zc = par.loop_w, par.loop_h, par.scm_w, par.scm_h, par.loop_zc
    loops = ((1.0, zc), (-1.0, -zc))            # upper loop: coil-to-SCM dz = z + zc, sign +
    ends_x = np.array([0.5 * (w1 + w2), 0.5 * (w2 - w1), 0.5 * (w1 - w2), -0.5 * (w1 + w2)])
    ends_z = np.array([0.5 * (h1 + h2), 0.5 * (h2 - h1), 0.5 * (h1 - h2), -0.5 * (h1 + h2)])
    pairs_h = [(s1 * s2, z2 - z1) for s1, z1 in ((1.0, -0.5 * h1), (-1.0, 0.5 * h1))
               for s2, z2 in ((1.0, -0.5 * h2), (-1.0, 0.5 * h2))]
    pairs_v = [(s1 * s2, x2 - x1) for s1, x1 in ((1.0, 0.5 * w1), (-1.0, -0.5 * w1))
               for s2, x2 in ((1.0, 0.5 * w2), (-1.0, -0.5 * w2))]
    cx, oz, wx, cz, ox, wz = ([] for _ in range(6))
    for sl, o in loops:
        for (s, e), (sv, ev) in zip(pairs_h, pairs_v):
            for c, cv, q in zip(ends_x, ends_z, _Q):
                cx.append(c), oz.append(o + e), wx.append(sl * s * q)
                cz.append(cv - o), ox.append(ev), wz.append(sl * sv * q)
    a = np.asarray
    return _Terms(par.gap ** 2, a(cx), a(oz), a(wx), a(cz), a(ox), a(wz))


def _asinh_terms(u, r, d):
    """asinh(u/d) given r = sqrt(u^2 + d^2), without cancellation for u < 0."""
    return np.copysign(np.log((np.abs(u) + r) / d), u)


def window_coupling(t: _Terms, turns: int, dx: np.ndarray, z: np.ndarray, mutual=False,
                    hessian=False):
    """dM/dx and dM/dz (H/m) of figure-eight coils with SCMs, same as ``circuit.coupling``;
    with ``mutual`` also M itself (H per SCM ampere), from the same terms:
    M = K turns (sum_h w F(u, d) + sum_v w F(u, d)), F(u, d) = u asinh(u/d) - sqrt(u^2 + d^2);
    with ``hessian`` then the second derivatives d2M/dx2, d2M/dxdz, d2M/dz2.

    Parameters
    ----------
    t : from :func:`coupling_terms`
    turns : coil turns (``CoilParameters.turns``)
    dx : (n_scm, n_slots) x_scm - x_coil (m)
    z : (n_scm,) SCM heights (paper, down, m)
    mutual : also return M (H per SCM ampere)
    hessian : also return d2M/dx2, d2M/dxdz, d2M/dz2 (H/m^2), exact: with F(u, d) the
        filament term, r = sqrt(u^2 + d^2), d^2 = gap^2 + e^2 (e the offset that moves),
        d/du asinh(u/d) = 1/r and d/de (-r e/d^2) = -e^2/(r d^2) - r/d^2 + 2 r e^2/d^4.

    Returns
    -------
    (dM/dx, dM/dz), then M with ``mutual``, then d2M/dx2, d2M/dxdz, d2M/dz2 with ``hessian``,
    each shaped like ``dx``.
    """
    k = -_K * turns
    dx3 = dx[..., None]
    # horizontal edges: distance per (SCM, term), abscissa per (SCM, slot, term)
    ez = z[:, None] + t.oz                                  # (n, 32)
    d2 = t.gap2 + ez * ez
    u = t.cx - dx3                                          # (n, m, 32)
    r = np.sqrt(u * u + d2[:, None, :])
    ash = _asinh_terms(u, r, np.sqrt(d2)[:, None, :])
    dMx = ash @ (k * t.wx)
    dMz = (r @ (k * t.wx * ez / d2)[..., None])[..., 0]
    # vertical edges: abscissa per (SCM, term), distance per (SCM, slot, term)
    uz = (t.cz - z[:, None])[:, None, :]                    # (n, 1, 32)
    ex = dx3 + t.ox                                         # (n, m, 32)
    d2v = t.gap2 + ex * ex
    rv = np.sqrt(uz * uz + d2v)
    ashv = _asinh_terms(uz, rv, np.sqrt(d2v))
    dMz += ashv @ (k * t.wz)
    dMx += (rv * ex / d2v) @ (k * t.wz)
    out = (dMx, dMz)
    if mutual:
        out += (-((u * ash - r) @ (k * t.wx) + (uz * ashv - rv) @ (k * t.wz)),)
    if not hessian:
        return out
    ir, irv = 1.0 / r, 1.0 / rv
    ezn = (ez * ez / d2)[:, None, :]                        # e^2 / d^2 of the horizontal edges
    exn = ex * ex / d2v
    dMxx = -(ir @ (k * t.wx)) + ((rv * (1.0 - 2.0 * exn) + ex * ex * irv) / d2v) @ (k * t.wz)
    dMxz = -((u * ir) @ (k * t.wx * ez / d2)[..., None])[..., 0] \
        - ((uz * ex * irv) / d2v) @ (k * t.wz)
    dMzz = (((r * (1.0 - 2.0 * ezn) + ez[:, None, :] ** 2 * ir) / d2[:, None, :])
            @ (k * t.wx)) - irv @ (k * t.wz)
    return out + (dMxx, dMxz, dMzz)


def _bspline(t: float):
    """Uniform cubic B-spline weights of the stencil (-1, 0, 1, 2) at fraction t in [0, 1)."""
    t2 = t * t
    t3 = t2 * t
    u = 1.0 - t
    return (u * u * u / 6.0, (3 * t3 - 6 * t2 + 4) / 6.0, (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0,
            t3 / 6.0)


class CouplingTable:
    """dM/dx, dM/dz of the window, interpolated (bicubic spline, C2) from a fine grid.

    Values are tapered (:meth:`taper`). The grid steps are ``pitch / steps_per_pitch`` along
    dx, so that the n_slots coils of one SCM (dx = delta - m p) share their interpolation
    weights, and ``hz`` along z over
    ``z_range`` (default :func:`stroke`). Heights outside it fall back to :func:`window_coupling` (exact). The
    interpolation error is below 1e-5 of the peak coupling for the default steps (tested).

    Parameters
    ----------
    par : CoilParameters
    cut : float
        Slot 0 of each SCM has dx in (cut - pitch, cut] (:func:`window`).
    n_slots : int
    """

    def __init__(self, par: CoilParameters, cut: float, n_slots: int, taper_width=0.5,
                 steps_per_pitch=360, hz=1e-3, z_range=None, table=None):
        self.par, self.n_slots, self.cut, self.taper_width = par, n_slots, cut, taper_width
        z_range = stroke(par) if z_range is None else z_range
        self.z_range = (float(z_range[0]), float(z_range[1]))
        self.terms = coupling_terms(par)
        self.hx = par.pitch / steps_per_pitch
        self.step = steps_per_pitch
        self.x0 = cut - n_slots * par.pitch - 3 * self.hx
        nx = n_slots * steps_per_pitch + 7
        self.z0, self.hz = z_range[0] - hz, hz
        nz = int(round((z_range[1] - z_range[0]) / hz)) + 3
        self.nz, self.z_max_index = nz, nz - 3
        if table is None:
            table = self._build(nx, nz)
        elif table.shape != (nx * nz, 3):
            raise ValueError(f"table of shape {table.shape}, expected {(nx * nz, 3)}")
        self.table = table
        a, b = np.meshgrid(np.arange(4) - 1, np.arange(4) - 1, indexing="ij")
        # flat table index of (slot, stencil point) relative to slot 0's base point
        self.offsets = np.add.outer(-steps_per_pitch * nz * np.arange(n_slots),
                                    (a * nz + b).ravel())                   # (n_slots, 16)

    def _build(self, nx, nz):
        """B-spline coefficients (nx nz, 3) of the tapered window coupling on the grid (scipy's
        spline filter: imported here, a table that is not cached yet)."""
        from scipy.ndimage import spline_filter

        dx = self.x0 + self.hx * np.arange(nx)
        zg = self.z0 + self.hz * np.arange(nz)
        table = np.empty((nx, nz, 3))
        for c in range(0, nz, 8):
            g = window_coupling(self.terms, self.par.turns,
                                np.broadcast_to(dx, (len(zg[c:c + 8]), nx)), zg[c:c + 8], True)
            for ch in range(3):
                table[:, c:c + 8, ch] = g[ch].T
        table *= self.taper(dx)[:, None, None]
        for c in range(3):   # interpolating cubic spline: B-spline coefficients of the values
            table[..., c] = spline_filter(table[..., c], order=3, mode="mirror")
        return table.reshape(nx * nz, 3)

    @classmethod
    def cached(cls, par: CoilParameters, cut: float, n_slots: int, cache) -> "CouplingTable":
        """The default table of (par, cut, n_slots) from ``cache/coupling-<key>.npy``, built
        and written atomically on first use (a damaged file is rebuilt). The key hashes the
        arguments, the z range (:func:`stroke`), :data:`TABLE_FORMAT` and the source of this
        module and of :mod:`maglev_drake.em.inductance`, so a change of either builds a new
        table. Building takes ~2 s; reading, milliseconds."""
        from maglev_drake.em import inductance
        from maglev_drake.em.force_tables import save_npy_atomic

        h = hashlib.sha256(repr((par, float(cut), int(n_slots), stroke(par),
                                 TABLE_FORMAT)).encode())
        for module in (__file__, inductance.__file__):
            h.update(Path(module).read_bytes())
        path = Path(cache) / f"coupling-{h.hexdigest()[:16]}.npy"
        if path.exists():
            try:
                return cls(par, cut, n_slots, table=np.load(path))
            except (OSError, ValueError, EOFError):
                path.unlink(missing_ok=True)
        table = cls(par, cut, n_slots)
        save_npy_atomic(table.table, path)
        return table

    def __call__(self, delta, z):
        """dM/dx, dM/dz, M stacked, (n_scm, n_slots, 3), for slot-0 offsets ``delta`` and SCM
        heights ``z`` (sequences of n_scm floats). Slot m of SCM k has dx = delta_k - m pitch.
        """
        base, w = [], []
        z0, hz, x0, hx = self.z0, self.hz, self.x0, self.hx
        for d, zk in zip(delta, z):
            uz = (zk - z0) / hz
            iz = int(uz)
            if not 1 <= iz <= self.z_max_index:
                return self.exact(delta, z)
            ux = (d - x0) / hx
            ix = int(ux)
            base.append(ix * self.nz + iz)
            wz = _bspline(uz - iz)
            for a in _bspline(ux - ix):
                w.extend((a * wz[0], a * wz[1], a * wz[2], a * wz[3]))
        g = self.table.take(self.offsets + np.array(base)[:, None, None], axis=0)
        return (np.array(w).reshape(-1, 1, 1, 16) @ g)[:, :, 0]        # (n, m, 3)

    def per_slot(self, delta, z):
        """The same with a height per slot: ``z`` (n_scm, n_slots) arrays of the SCM height
        relative to each coil (vertical coil offsets), vectorised over all slots."""
        delta, z = np.asarray(delta, float), np.asarray(z, float)
        uz = (z - self.z0) / self.hz
        iz = np.floor(uz).astype(int)
        if iz.min() < 1 or iz.max() > self.z_max_index:
            return self.exact_per_slot(delta, z)
        ux = (delta - self.x0) / self.hx
        ix = np.floor(ux).astype(int)
        wx = np.stack(_bspline(ux - ix), axis=-1)                      # (n, 4)
        wz = np.stack(_bspline(uz - iz), axis=-1)                      # (n, m, 4)
        w = (wx[:, None, :, None] * wz[:, :, None, :]).reshape(z.shape + (16,))
        g = self.table[self.offsets + (ix[:, None] * self.nz + iz)[..., None]]  # (n, m, 16, 3)
        return np.einsum("nms,nmsc->nmc", w, g)

    def exact(self, delta, z):
        """The same from :func:`window_coupling` (no table), tapered."""
        return self.exact_per_slot(delta, np.broadcast_to(np.asarray(z, float)[:, None],
                                                          (len(z), self.n_slots)))

    def exact_per_slot(self, delta, z):
        """:meth:`per_slot` from :func:`window_coupling` (no table), tapered."""
        dx = np.subtract.outer(delta, self.par.pitch * np.arange(self.n_slots))
        g = window_coupling(self.terms, self.par.turns, dx.reshape(-1, 1), z.reshape(-1), True)
        g = np.stack([c.reshape(dx.shape) for c in g], axis=-1)
        return g * self.taper(dx)[..., None]

    def taper(self, dx):
        """Window weight: 1 inside, a smooth (C-infinity) step to 0 over ``taper_width`` at both
        window ends (dx = cut, where a coil leaves, and cut - n_slots pitch, where one enters)."""
        lo = self.cut - self.n_slots * self.par.pitch
        t = np.clip(np.minimum(self.cut - dx, dx - lo) / self.taper_width, 0.0, 1.0)
        a, b = _psi(t), _psi(1.0 - t)
        return a / (a + b)


def _psi(t):
    """exp(-1/t) for t > 0, 0 otherwise: smooth, with all derivatives 0 at t = 0."""
    return np.where(t > 0, np.exp(-1.0 / np.maximum(t, 1e-300)), 0.0)
