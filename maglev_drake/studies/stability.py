"""Electromechanical heave-pitch modes from the moving-frame response H(Omega): trim, stability map,
onset speeds, mechanism and the damping that cures it.

Vehicle (paper axes: z DOWN, pitch gamma nose-up positive; both sides equal): generalized
coordinates q = (z, gamma) of the body origin; SCM k at height z_k = z - X_k sin(gamma). x is
free and carries no force (the paper: propulsion balances drag), so with the C.G. at body point
(0, 0, c) (c = ``vehicle.cg_z``) its equation m x'' + m c cos(gamma) gamma'' = 0 gives, for an
oscillation, dx = -c cos(gamma) dgamma, and the reduced mass matrix (the Schur complement of
``modes.hand_matrices``' 3x3 M)

    M = [[m, -m c sin g], [-m c sin g, J_yy + m c^2 sin^2 g]].

SCM k then moves by dz_k = dz - X_k cos(g) dgamma (rows of B_z = [1, -X_k cos g]) and, with the
body, along x by dx_k = -(c cos g + X_k sin g) dgamma (rows of B_x = [0, -(c cos g + X_k sin g)];
``surge=False`` drops it: at the trim it changes the speed of every SCM by c gamma', which
modulates the lift). Dynamic stiffness, both sides:

    K(Omega) = 2 B_z^T (H_z(Omega) B_z + H_x(Omega) B_x) + diag(0, -2 sin g sum_k X_k F_k + m g c cos g)

with H_z, H_x of :mod:`maglev_drake.em.harmonic_response` at the trim heights, F_k the trim
forces per side, the last term the geometric stiffness of ``modes.hand_matrices``. Modes:
det(-Omega^2 M + K(Omega)) = 0 with complex Omega, motion ~ e^{i Omega t}; solved by the fixed
point Omega^2 = eig(M^-1 K(Omega)) (branch nearest the iterate, Re Omega > 0) accelerated by
secant steps. sigma = -Im Omega (> 0: growing), f = Re Omega / 2 pi, zeta = -sigma / |Omega|
(= -Re(lambda)/|lambda| for lambda = i Omega, as ``modes.py``). The modal shapes are the null
vector (heave m, pitch rad), normalised as ``modes.py`` (|heave|^2 + |l pitch|^2 = 1, l the
largest |X_k|, the larger share real and positive), as [re, im] pairs.

Variants (the mechanism): ``wake=False`` keeps only the diagonal of H_z and H_x (each SCM sees
only its own currents), ``lag=False`` uses H(0) at every Omega (quasi-static, conservative).
``damping`` c (N s/m) is an ideal skyhook at each SCM position, both sides: a force -c z_k' is
H += i Omega c on the diagonal.

Coupled trim (:func:`coupled_trim`): every SCM at its own height with all wakes, 2 sum F_k + m g
= 0 and -2 cos g sum X_k F_k - m g c sin g = 0 (``modes.trim``'s balance), Newton steps with
K(0). It starts from the lowest height where the level body's lift passes the weight (scanned
on 0 .. 100 mm); if the lift nowhere reaches the weight there, ``levitates`` is False.

Secondary suspension (``suspension.enabled``, :mod:`maglev_drake.dynamics.suspension`): the
coordinates grow to q = (z, theta, bogie heights [and pitches]), SCM k rides on its bogie and
its heave and surge are rows of B_z, B_x over q; K(Omega) = 2 B_z^T (H_z B_z + H_x B_x) +
K_geo + K_s + i Omega C_s, M the suspended vehicle's reduced mass matrix, and the same
det(-Omega^2 M + K(Omega)) = 0 gives one mode per coordinate (body heave/pitch, bogie
bounce/pitch), sorted by frequency. The trim solves Q(q) = 0 (every bogie's and the body's
balance) by Newton with K(0), from the rigid trim; its ``z_m`` is the mean SCM height (the
magnetic gap), ``pitch_rad`` the body's pitch; the bogies' coordinates and the springs'
static deflections are reported too. Shapes are the body's (heave, pitch) part. With the
suspension disabled every function here runs the rigid formulas above unchanged.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import xarray as xr

from maglev_drake.config import Config, ConfigError, check_damping, check_mmf, check_speed
from maglev_drake.em.harmonic_response import SideResponse, side_response

Z_SCAN = np.linspace(0.0, 0.100, 11)   # heights (m) scanned for the lowest lift = weight
TRIM_TOL = 1e-9                        # residual, relative to the weight
MODE_TOL = 1e-11                       # relative change of Omega that ends the iteration


def _check(cfg, v, mmf_kat, damping=0.0):
    check_speed("v", v, cfg)
    check_mmf("mmf_kat", mmf_kat)
    check_damping("damping", damping)


class Operating:
    """One side's response at SCM heights ``z_scm``, scaled to ``mmf_kat`` (forces in N)."""

    def __init__(self, cfg: Config, v: float, mmf_kat: float, z_scm):
        self.cfg, self.v, self.mmf = cfg, float(v), float(mmf_kat)
        self.scale = (1e3 * mmf_kat) ** 2
        self.z_scm = np.asarray(z_scm, float)
        self.side: SideResponse = side_response(cfg, v, self.z_scm)
        self.forces = {k: self.scale * x for k, x in self.side.mean_forces().items()}
        self._cache = {}

    def H(self, omega: complex, source: str = "z") -> np.ndarray:
        """One side's 4x4 response (N/m) at one Omega, memoised."""
        key = (complex(omega), source)
        if key not in self._cache:
            self._cache[key] = self.scale * self.side.response(
                omega, source, self.cfg.numerics.motional_emf)
        return self._cache[key]


def _balance(cfg: Config, op: Operating, pitch: float):
    """Heave and pitch generalized-force residuals (N, N m) of the coupled model."""
    veh = cfg.vehicle
    X, f = np.asarray(veh.scm_x), op.forces["fz"]
    w = veh.mass * veh.gravity
    return np.array([2 * f.sum() + w,
                     -2 * math.cos(pitch) * (X * f).sum() - w * veh.cg_z * math.sin(pitch)])


def _heights(cfg: Config, z: float, pitch: float) -> np.ndarray:
    return z - np.asarray(cfg.vehicle.scm_x) * math.sin(pitch)


def _level_lift_gap(cfg, v, mmf_kat, z):
    """Total lift of the level body at height z minus the weight (N, > 0 carries it)."""
    veh = cfg.vehicle
    f = Operating(cfg, v, mmf_kat, np.full(len(veh.scm_x), z)).forces["fz"]
    return -2 * f.sum() - veh.mass * veh.gravity


def _no_trim(reason: str) -> dict:
    return {"z_m": None, "pitch_rad": None, "z_scm_m": None, "levitates": False, "reason": reason}


def coupled_trim(cfg: Config, v: float, mmf_kat: float, guess=None) -> dict:
    """Static equilibrium of the coupled model (module docstring).

    Parameters
    ----------
    cfg : Config
    v, mmf_kat : float
        The operating point: speed (m/s) and SCM MMF (kAt).
    guess : dict, optional
        A trim to start Newton from (see below).

    Returns
    -------
    dict
        Below.

    Examples
    --------
    >>> from maglev_drake.config import load_config
    >>> tr = coupled_trim(load_config(), 14.0, 310.0)
    >>> tr["levitates"], round(tr["z_m"] * 1e3, 1), round(tr["pitch_rad"] * 1e3, 1)   # mm, mrad
    (True, 38.1, -2.3)

    Notes
    -----
    Returns ``z_m``, ``pitch_rad``, ``z_scm_m`` (4 heights), ``levitates`` and, when it
    levitates, ``fz_n`` (trim force per SCM, one side), ``drag_n``, ``joule_w`` (both sides).
    ``levitates`` is False (numbers None, ``reason`` says why) when the level body's lift stays
    below the weight everywhere in 0 .. 100 mm, or when it does somewhere but no heave-and-pitch
    balance with every SCM in 0 .. 100 mm and M^-1 K(0) of positive eigenvalues exists (near the
    levitation speed the lightly loaded front SCMs would have to sit past the lift's peak).
    ``guess``: a trim (z, pitch) to start Newton from instead of the scan (continuation along a
    map; the scan is done if Newton fails from there); with the suspension, a trim's ``_q``.
    """
    _check(cfg, v, mmf_kat)
    if cfg.suspension.enabled:
        return _suspended_trim(cfg, v, mmf_kat, guess)
    if guess is not None:
        tr = _newton_trim(cfg, v, mmf_kat, np.asarray(guess, float))
        if tr["levitates"]:
            return tr
    gap = np.array([_level_lift_gap(cfg, v, mmf_kat, z) if z > 0 else -1.0 for z in Z_SCAN])
    up = np.flatnonzero((gap[:-1] < 0) & (gap[1:] >= 0))
    if len(up):
        j = up[0]
        lo, hi, g_lo, g_hi = Z_SCAN[j], Z_SCAN[j + 1], gap[j], gap[j + 1]
    else:  # the peak may lie between scan points: look for it next to the best one
        b = int(np.argmax(gap))
        lo, hi = Z_SCAN[max(b - 1, 0)], Z_SCAN[min(b + 1, len(Z_SCAN) - 1)]
        r = scipy.optimize.minimize_scalar(lambda z: -_level_lift_gap(cfg, v, mmf_kat, z),
                                           bounds=(lo, hi), method="bounded",
                                           options={"xatol": 1e-6})
        if -r.fun < 0:
            return _no_trim("the lift stays below the weight at every height in 0-100 mm")
        hi, g_lo, g_hi = r.x, _level_lift_gap(cfg, v, mmf_kat, lo), -r.fun
    # start: the level-body crossing interpolated in the bracket (Newton does the rest)
    return _newton_trim(cfg, v, mmf_kat, np.array([lo + (hi - lo) * g_lo / (g_lo - g_hi), 0.0]))


def _newton_trim(cfg: Config, v: float, mmf_kat: float, q: np.ndarray) -> dict:
    """Newton iteration of the coupled balance from (z, pitch) ``q`` (see coupled_trim)."""
    weight = cfg.vehicle.mass * cfg.vehicle.gravity
    op = Operating(cfg, v, mmf_kat, _heights(cfg, *q))
    res = _balance(cfg, op, q[1])
    for _ in range(40):  # Newton with K(0), step halved until the residual falls
        if np.max(np.abs(res)) < TRIM_TOL * weight:
            break
        K = _stiffness(cfg, op, q[1], 0.0, surge=False).real
        step = np.linalg.solve(K, res)
        for _ in range(12):
            q_new = q + step
            op_new = Operating(cfg, v, mmf_kat, _heights(cfg, *q_new))
            res_new = _balance(cfg, op_new, q_new[1])
            if np.linalg.norm(res_new) < np.linalg.norm(res):
                break
            step = 0.5 * step
        else:
            return _no_trim("no heave-and-pitch balance: the level body carries the weight, "
                            "the pitch moment cannot be balanced")
        q, op, res = q_new, op_new, res_new
    else:
        return _no_trim("no heave-and-pitch balance (Newton did not converge)")
    if not (np.all(op.z_scm >= 0) and np.all(op.z_scm <= Z_SCAN[-1])):
        return _no_trim("the balance needs an SCM outside 0-100 mm")
    K = _stiffness(cfg, op, q[1], 0.0, surge=False).real
    if np.any(scipy.linalg.eigvals(K, mass_matrix(cfg, q[1])).real <= 0):
        return _no_trim("the balance is statically unstable (an eigenvalue of M^-1 K(0) <= 0)")
    return {"z_m": float(q[0]), "pitch_rad": float(q[1]), "z_scm_m": op.z_scm.tolist(),
            "levitates": True, "fz_n": op.forces["fz"].tolist(),
            "drag_n": float(2 * op.forces["fx"].sum()), "joule_w": float(2 * op.forces["joule"]),
            "_op": op}


def _suspended(cfg: Config):
    """The :class:`SuspendedVehicle` of ``cfg`` (None for the rigid vehicle), one per config."""
    if not cfg.suspension.enabled:
        return None
    return _suspended_vehicle(cfg)


@functools.lru_cache(maxsize=8)
def _suspended_vehicle(cfg: Config):
    from maglev_drake.dynamics.suspension import SuspendedVehicle

    return SuspendedVehicle(cfg)


def _suspended_trim(cfg: Config, v: float, mmf_kat: float, guess=None) -> dict:
    """Static equilibrium Q(q) = 0 of the suspended vehicle (module docstring); ``guess`` a
    previous trim's q."""
    sv = _suspended(cfg)
    if guess is not None and len(guess) == sv.n:
        tr = _newton_suspended(cfg, sv, v, mmf_kat, np.asarray(guess, float))
        if tr["levitates"]:
            return tr
    rigid = coupled_trim(cfg.replace(suspension={"enabled": False}), v, mmf_kat)
    if not rigid["levitates"]:
        return rigid
    return _newton_suspended(cfg, sv, v, mmf_kat, sv.from_rigid(rigid["z_m"], rigid["pitch_rad"]))


def _newton_suspended(cfg, sv, v, mmf_kat, q) -> dict:
    """Newton with K(0) and step halving on Q(q) = 0 (as :func:`_newton_trim`)."""
    weight = cfg.vehicle.mass * cfg.vehicle.gravity
    op = Operating(cfg, v, mmf_kat, sv.heights(q))
    res = sv.residual(q, op.forces["fz"])
    for _ in range(40):
        if np.max(np.abs(res)) < TRIM_TOL * weight:
            break
        K = sv.stiffness(q, op.forces["fz"], op.H(0.0), 0.0 * op.H(0.0), 0.0).real
        step = np.linalg.solve(K, res)
        for _ in range(12):
            q_new = q + step
            op_new = Operating(cfg, v, mmf_kat, sv.heights(q_new))
            res_new = sv.residual(q_new, op_new.forces["fz"])
            if np.linalg.norm(res_new) < np.linalg.norm(res):
                break
            step = 0.5 * step
        else:
            return _no_trim("no balance of the body and its bogies")
        q, op, res = q_new, op_new, res_new
    else:
        return _no_trim("no balance of the body and its bogies (Newton did not converge)")
    if not (np.all(op.z_scm >= 0) and np.all(op.z_scm <= Z_SCAN[-1])):
        return _no_trim("the balance needs an SCM outside 0-100 mm")
    K = sv.stiffness(q, op.forces["fz"], op.H(0.0), 0.0 * op.H(0.0), 0.0).real
    if np.any(scipy.linalg.eigvals(K, sv.mass_matrix(q)).real <= 0):
        return _no_trim("the balance is statically unstable (an eigenvalue of M^-1 K(0) <= 0)")
    return {"z_m": float(op.z_scm.mean()), "pitch_rad": float(q[1]),
            "z_scm_m": op.z_scm.tolist(), "levitates": True, "fz_n": op.forces["fz"].tolist(),
            "drag_n": float(2 * op.forces["fx"].sum()), "joule_w": float(2 * op.forces["joule"]),
            "body_z_m": float(q[0]), "bogie_z_m": q[sv.iz].tolist(),
            "bogie_pitch_rad": q[sv.iphi].tolist(),
            "deflection_m": sv.deflections(q).tolist(), "_op": op, "_q": q}


def mass_matrix(cfg: Config, pitch: float) -> np.ndarray:
    """Reduced 2x2 mass matrix in (z, gamma) with the free x eliminated (module docstring)."""
    veh = cfg.vehicle
    m, c, s = veh.mass, veh.cg_z, math.sin(pitch)
    return np.array([[m, -m * c * s], [-m * c * s, veh.inertia[1] + m * c * c * s * s]])


def scm_maps(cfg: Config, pitch: float):
    """B_z, B_x (n, 2): SCM heave and surge per unit (z, gamma) of the body (x eliminated)."""
    veh = cfg.vehicle
    X = np.asarray(veh.scm_x)
    c, s = math.cos(pitch), math.sin(pitch)
    Bz = np.column_stack([np.ones_like(X), -X * c])
    Bx = np.column_stack([np.zeros_like(X), -(veh.cg_z * c + X * s)])
    return Bz, Bx


def _magnetic(op: Operating, omega: complex, damping: float, wake: bool, lag: bool,
              surge: bool):
    """One side's H_z (with the skyhook) and H_x at Omega for the variants of the docstring."""
    w = omega if lag else 0.0
    Hz = op.H(w, "z")
    Hx = op.H(w, "x") if surge else np.zeros_like(Hz)
    if not wake:
        Hz, Hx = np.diag(np.diag(Hz)), np.diag(np.diag(Hx))
    return Hz + 1j * omega * damping * np.eye(len(Hz)), Hx


def _stiffness(cfg: Config, op: Operating, pitch: float, omega: complex, damping: float = 0.0,
               wake: bool = True, lag: bool = True, surge: bool = True) -> np.ndarray:
    """K(Omega) (2x2 complex, both sides) of the module docstring (rigid vehicle)."""
    veh = cfg.vehicle
    Bz, Bx = scm_maps(cfg, pitch)
    Hz, Hx = _magnetic(op, omega, damping, wake, lag, surge)
    X, f = np.asarray(veh.scm_x), op.forces["fz"]
    geo = -2 * math.sin(pitch) * (X * f).sum() + veh.mass * veh.gravity * veh.cg_z * math.cos(pitch)
    return 2 * Bz.T @ (Hz @ Bz + Hx @ Bx) + np.diag([0.0, geo])


def _fixed_point(Kfun, M, omega):
    """One step Omega -> sqrt(eig(M^-1 K(Omega))) on the branch nearest Omega; and the vector."""
    lam, vec = scipy.linalg.eig(Kfun(omega), M)
    j = int(np.argmin(np.abs(lam - omega**2)))
    root = np.sqrt(complex(lam[j]))
    return (root if root.real >= 0 else -root), vec[:, j]


def solve_mode(Kfun, M, omega0: complex, maxit: int = 60):
    """Root Omega of det(K(Omega) - Omega^2 M) near ``omega0``, and its null vector (heave,
    pitch). Fixed point with secant acceleration on g(Omega) = phi(Omega) - Omega."""
    w0 = complex(omega0)
    p0, _ = _fixed_point(Kfun, M, w0)
    g0 = p0 - w0
    w1 = p0
    for _ in range(maxit):
        p1, vec = _fixed_point(Kfun, M, w1)
        g1 = p1 - w1
        if abs(g1) <= MODE_TOL * abs(w1):
            return p1, vec
        w_next = w1 - g1 * (w1 - w0) / (g1 - g0) if g1 != g0 else p1
        w0, g0, w1 = w1, g1, w_next
    raise RuntimeError(f"mode iteration did not converge near Omega = {omega0}")


def _deflated_root(Kfun, M, omega0: complex, found, maxit: int = 100):
    """Root of det(K(Omega) - Omega^2 M) / prod_f (Omega - f)(Omega + conj f) near ``omega0``
    by secant steps: a root distinct from the ``found`` ones (the fixed point of
    :func:`solve_mode` can fall into a root another start reached). Returns (Omega, vector)."""
    def g(w):
        d = np.linalg.det(Kfun(w) - w * w * M)
        with np.errstate(divide="ignore", invalid="ignore"):  # on a found root: inf, caught
            for f in found:
                d /= (w - f) * (w + np.conj(f))
        return d

    w0, w1 = complex(omega0), complex(omega0) * (1 + 1e-3) + 1e-3j
    g0, g1 = g(w0), g(w1)
    for _ in range(maxit):
        if g1 == g0:
            break
        w0, w1 = w1, w1 - g1 * (w1 - w0) / (g1 - g0)
        g0, g1 = g1, g(w1)
        if abs(w1 - w0) <= MODE_TOL * abs(w1):
            break
    else:
        raise RuntimeError(f"deflated mode iteration did not converge near Omega = {omega0}")
    if not np.isfinite(w1):
        raise RuntimeError(f"deflated mode iteration diverged from Omega = {omega0}")
    w1 = w1 if w1.real >= 0 else -np.conj(w1)
    lam, vec = scipy.linalg.eig(Kfun(w1), M)
    return w1, vec[:, int(np.argmin(np.abs(lam - w1 ** 2)))]


def _distinct_modes(Kfun, M, starts):
    """:func:`solve_mode` from each start; a root already found is searched again from its
    start with the found ones deflated (:func:`_deflated_root`)."""
    found = []
    for w0 in starts:
        try:
            w, vec = solve_mode(Kfun, M, w0)
            fresh = not any(abs(w - f) <= 1e-6 * abs(f) for f, _ in found)
        except RuntimeError:
            fresh = False
        if not fresh:
            w, vec = _deflated_roots(Kfun, M, w0, [f for f, _ in found])
        found.append((w, vec))
    return found


def _deflated_roots(Kfun, M, w0, found):
    """:func:`_deflated_root` from ``w0``, else from starts on the imaginary axis (a heavily
    damped suspension makes a mode overdamped: its roots Omega = i alpha decay without
    oscillating)."""
    a = abs(w0)
    for start in (w0, w0 * (1 + 0.5j), 1j * a, 0.5j * a, 2j * a, 0.2j * a):
        try:
            return _deflated_root(Kfun, M, start, found)
        except RuntimeError:
            continue
    raise RuntimeError(f"no mode found near Omega = {w0} (deflated secant from 6 starts)")


def _shape(vec, lever: float) -> dict:
    share = np.array([vec[0], lever * vec[1]])
    big = share[np.argmax(np.abs(share))]
    hp = vec * abs(big) / big
    hp = hp / np.hypot(abs(hp[0]), lever * abs(hp[1]))
    return {"heave": [float(hp[0].real), float(hp[0].imag)],
            "pitch": [float(hp[1].real), float(hp[1].imag)]}


def _mode_dict(n, omega, vec, lever):
    omega = complex(omega)
    sigma = -omega.imag
    return {"mode": n, "f_hz": omega.real / (2 * np.pi), "sigma_per_s": sigma + 0.0,
            "zeta": -sigma / abs(omega) + 0.0, "omega": [omega.real, omega.imag],
            "shape": _shape(vec, lever), "levitates": True}


def n_modes(cfg: Config) -> int:
    """Number of modes: 2 (rigid heave, pitch), or one per coordinate of the suspension."""
    sv = _suspended(cfg)
    return 2 if sv is None else sv.n


def _empty_modes(n: int = 2):
    return [{"mode": k, "f_hz": None, "sigma_per_s": None, "zeta": None, "omega": None,
             "shape": None, "levitates": False} for k in range(1, n + 1)]


def dynamics_at(cfg: Config, trim: dict, damping: float = 0.0, wake: bool = True,
                lag: bool = True, surge: bool = True):
    """(K(Omega) function, mass matrix) at a levitating trim, rigid or suspended."""
    op, pitch = trim["_op"], trim["pitch_rad"]
    sv = _suspended(cfg)
    if sv is None:
        def Kfun(w):
            return _stiffness(cfg, op, pitch, w, damping, wake, lag, surge)
        M = mass_matrix(cfg, pitch)
        return _closed_loop(cfg, Kfun, scm_maps(cfg, pitch)[0], op=op), M
    q, fz = trim["_q"], op.forces["fz"]

    def Kfun(w):
        return sv.stiffness(q, fz, *_magnetic(op, w, damping, wake, lag, surge), w)
    M = sv.mass_matrix(q)
    return _closed_loop(cfg, Kfun, sv.scm_maps(q)[0], sv, q, op), M


def _closed_loop(cfg: Config, Kfun, Bz, sv=None, q=None, op=None):
    """K(Omega) + K_c(Omega) of ``[control]`` (:mod:`maglev_drake.dynamics.control_law`; the
    LQG's gains from its schedule at the operating point ``op``'s speed and MMF,
    :func:`lqg_schedule` of this plant or the one of :func:`lqg_designed_on`), or ``Kfun``
    itself when it is off."""
    if not cfg.control.enabled:
        return Kfun
    from maglev_drake.dynamics.control_law import ControlLaw

    law = ControlLaw(cfg)
    A, S = law.rows(Bz, sv, q)
    if law.kind == "lqg":
        P, D, _ = (_DESIGN.get() or lqg_schedule(cfg, op.mmf)).gains(op.v)
        return lambda w: Kfun(w) + law.lqr_stiffness(A, P, D, w)
    return lambda w: Kfun(w) + law.stiffness(A, S, w)


_DESIGN = contextvars.ContextVar("lqg_design", default=None)


@contextlib.contextmanager
def lqg_designed_on(cfg: Config, mmf_kat: float):
    """Within the block the LQG's gains are those of :func:`lqg_schedule` (``cfg``,
    ``mmf_kat``), whatever plant is solved: a controller designed on the nominal vehicle, run
    on a perturbed one (:mod:`maglev_drake.studies.control_robustness`)."""
    token = _DESIGN.set(lqg_schedule(cfg, mmf_kat))
    try:
        yield
    finally:
        _DESIGN.reset(token)


@functools.lru_cache(maxsize=16)
def lqg_schedule(cfg: Config, mmf_kat: float):
    """The LQG's :class:`~maglev_drake.dynamics.gain_schedule.GainSchedule` at ``mmf_kat``: the
    LQR (:meth:`ControlLaw.lqr_gains`) designed at each grid speed's trim of the open-loop
    vehicle (``control.enabled = false``); grid speeds where it does not levitate left out.
    The design needs no record: the plant's ``numerics.sample_rate`` is raised, where needed,
    to pass the speed rule at the grid's top speed (it enters no term of the design)."""
    from maglev_drake.dynamics.gain_schedule import SPEEDS, GainSchedule

    fs = max(cfg.numerics.sample_rate, 4.0 * float(SPEEDS[-1]) / cfg.ground.pitch)
    plant = cfg.replace(control={"enabled": False}, numerics={"sample_rate": fs})
    designs = []
    for v in SPEEDS:
        trim = coupled_trim(plant, float(v), mmf_kat)
        if trim["levitates"]:
            designs.append((float(v), *_lqr_design(cfg, plant, trim), _continuation(trim)))
    if not designs:
        raise ConfigError("control.kind", "lqg", f"its gain schedule needs a levitating speed "
                          f"in {SPEEDS[0]:g}-{SPEEDS[-1]:g} m/s at {mmf_kat:g} kAt")
    v, P, D, noise, q0 = zip(*designs)
    return GainSchedule(v, P, D, q0, mmf_kat, noise)


def _lqr_design(cfg: Config, plant: Config, trim: dict):
    """(P, D, rms force noise per actuator) of ``cfg``'s LQR at a levitating ``trim`` of the
    open-loop ``plant``."""
    from maglev_drake.dynamics.control_law import ControlLaw

    law, sv, q = ControlLaw(cfg), _suspended(plant), trim.get("_q")
    Kfun, M = dynamics_at(plant, trim)
    Bz = scm_maps(plant, trim["pitch_rad"])[0] if sv is None else sv.scm_maps(q)[0]
    A, S = law.rows(Bz, sv, q)
    R = law.sensor_rows(Bz, sv, q)
    P, D = law.lqr_gains(Kfun, M, A, S, R)
    return P, D, law.lqg_noise(P, D, R)


def modes_at(cfg: Config, trim: dict, damping: float = 0.0, *, wake: bool = True,
             lag: bool = True, surge: bool = True, guess=None) -> list[dict]:
    """The two heave-pitch modes at a :func:`coupled_trim` result (see :func:`harmonic_modes`).

    The iteration starts from the quasi-static roots (K(0) without damping), or from ``guess``
    (two complex Omega, e.g. the modes of a nearby damping or speed)."""
    if not trim["levitates"]:
        return _empty_modes(n_modes(cfg))
    Kfun, M = dynamics_at(cfg, trim, damping, wake, lag, surge)
    lam0 = np.sort(scipy.linalg.eigvals(Kfun(0.0).real, M).real)
    if np.any(lam0 <= 0):
        raise ValueError(f"statically unstable trim: Omega^2 = {lam0}")
    lever = float(np.max(np.abs(cfg.vehicle.scm_x)))
    starts = [math.sqrt(l0) for l0 in lam0] if guess is None else list(guess)
    found = _distinct_modes(Kfun, M, starts)
    found.sort(key=lambda r: r[0].real)
    return [_mode_dict(n, w, vec, lever) for n, (w, vec) in enumerate(found, start=1)]


def harmonic_modes(cfg: Config, v: float, mmf_kat: float, damping: float = 0.0, *,
                   wake: bool = True, lag: bool = True, surge: bool = True) -> list[dict]:
    """Heave-pitch modes at the coupled trim from det(-Omega^2 M + K(Omega)) = 0.

    Parameters
    ----------
    cfg : Config
    v, mmf_kat : float
        Speed (m/s) and SCM magnetomotive force (kA-turns) of the trim.
    damping : float, optional
        Skyhook c (N s/m) at every SCM, both sides.
    wake, lag, surge : bool, optional
        The variants of the module docstring (False: that effect left out).

    Returns
    -------
    list of dict
        Sorted by frequency: ``mode`` (1, 2), ``f_hz``, ``sigma_per_s`` (> 0 growing),
        ``zeta``, ``omega`` ([re, im] rad/s), ``shape`` ({"heave": [re, im], "pitch": [re,
        im]}, m and rad), ``levitates``; all None when the magnets cannot carry the weight.

    Examples
    --------
    At 14 m/s, 310 kAt both modes grow; the ~530 N s/m skyhook of the report damps them:

    >>> from maglev_drake.config import load_config
    >>> cfg = load_config()
    >>> [(m["mode"], round(m["f_hz"], 2), m["sigma_per_s"] > 0) for m in harmonic_modes(cfg, 14.0, 310.0)]
    [(1, 2.02, True), (2, 2.29, True)]
    >>> all(m["sigma_per_s"] < 0 for m in harmonic_modes(cfg, 14.0, 310.0, damping=600.0))
    True
    """
    _check(cfg, v, mmf_kat, damping)
    return modes_at(cfg, coupled_trim(cfg, v, mmf_kat), damping, wake=wake, lag=lag,
                    surge=surge)


def quasi_static_frequencies(cfg: Config, trim: dict) -> np.ndarray:
    """Natural frequencies (Hz) of the conservative model K(0) = 2 B^T Re H(0) B + geometric."""
    Kfun, M = dynamics_at(cfg, trim)
    return np.sqrt(np.sort(scipy.linalg.eigvals(Kfun(0.0).real, M).real)) / (2 * np.pi)


def oscillation_energy(cfg: Config, trim: dict, mode: dict) -> dict:
    """Power balance of one mode's motion (heave and pitch only, at real frequency Re Omega).

    The mode's shape q (heave, pitch) at amplitude 1 m of the normalised vector moves SCM k by
    a_k = (B_z q)_k. Returns, both sides, W: ``fed_balance`` (extra propulsion - extra Joule,
    from the first-order currents) and ``fed_force`` (-(Omega/2) Im a^H H a) split into
    ``fed_self`` (diagonal of H: each SCM's own currents) and ``fed_wake`` (off-diagonal: the
    currents other SCMs left in the coils), the modal energy
    ``energy_j`` = 1/2 Omega^2 q^H M q and ``sigma_energy`` = fed / (2 E) (first order in the
    damping: the growth rate the energy flow implies).
    """
    op, pitch = trim["_op"], trim["pitch_rad"]
    w = mode["omega"][0]
    q = np.array([complex(*mode["shape"]["heave"]), complex(*mode["shape"]["pitch"])])
    a = scm_maps(cfg, pitch)[0] @ q
    p = op.side.oscillation_power(w, a)
    fed_b, fed_f = 2 * op.scale * p["fed_balance"], 2 * op.scale * p["fed_force"]
    energy = 0.5 * w * w * float(np.real(np.conj(q) @ mass_matrix(cfg, pitch) @ q))
    terms = -w * np.imag(np.conj(a)[:, None] * op.H(w) * a[None, :])   # both sides: 2 x 1/2
    self_ = float(np.trace(terms))
    return {"fed_balance": fed_b, "fed_force": fed_f, "fed_self": self_,
            "fed_wake": float(terms.sum()) - self_, "energy_j": energy,
            "sigma_energy": fed_b / (2 * energy)}


def headline(cfg: Config, v: float = 14.0, mmf_kat: float = 310.0, f_h_hz: float = 2.0) -> dict:
    """Everything the report states at one operating point (JSON-able).

    Coupled trim and the paper-style trim (uniform-height tables, ``modes.trim``), one side's
    H_z(0) and H_z(2 pi f_h) (N/m), the modes (full, without wake, without lag, without
    surge), the quasi-static frequencies from K(0) beside the mean-force model's
    (``modes.hand_modes``), and each mode's power balance (heave/pitch motion of the modes
    without surge, whose growth it explains to first order).
    """
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.modes import hand_modes, trim as paper_trim

    _check(cfg, v, mmf_kat)
    tr = coupled_trim(cfg, v, mmf_kat)
    if not tr["levitates"]:
        return {"v_mps": v, "mmf_kat": mmf_kat, "trim": public_trim(tr)}
    curves = curves_for(cfg, v, mmf_kat)
    zp, pp = paper_trim(cfg, curves)
    op = tr["_op"]
    variants = {"full": {}, "no_wake": {"wake": False}, "no_lag": {"lag": False},
                "no_surge": {"surge": False}}
    modes = {name: modes_at(cfg, tr, **kw) for name, kw in variants.items()}
    cplx = lambda H: {"re": H.real.tolist(), "im": H.imag.tolist()}  # noqa: E731
    return {
        "v_mps": v, "mmf_kat": mmf_kat, "trim": public_trim(tr),
        "paper_trim": {"z_m": zp, "pitch_rad": pp,
                       "z_scm_m": (zp - np.asarray(cfg.vehicle.scm_x) * math.sin(pp)).tolist()},
        "H0": cplx(op.H(0.0)), "H_f": cplx(op.H(2 * np.pi * f_h_hz)), "f_h_hz": f_h_hz,
        "Hx0": cplx(op.H(0.0, "x")), "Hx_f": cplx(op.H(2 * np.pi * f_h_hz, "x")),
        "modes": modes,
        "quasi_static_hz": quasi_static_frequencies(cfg, tr).tolist(),
        "mean_force_hz": [float(f) for f in hand_modes(cfg, curves)],
        "energy": [oscillation_energy(cfg, tr, md) for md in modes["no_surge"]],
    }


def public_trim(trim: dict) -> dict:
    """The JSON-able part of a :func:`coupled_trim` result."""
    return {k: val for k, val in trim.items() if not k.startswith("_")}


@dataclass(frozen=True)
class MapPoint:
    v: float
    mmf: float
    trim: dict
    modes: list


def map_point(cfg: Config, v: float, mmf_kat: float, damping: float = 0.0, guess=None,
              **variant) -> MapPoint:
    """Coupled trim and modes at one (v, MMF)."""
    trim = coupled_trim(cfg, v, mmf_kat, guess)
    return MapPoint(float(v), float(mmf_kat), trim, modes_at(cfg, trim, damping, **variant))


def stability_map(cfg: Config, speeds, mmfs, damping: float = 0.0, progress: bool = False,
                  h_freqs_hz=None, **variant) -> xr.Dataset:
    """Modes over speeds x MMFs, re-trimmed at every point.

    Parameters
    ----------
    cfg : Config
    speeds, mmfs : sequence of float
        Speeds (m/s) and MMFs (kAt) of the grid.
    damping : float, optional
        Skyhook c (N s/m) at every SCM.
    progress : bool, optional
        A tqdm bar of points on stderr.
    h_freqs_hz : sequence of float, optional
        Also store one side's H_z and H_x at the trim for these real frequencies (variables
        ``H_z_re``, ``H_z_im``, ``H_x_re``, ``H_x_im``, dims mmf, v, freq, l, k; N/m).
    **variant
        ``wake``, ``lag``, ``surge`` of :func:`harmonic_modes`.

    Returns
    -------
    xarray.Dataset
        Dims mmf, v, mode: ``f_hz``, ``sigma_per_s``, ``zeta``, the trim; points where the
        magnets cannot carry the weight keep NaN modes and ``levitates`` False.

    Examples
    --------
    >>> from maglev_drake.config import load_config
    >>> ds = stability_map(load_config(), [14.0], [310.0])
    >>> ds.sigma_per_s.sizes["mode"], bool((ds.sigma_per_s > 0).all())   # both modes grow
    (2, True)
    """
    from tqdm.auto import tqdm

    speeds, mmfs = [float(v) for v in speeds], [float(m) for m in mmfs]
    for v in speeds:
        _check(cfg, v, mmfs[0] if mmfs else 1.0, damping)
    for m in mmfs:
        _check(cfg, 1.0, m)
    fh = np.asarray([] if h_freqs_hz is None else h_freqs_hz, float)
    a = _map_arrays((len(mmfs), len(speeds)), n_modes(cfg), len(fh), len(cfg.vehicle.scm_x))
    bar = tqdm(total=len(speeds) * len(mmfs), desc="stability map", unit="point",
               disable=not progress)
    for i, m in enumerate(mmfs):
        guess = None
        for j, v in enumerate(speeds):
            pt = map_point(cfg, v, m, damping, guess=guess, **variant)
            guess = _continuation(pt.trim)
            _store_point(a, (i, j), pt, fh)
            bar.update()
    bar.close()
    return _map_dataset(a, mmfs, speeds, None if h_freqs_hz is None else fh, damping, variant)


def _map_arrays(shape: tuple, nm: int, n_freq: int, n_scm: int) -> dict:
    """The map's arrays over ``shape`` = (MMFs, speeds), NaN (not levitating) until stored."""
    a = {k: np.full(shape + (nm,), np.nan) for k in ("f", "sig", "zeta")}
    a["om"] = np.full(shape + (nm,), np.nan, complex)
    a["shp"] = np.full(shape + (nm, 2), np.nan, complex)
    a["z"], a["pitch"] = np.full(shape, np.nan), np.full(shape, np.nan)
    a["lev"] = np.zeros(shape, bool)
    a["Hs"] = {q: np.full(shape + (n_freq, n_scm, n_scm), np.nan, complex) for q in ("z", "x")}
    return a


def _store_point(a: dict, ij: tuple, pt, fh) -> None:
    """One :func:`map_point` into the map's arrays at ``ij`` (its trim, modes and H(f))."""
    a["lev"][ij] = pt.trim["levitates"]
    if not a["lev"][ij]:
        return
    a["z"][ij], a["pitch"][ij] = pt.trim["z_m"], pt.trim["pitch_rad"]
    for n, md in enumerate(pt.modes):
        a["f"][ij + (n,)], a["sig"][ij + (n,)], a["zeta"][ij + (n,)] = (
            md["f_hz"], md["sigma_per_s"], md["zeta"])
        a["om"][ij + (n,)] = complex(*md["omega"])
        a["shp"][ij + (n,)] = [complex(*md["shape"]["heave"]), complex(*md["shape"]["pitch"])]
    for q, H in a["Hs"].items():
        for n, fq in enumerate(fh):
            H[ij + (n,)] = pt.trim["_op"].H(2 * np.pi * fq, q)


def _map_dataset(a: dict, mmfs, speeds, fh, damping: float, variant: dict) -> xr.Dataset:
    """The map's Dataset (dims mmf, v, mode; with ``fh`` not None also the H variables)."""
    nm, n_scm = a["f"].shape[-1], a["Hs"]["z"].shape[-1]
    dims = ("mmf", "v", "mode")
    hdims = ("mmf", "v", "freq", "l", "k")
    hvars = {} if fh is None else {
        f"H_{q}_{part}": (hdims, getattr(a["Hs"][q], attr), {
            "units": "N/m", "long_name": f"one side's -dF_z,l/d{q}_k at the trim ({attr} part)"})
        for q in a["Hs"] for part, attr in (("re", "real"), ("im", "imag"))}
    hcoords = {} if fh is None else {
        "freq": ("freq", fh, {"units": "Hz"}), "l": ("l", np.arange(1, n_scm + 1)),
        "k": ("k", np.arange(1, n_scm + 1))}
    om, shp = a["om"], a["shp"]
    return xr.Dataset(
        {"f_hz": (dims, a["f"], {"units": "Hz", "long_name": "modal frequency Re(Omega)/2pi"}),
         "sigma_per_s": (dims, a["sig"], {"units": "1/s",
                                          "long_name": "growth rate -Im(Omega), > 0 grows"}),
         "zeta": (dims, a["zeta"], {"long_name": "damping ratio -sigma/|Omega|"}),
         "omega_re": (dims, om.real, {"units": "rad/s"}),
         "omega_im": (dims, om.imag, {"units": "rad/s"}),
         "shape_re": (dims + ("dof",), shp.real, {"long_name": "mode shape (heave m, pitch rad)"}),
         "shape_im": (dims + ("dof",), shp.imag),
         "z_mm": (("mmf", "v"), 1e3 * a["z"], {"units": "mm", "long_name": "coupled trim height"}),
         "pitch_mrad": (("mmf", "v"), 1e3 * a["pitch"], {"units": "mrad"}),
         "levitates": (("mmf", "v"), a["lev"]), **hvars},
        coords={"mmf": ("mmf", mmfs, {"units": "kAt"}), "v": ("v", speeds, {"units": "m/s"}),
                "mode": ("mode", list(range(1, nm + 1))), "dof": ("dof", ["heave", "pitch"]),
                **hcoords},
        attrs={"damping_ns_per_m": float(damping), **{k: int(b) for k, b in variant.items()}})


def _continuation(trim: dict):
    """What :func:`coupled_trim` takes as ``guess`` from a neighbouring trim (None if none)."""
    if not trim["levitates"]:
        return None
    return trim["_q"] if "_q" in trim else (trim["z_m"], trim["pitch_rad"])


def _sigma(cfg, v, mmf, mode, damping, variant, guess=None):
    """sigma of one mode at (v, MMF), None where the magnets cannot carry the weight."""
    pt = map_point(cfg, v, mmf, damping, guess=guess, **variant)
    return pt.modes[mode - 1]["sigma_per_s"] if pt.trim["levitates"] else None


def _bisect(f, lo, hi, tol):
    """Shrink [lo, hi] to ``tol`` keeping f(lo) != f(hi) (boolean f); returns (lo, hi)."""
    f_lo = f(lo)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if f(mid) == f_lo:
            lo = mid
        else:
            hi = mid
    return lo, hi


def levitation_speed(cfg: Config, mmf_kat: float, v_low: float, v_high: float,
                     tol: float = 0.05) -> float:
    """Lowest speed (to ``tol``) at which the magnets carry the weight, between a speed where
    they do not (``v_low``) and one where they do (``v_high``)."""
    return _bisect(lambda v: coupled_trim(cfg, v, mmf_kat)["levitates"], v_low, v_high, tol)[1]


def crossings(cfg: Config, ds: xr.Dataset, tol: float = 0.05) -> list[dict]:
    """Speeds where sigma changes sign between grid speeds, to ``tol`` (m/s).

    The sign change is bracketed by the grid and refined by Brent's method (bisection-safeguarded
    inverse interpolation, root within tol/2: sigma(v) is smooth). One dict per crossing:
    ``mmf_kat``, ``mode``, ``v_mps``,
    ``direction`` ("unstable" when sigma turns positive with rising speed, "stable" when it
    turns negative). Between a grid speed that does not levitate and one that does, the
    levitation speed is found first by bisection to ``tol`` (``direction`` "levitates", the
    levitating end of the bracket, with the sign of sigma just
    above it in ``unstable``) and a crossing searched between it and the levitating speed.
    """
    variant = {k: bool(ds.attrs[k]) for k in ("wake", "lag", "surge") if k in ds.attrs}
    damping = float(ds.attrs.get("damping_ns_per_m", 0.0))
    out = []
    v = ds.v.values
    for m in ds.mmf.values:
        lev = ds.levitates.sel(mmf=m).values
        thresholds = {j: levitation_speed(cfg, m, v[j], v[j + 1], tol)
                      for j in range(len(v) - 1) if not lev[j] and lev[j + 1]}
        for mode in ds.mode.values.tolist():
            s = list(ds.sigma_per_s.sel(mmf=m, mode=mode).values)
            vs = list(v)
            for j, v_lev in thresholds.items():  # levitation speeds join the grid
                s_lev = _sigma(cfg, v_lev, m, mode, damping, variant)
                out.append({"mmf_kat": float(m), "mode": mode, "v_mps": v_lev,
                            "direction": "levitates", "unstable": bool(s_lev > 0)})
                pos = vs.index(v[j + 1])
                vs.insert(pos, v_lev)
                s.insert(pos, s_lev)
            for j in range(len(vs) - 1):
                a, b = s[j], s[j + 1]
                if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)) \
                        or (a > 0) == (b > 0):
                    continue
                near = ds.sel(mmf=m, v=vs[j + 1])          # levitating grid neighbour
                g = (1e-3 * float(near.z_mm), 1e-3 * float(near.pitch_mrad))
                root = scipy.optimize.brentq(
                    lambda x: _sigma(cfg, x, m, mode, damping, variant, g), vs[j], vs[j + 1],
                    xtol=0.5 * tol)
                out.append({"mmf_kat": float(m), "mode": mode, "v_mps": float(root),
                            "direction": "unstable" if a <= 0 else "stable"})
    return out


def onset(ds: xr.Dataset, cross: list[dict]) -> list[dict]:
    """Per MMF and mode: ``v_mps``, the lowest speed from which the mode grows (a crossing to
    unstable, or the levitation speed when it grows as soon as the vehicle levitates; None if
    it never grows in the map), ``onset_at_levitation``, the speed of the strongest growth on
    the grid and that growth, whether it still grows at the highest speed, ``restabilises``
    (it grows somewhere but not at the top of the map)."""
    out = []
    for m in ds.mmf.values:
        for mode in ds.mode.values.tolist():
            ok = ds.sigma_per_s.sel(mmf=m, mode=mode).dropna("v")
            mine = [c for c in cross if c["mmf_kat"] == float(m) and c["mode"] == mode]
            starts = [(c["v_mps"], c["direction"] == "levitates") for c in mine
                      if c["direction"] == "unstable"
                      or (c["direction"] == "levitates" and c["unstable"])]
            row = {"mmf_kat": float(m), "mode": mode,
                   "v_mps": min(starts)[0] if starts else None,
                   "onset_at_levitation": min(starts)[1] if starts else None,
                   "v_max_growth_mps": None, "sigma_max_per_s": None,
                   "unstable_at_highest": None, "restabilises": None}
            if len(ok):
                k = int(np.argmax(ok.values))
                top = bool(ok.values[-1] > 0)
                row.update(v_max_growth_mps=float(ok.v[k]), sigma_max_per_s=float(ok.values[k]),
                           unstable_at_highest=top,
                           restabilises=bool((ok.values > 0).any()) and not top)
            out.append(row)
    return out


def _num(x):
    x = float(x)
    return x if np.isfinite(x) else None


def map_summary(ds: xr.Dataset, cross: list[dict]) -> dict:
    """The JSON object of ``maglev-drake stability --json`` (module docstring; strict JSON:
    None where a value does not exist)."""
    modes, trims = [], []
    for m in ds.mmf.values:
        for v in ds.v.values:
            d = ds.sel(mmf=m, v=v)
            lev = bool(d.levitates)
            trims.append({"v_mps": float(v), "mmf_kat": float(m),
                          "z_mm": _num(d.z_mm) if lev else None,
                          "pitch_mrad": _num(d.pitch_mrad) if lev else None})
            for mode in ds.mode.values.tolist():
                dm = d.sel(mode=mode)
                modes.append({"v_mps": float(v), "mmf_kat": float(m), "mode": mode,
                              "f_hz": _num(dm.f_hz), "sigma_per_s": _num(dm.sigma_per_s),
                              "zeta": _num(dm.zeta), "levitates": lev})
    return {"modes": modes, "onset": onset(ds, cross), "crossings": cross, "trim": trims,
            "damping_ns_per_m": float(ds.attrs.get("damping_ns_per_m", 0.0))}


def _required_damping(cfg: Config, trim: dict, zeta_min: float, c_max: float,
                      tol: float) -> float:
    """Smallest skyhook c with both modes zeta >= zeta_min at one trim (brentq on c)."""
    def margin(c):
        return min(md["zeta"] for md in modes_at(cfg, trim, c)) - zeta_min

    if margin(0.0) >= 0:
        return 0.0
    lo, hi = 0.0, min(1e3, c_max)
    while margin(hi) < 0:
        if hi >= c_max:
            raise ValueError(f"even c = {c_max} N s/m leaves zeta < {zeta_min}")
        lo, hi = hi, min(2 * hi, c_max)
    return scipy.optimize.brentq(margin, lo, hi, xtol=tol)


def min_damping(cfg: Config, speeds, mmfs, zeta_min: float = 0.02, c_max: float = 2e4,
                tol: float = 0.5, progress: bool = False) -> dict:
    """Smallest skyhook c (N s/m, every SCM, both sides) with both modes zeta >= ``zeta_min``
    at every speed of [min(speeds), max(speeds)] and every MMF of ``mmfs``.

    The required c is found per grid point (brentq to ``tol``), and its maximum over speed is
    refined between the grid neighbours of the worst point (bounded scalar search, 0.05 m/s).
    Returns ``c_ns_per_m``, the worst ``v_mps`` and ``mmf_kat``, ``zeta_worst`` there with that
    c (>= zeta_min - 1e-4), and the per-point requirement ``by_point``.
    """
    from tqdm.auto import tqdm

    speeds, mmfs = sorted(float(v) for v in speeds), [float(m) for m in mmfs]
    need = {}
    for m in mmfs:
        for v in tqdm(speeds, desc=f"damping {m:g} kAt", disable=not progress):
            tr = coupled_trim(cfg, v, m)
            if tr["levitates"]:
                need[(v, m)] = _required_damping(cfg, tr, zeta_min, c_max, tol)
    (v_w, m_w), c_w = max(need.items(), key=lambda kv: kv[1])
    j = speeds.index(v_w)
    lo, hi = speeds[max(j - 1, 0)], speeds[min(j + 1, len(speeds) - 1)]
    if hi > lo:
        r = scipy.optimize.minimize_scalar(
            lambda v: -_required_damping(cfg, coupled_trim(cfg, v, m_w), zeta_min, c_max, tol),
            bounds=(lo, hi), method="bounded", options={"xatol": 0.05})
        if -r.fun > c_w:
            v_w, c_w = float(r.x), float(-r.fun)
    c = c_w + tol
    zeta = min(md["zeta"] for md in modes_at(cfg, coupled_trim(cfg, v_w, m_w), c))
    return {"c_ns_per_m": c, "v_mps": v_w, "mmf_kat": m_w, "zeta_worst": zeta,
            "zeta_min": zeta_min,
            "by_point": [{"v_mps": v, "mmf_kat": m, "c_ns_per_m": cc}
                         for (v, m), cc in need.items()]}
