"""Moving-frame harmonic response of the ground coils: the magnetic stiffness-damping matrix H(Omega).

One side of the guideway, SCM k (front to rear) at body X_k with MMF current I_k = polarity_k * MMF,
at its own height z_k (paper z, DOWN), the vehicle at constant speed v over identical coils of
pitch p. In coil j's frame, s = x_vehicle - x_j (ds = v dt), and with the flux linkage
M(dx, z) of one coil with one SCM (``circuit.coupling``; subscripts x, z are its derivatives in
dx = x_scm - x_coil and z) the circuit L di/dt + R i = -d/dt sum_k I_k M(s + X_k, z_k) gives:

Steady state (every coil carries the same i0(s)):

    L v i0' + R i0 = -v sum_k I_k M_x(s + X_k, z_k),      <F_z,l> = (I_l/p) int i0 M_z(s + X_l) ds

Perturbation (DESIGN.md §7). SCM k moves by dq_k = a e^{i Omega t}, q = z (heave) or x (surge,
used by the vehicle's free x and its pitch). Coil j passes the vehicle at t = (s + x_j)/v, so its
extra current is a e^{i Omega x_j / v} e^{i Omega s / v} G_k(s) with

    L v G_k' + (R + i Omega L) G_k = -I_k [v M_qx + m i Omega M_q](s + X_k),   G_k = 0 upstream,

i.e. -d/dt of the flux change: v M_qx dq is the paper's v dM/dx term, i Omega M_q dq the
heave-velocity EMF (m = ``motional``: 1, or 0 for the paper's v G I only; a surge always carries
it, being part of x_dot dM/dx). Averaged over one coil period (the sum over coils of a function
of vehicle position minus coil position averages to (1/p) int ds), the force on SCM l:

    H^q_lk(Omega) = -dF_z,l / dq_k = -(I_l/p) int G_k M_z(s + X_l) ds
                                     - delta_lk (I_l/p) int i0 M_zq(s + X_l) ds.

The phase factors e^{+-i Omega s/v} cancel exactly, so the integrand is smooth for any (complex)
Omega with Re(1/tau + i Omega) > 0. Stiffness is Re H, damping c = Im H / Omega (> 0 takes
energy out of the oscillation). H(0) = -d<F_z,l>/dq_k of the steady state, and H(-conj Omega) =
conj H(Omega) (real time signals). Every term is quadratic in the MMF: computed per A^2, scaled.

Numerics: on a uniform s grid (step ``numerics.kernel_step``, like the force tables) the
first-order ODEs are integrated exactly for forcing linear between nodes
(``force_tables.relaxation_filter``, complex decay rate (1/tau + i Omega)/v), with the exact
gradients M_qx (so at Omega = 0 the response is exactly the z-derivative of the force tables'
kernel); the integrals are node sums (the integrands vanish at both ends), the steady Joule
loss gets its exponential tail beyond the grid analytically. Couplings are kept for |dx| <
reach + ``force_tables.FRONT_MARGIN`` as in the force tables. The x positions of the SCMs are
their body X (a pitch gamma moves them by X (1 - cos gamma), ~3 um at the trim: neglected).

Coupling samples (:class:`CouplingGrid`): M_x, M_z, M_xx, M_xz, M_zz on the symmetric dx grid
(M is even in dx: M_z, M_zz, M_xx even, M_x, M_xz odd) at heights 1 mm apart, exact closed
form (``coil_window.window_coupling``); any height in between by cubic Hermite interpolation
of M_x, M_z with their exact z-derivatives and 4-point Lagrange interpolation of the second
derivatives (errors below 2e-9 of each peak for M_x, M_z, M_xx, below 1e-7 for M_xz, M_zz;
tests/test_harmonic_response.py). Heights outside
the grid are evaluated directly.

Energy of an oscillation (:meth:`SideResponse.oscillation_power`): for prescribed heaves dz_k =
Re(a_k e^{i Omega t}), real Omega, the time-averaged power the magnetic forces feed into the
motion, P_fed = <sum_k F_z,k dz_k'> = -(Omega/2) Im(a^H H a), must equal the extra propulsion
power minus the extra Joule loss, both second order. With i~(s) = sum_k a_k G_k(s) the
first-order current amplitude,

    D(Omega, a) = (1/p) int [ -(v/2) Re( sum_k I_k conj(a_k) M_xz(s + X_k) i~ ) - (R/2) |i~|^2 ] ds

is (propulsion power against the extra drag minus the extra Joule loss) of the first-order
products. The second-order currents and the M_xzz terms add to each power the part of its
static height Hessian (1/4) sum_k |a_k|^2 d2P/dz_k2 that is not a first-order product; the
steady state obeys -v sum F_x = P_Joule at every height, so these parts are equal in both
powers and cancel in the difference, leaving P_fed = D(Omega, a) - sum_k |a_k|^2 D(0, e_k)
(:meth:`SideResponse.oscillation_power`; the two powers themselves are not returned).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config, ConfigError
from maglev_drake.em.circuit import CoilParameters, coil_parameters
from maglev_drake.em.coil_window import coupling_terms, window_coupling
from maglev_drake.em.force_tables import (FRONT_MARGIN, cache_dir, relaxation_filter,
                                          save_npy_atomic)

NAMES = ("x", "z", "xx", "xz", "zz")
# height grid of the coupling samples (m) and its step
Z_RANGE = (-0.010, 0.110)
HZ = 1e-3
GRID_FORMAT = 1


class CouplingGrid:
    """Coupling derivatives of one geometry on the dx grid ``h * (-n, ..., n)``, any height.

    Parameters
    ----------
    par : CoilParameters
    h : grid step (m)
    cut : couplings kept for |dx| <= cut (m)
    """

    def __init__(self, par: CoilParameters, h: float, cut: float, table=None):
        self.par, self.h, self.cut = par, h, cut
        self.n_half = int(np.floor(cut / h + 1e-9))
        self.terms = coupling_terms(par)
        self._dx = h * np.arange(self.n_half + 1)
        n_z = int(round((Z_RANGE[1] - Z_RANGE[0]) / HZ)) + 1
        self.z = Z_RANGE[0] + HZ * np.arange(n_z)
        if table is not None and table.shape == (5, n_z, self.n_half + 1):
            self.table = table
            return
        self.table = np.empty((5, n_z, self.n_half + 1))
        for c in range(0, n_z, 8):
            zc = self.z[c:c + 8]
            self.table[:, c:c + 8] = self._exact_half(zc)

    def _exact_half(self, z):
        dx = np.broadcast_to(self._dx, (len(z), len(self._dx)))
        return np.stack(window_coupling(self.terms, self.par.turns, dx, np.asarray(z, float),
                                        hessian=True))

    def half(self, z: float) -> np.ndarray:
        """(5, n_half + 1): M_x, M_z, M_xx, M_xz, M_zz at dx = h * (0 .. n_half), height z."""
        u = (z - self.z[0]) / HZ
        j = int(np.floor(u))
        if not 1 <= j <= len(self.z) - 3:
            return self._exact_half([z])[:, 0]
        t = u - j
        T = self.table
        h00, h10, h01, h11 = (2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2,
                              t**3 - t**2)
        out = np.empty((5, self.n_half + 1))
        for val, der in ((0, 3), (1, 4)):  # M_x with M_xz, M_z with M_zz: cubic Hermite
            out[val] = (h00 * T[val, j] + h01 * T[val, j + 1]
                        + HZ * (h10 * T[der, j] + h11 * T[der, j + 1]))
        w = (-t * (t - 1) * (t - 2) / 6, (t + 1) * (t - 1) * (t - 2) / 2,
             -(t + 1) * t * (t - 2) / 2, (t + 1) * t * (t - 1) / 6)
        out[2:] = sum(wi * T[2:, j - 1 + i] for i, wi in enumerate(w))  # 4-point Lagrange
        return out

    def full(self, z: float) -> np.ndarray:
        """(5, 2 n_half + 1) on dx = h * (-n_half .. n_half), mirrored by the parities."""
        hf = self.half(z)
        sign = np.array([-1.0, 1.0, 1.0, -1.0, 1.0])[:, None]  # odd: M_x, M_xz
        return np.concatenate([sign * hf[:, :0:-1], hf], axis=1)

    def exact(self, dx: np.ndarray, z: float) -> np.ndarray:
        """(5, len(dx)) from the closed form at arbitrary dx (zero beyond the cut)."""
        out = np.stack(window_coupling(self.terms, self.par.turns, np.asarray(dx, float)[None],
                                       np.array([float(z)]), hessian=True))[:, 0]
        return np.where(np.abs(dx) <= self.cut + 1e-12, out, 0.0)


@functools.lru_cache(maxsize=4)
def coupling_grid(par: CoilParameters, h: float, cut: float) -> CouplingGrid:
    """:class:`CouplingGrid` shared in one process and cached on disk (``force_tables.cache_dir``,
    ~20 MB, keyed by a hash of the geometry and the grid, not of L and R: a change of the
    coils' time constant reuses it); building it takes ~3 s here."""
    geometry = {k: val for k, val in dataclasses.asdict(par).items() if k not in ("L", "R")}
    key = json.dumps({"par": geometry, "h": h, "cut": cut, "z": Z_RANGE, "hz": HZ,
                      "format": GRID_FORMAT}, sort_keys=True).encode()
    path = cache_dir() / f"coupling-grid-{hashlib.sha256(key).hexdigest()[:16]}.npy"
    try:
        return CouplingGrid(par, h, cut, np.load(path))
    except (OSError, ValueError):
        pass
    grid = CouplingGrid(par, h, cut)
    save_npy_atomic(grid.table, path)
    return grid


@dataclass(frozen=True)
class SampledCoupling:
    """Couplings of the SCMs of one side on a common s grid (s = x_vehicle - x_coil).

    ``phi[name][k, n]`` is the derivative ``name`` of M at (dx = s_n + X_k, z_k), per ampere;
    ``polarity[k]`` the SCM current per ampere of MMF; ``length`` the averaging length (the coil
    pitch p for a coil line; see the single-harmonic test for another use).
    """

    h: float
    length: float
    polarity: np.ndarray
    phi: dict

    @property
    def n_scm(self) -> int:
        return len(self.polarity)


def sample_coupling(cfg: Config, z_scm, scm_x=None) -> SampledCoupling:
    """The figure-eight couplings of ``cfg``'s SCMs at heights ``z_scm`` (m, paper, down)."""
    par = coil_parameters(cfg)
    h = cfg.numerics.kernel_step
    cut = par.reach + FRONT_MARGIN
    X = np.asarray(cfg.vehicle.scm_x if scm_x is None else scm_x, float)
    z = np.asarray(z_scm, float)
    if z.shape != X.shape or not np.all(np.isfinite(z)):
        raise ConfigError("z_scm", z_scm, f"must be {len(X)} finite heights (m)")
    grid = coupling_grid(dataclasses.replace(par, L=1.0, R=1.0), h, cut)  # geometry only
    n_lo = int(np.floor((-cut - X.max()) / h)) - 1
    n_hi = int(np.ceil((cut - X.min()) / h)) + 1
    s = h * np.arange(n_lo, n_hi + 1)
    phi = np.zeros((5, len(X), len(s)))
    m = X / h
    for k, (xk, zk) in enumerate(zip(X, z)):
        mk = int(round(m[k]))
        if abs(m[k] - mk) < 1e-6:  # on the grid: mirrored table
            start = -grid.n_half - mk - n_lo
            phi[:, k, start:start + 2 * grid.n_half + 1] = grid.full(zk)
        else:
            phi[:, k] = grid.exact(s + xk, zk)
    return SampledCoupling(h=h, length=cfg.ground.pitch,
                           polarity=np.asarray(cfg.vehicle.polarity, float),
                           phi=dict(zip(NAMES, phi)))


class SideResponse:
    """Steady state and harmonic response of one side (per ampere^2 of MMF).

    Parameters
    ----------
    sc : SampledCoupling
    v : speed (m/s)
    L, R : coil inductance (H) and resistance (ohm)
    """

    def __init__(self, sc: SampledCoupling, v: float, L: float, R: float):
        self.sc, self.v, self.L, self.R = sc, float(v), float(L), float(R)
        self.a = R / (L * v)                                   # 1 / (v tau)
        ph = sc.phi
        self.i0 = relaxation_filter(-(sc.polarity @ ph["x"]) / L, self.a, sc.h)

    def _avg(self, f):
        """(1/p) int f ds over the last axis (node sum: f vanishes at both ends)."""
        return np.sum(f, axis=-1) * (self.sc.h / self.sc.length)

    def mean_forces(self) -> dict:
        """``fz``, ``fx`` (n,) per SCM and ``joule`` (one side), per A^2 of MMF (N, W)."""
        sc, i0 = self.sc, self.i0
        tail = i0[-1] ** 2 / (2 * self.a) / sc.length   # exponential decay beyond the grid
        return {"fz": sc.polarity * self._avg(i0 * sc.phi["z"]),
                "fx": sc.polarity * self._avg(i0 * sc.phi["x"]),
                "joule": self.R * (self._avg(i0 * i0) - 0.5 * sc.h / sc.length * i0[-1] ** 2
                                   + tail)}

    def currents(self, omega: complex, source: str = "z", motional: bool = True) -> np.ndarray:
        """G_k(s) (n, ns): coil-current amplitude per unit displacement of SCM k (A/m per A)."""
        sc = self.sc
        if source not in ("z", "x"):
            raise ValueError(f"source must be 'z' or 'x', got {source!r}")
        m = 1.0 if (motional or source == "x") else 0.0
        ds = sc.phi["xz" if source == "z" else "xx"]          # d/ds of M_q(s + X_k)
        f = -(sc.polarity[:, None] / self.L) * (ds + (1j * omega * m / self.v) * sc.phi[source])
        return relaxation_filter(f, self.a + 1j * omega / self.v, sc.h)

    def response(self, omega, source: str = "z", motional: bool = True,
                 fast: bool = True) -> np.ndarray:
        """H^q(Omega) (..., n, n) per A^2 (N/m): -dF_z,l/dq_k, q = ``source`` ('z' or 'x').

        ``fast``: the compiled kernel of :mod:`maglev_drake.em.response_kernel` (the same
        recursion and sums); False: the numpy reference through :meth:`currents`."""
        sc = self.sc
        om = np.asarray(omega, complex)
        stat = -sc.polarity * self._avg(self.i0 * sc.phi["zz" if source == "z" else "xz"])
        out = np.empty(om.shape + (sc.n_scm, sc.n_scm), complex)
        for idx, w in np.ndenumerate(om):
            if fast:
                prod = self._wake_products(complex(w), source, motional)
            else:
                prod = (self.currents(w, source, motional) @ sc.phi["z"].T).T
            out[idx] = -sc.polarity[:, None] * prod * (sc.h / sc.length)
            out[idx] += np.diag(stat)
        return out

    def _wake_products(self, omega: complex, source: str, motional: bool) -> np.ndarray:
        """sum_s G_k(s) M_z(s + X_l) (rows l) by the compiled kernel."""
        from maglev_drake.em.response_kernel import filter_coefficients, wake_products

        if source not in ("z", "x"):
            raise ValueError(f"source must be 'z' or 'x', got {source!r}")
        sc = self.sc
        m = 1.0 if (motional or source == "x") else 0.0
        coeff = filter_coefficients(self.a + 1j * omega / self.v, sc.h)
        return wake_products(sc.phi["xz" if source == "z" else "xx"], sc.phi[source], sc.phi["z"],
                             sc.polarity, 1.0 / self.L, 1j * omega * m / self.v, *coeff)

    def _first_order_power(self, omega: float, a) -> float:
        """D(Omega, a) of the module docstring (W per A^2)."""
        sc = self.sc
        it = np.asarray(a, complex) @ self.currents(omega)
        drag = -0.5 * self.v * np.real(((sc.polarity * np.conj(a)) @ sc.phi["xz"]) * it)
        return self._avg(drag - 0.5 * self.R * np.abs(it) ** 2) + self._tail(it)

    def _tail(self, it) -> float:
        """-(R/2)(1/p) int |i~|^2 beyond the grid (i~ decays at Re(a) there, real Omega)."""
        return -0.5 * self.R * (abs(it[-1]) ** 2 / (2 * self.a)
                                - 0.5 * self.sc.h * abs(it[-1]) ** 2) / self.sc.length

    def oscillation_power(self, omega: float, a) -> dict:
        """Second-order, time-averaged powers of prescribed heaves Re(a_k e^{i Omega t}) (W/A^2).

        ``fed_balance`` = extra propulsion - extra Joule from the first-order currents and
        coupling products (module docstring), ``fed_force`` = -(Omega/2) Im(a^H H a) from the
        force response. Real ``omega``.
        """
        a = np.asarray(a, complex)
        n = self.sc.n_scm
        static = sum(abs(a[k]) ** 2 * self._first_order_power(0.0, np.eye(n)[k])
                     for k in range(n) if a[k] != 0)
        H = self.response(omega)
        return {"fed_balance": self._first_order_power(omega, a) - static,
                "fed_force": -0.5 * omega * float(np.imag(np.conj(a) @ H @ a))}


def side_response(cfg: Config, v: float, z_scm, scm_x=None) -> SideResponse:
    """:class:`SideResponse` of ``cfg``'s coils and SCMs at heights ``z_scm`` (m) and speed v."""
    if not (np.isfinite(v) and v > 0):
        raise ConfigError("v", v, "must be > 0 m/s")
    par = coil_parameters(cfg)
    return SideResponse(sample_coupling(cfg, z_scm, scm_x), v, par.L, par.R)


def _mmf2(mmf_kat) -> float:
    if not (np.isfinite(mmf_kat) and mmf_kat > 0):
        raise ConfigError("mmf", mmf_kat, "must be > 0 kAt")
    return (1e3 * float(mmf_kat)) ** 2


def response_matrix(cfg: Config, v: float, mmf_kat: float, z_scm, omega, *, source="z",
                    motional: bool | None = None) -> np.ndarray:
    """H(Omega) of one side, complex (..., n, n) in N/m: H_lk = -dF_z,l/dz_k (source 'z') or
    -dF_z,l/dx_k (source 'x'), SCMs at heights ``z_scm`` (m, paper, down), omega (rad/s, real
    or complex, any shape). ``motional`` defaults to ``cfg.numerics.motional_emf``.
    """
    scale = _mmf2(mmf_kat)
    motional = cfg.numerics.motional_emf if motional is None else motional
    return scale * side_response(cfg, v, z_scm).response(omega, source, motional)


def steady_mean_forces(cfg: Config, v: float, mmf_kat: float, z_scm) -> dict:
    """Coil-period mean forces of one side with each SCM at its own height: ``fz``, ``fx`` (n,)
    in N (paper sign: levitation and drag negative) and ``joule`` (W)."""
    scale = _mmf2(mmf_kat)
    return {k: scale * val for k, val in side_response(cfg, v, z_scm).mean_forces().items()}
