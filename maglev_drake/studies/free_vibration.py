"""Free vibration of the coupled Drake model about its coupled trim, and its modal fit.

The time-domain check of the Floquet modes (:mod:`maglev_drake.studies.floquet`): start the
coupled diagram on its periodic orbit (the coupled trim with its own coil currents, from
Newton shooting), kick the body by ``kick_z`` (paper z, down) and ``kick_pitch`` (nose up),
and integrate ``duration`` seconds with Drake's Simulator, nonlinear, every coil of the line
as state. The line is lengthened (``ground.track_length``) so the vehicle never runs off it;
the coils keep their positions (the line starts at the same x), the extra ones lie ahead and
carry no current until a magnet reaches them.

Ripple removal: the state is sampled once per coil period, t_k = k T (T = p / v), where the
unperturbed orbit is back at its initial state; the forced ripple at n v / p becomes a
constant and dz_k = z(t_k) - z_orbit(0), dpitch_k likewise, is the free motion alone. For
small motion dz_k = sum_i a_i mu_i^k: a sum of damped exponentials in k, which the matrix pencil
method (Hua & Sarkar 1990) fits with both channels sharing the poles: block-Hankel matrices of
the two channels (each scaled to unit RMS) stacked, SVD truncated to the model order
(``order``: 4 = two conjugate pairs), poles = eigenvalues of pinv(V1) V2 of the shifted right
singular vectors. lambda = ln(pole) / T, f = Im lambda / 2 pi, sigma = Re lambda. The first
``skip`` seconds are dropped (the kick's electrical transients decay like exp(-t / tau)), and
the fit ends where the motion leaves the linear range: at the first sample with |dz| or
l |dpitch| (l = max |X_i|) above ``linear_limit`` (1 mm by default; a growing mode with
sigma = 0.28 1/s takes a 0.1 mm kick to 27 mm in 20 s, where the frequency has dropped 2 %).

Integration: the same fixed-step RK5 of T / N as the Floquet map (steps land on every t_k), so
both share its error (:data:`maglev_drake.studies.floquet.MIN_STEPS`: < 1e-5 from N = 8 on);
the moving-frame modes of :mod:`maglev_drake.studies.stability` do not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from maglev_drake.config import Config, ConfigError
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.studies.floquet import (HEAVE_PITCH_Q, FloquetResult, check_point,
                                          fixed_step_config, floquet_modes)


def matrix_pencil(y, order: int, pencil: int | None = None):
    """Shared poles of the columns of ``y`` (K x channels) as sums of ``order`` exponentials.

    Returns the poles (complex, per sample). ``pencil`` (default K / 3) is the pencil parameter.
    """
    y = np.asarray(y, float)
    k = len(y)
    L = k // 3 if pencil is None else pencil
    if not order < L < k - order:
        raise ValueError(f"too few samples ({k}) for order {order}")
    blocks = []
    for c in range(y.shape[1]):
        col = y[:, c] / np.sqrt(np.mean(y[:, c] ** 2))
        blocks.append(np.lib.stride_tricks.sliding_window_view(col, L + 1))
    H = np.vstack(blocks)                                   # (channels (K - L), L + 1)
    _, _, vh = np.linalg.svd(H, full_matrices=False)
    V = vh[:order].T
    return np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])


@dataclass
class FreeVibration:
    """A free-vibration run and its fit.

    ``t`` (s), ``dz`` (m), ``dpitch`` (rad): the once-per-period samples minus the orbit's
    state. ``modes``: the fitted oscillatory poles, dicts ``mode`` (1, 2 by frequency),
    ``f_hz``, ``sigma_per_s``, ``zeta``, fitted over [skip, ``fit_end_s``]. ``floquet``: the
    Floquet result it started from.
    """

    t: np.ndarray
    dz: np.ndarray
    dpitch: np.ndarray
    modes: list
    fit_end_s: float
    floquet: FloquetResult
    wall_time_s: float

    def to_dict(self) -> dict:
        return {"v_mps": self.floquet.v, "mmf_kat": self.floquet.mmf_kat,
                "damping_ns_per_m": self.floquet.damping, "modes": self.modes,
                "duration_s": float(self.t[-1]), "samples": int(len(self.t)),
                "fit_end_s": self.fit_end_s,
                "dz_max_m": float(np.max(np.abs(self.dz))),
                "dpitch_max_rad": float(np.max(np.abs(self.dpitch))),
                "wall_time_s": self.wall_time_s}


def fit_modes(t, dz, dpitch, period, skip=0.5, order=4, linear_limit=np.inf, lever=1.0):
    """Fitted modes of once-per-period samples (see the module docstring)."""
    out = np.flatnonzero((np.abs(dz) > linear_limit) | (lever * np.abs(dpitch) > linear_limit))
    end = t[out[0]] if len(out) else np.inf
    keep = (t >= skip) & (t < end)
    if not keep.any() or t[keep][-1] - skip < 3.0:
        raise ValueError(f"the motion leaves the linear range ({linear_limit} m) at t = "
                         f"{end:.2f} s, too early for a fit: kick less")
    poles = matrix_pencil(np.column_stack([dz[keep], dpitch[keep]]), order)
    lam = np.log(poles.astype(complex)) / period
    modes = [{"f_hz": float(e.imag / (2 * np.pi)), "sigma_per_s": float(e.real),
              "zeta": float(-e.real / abs(e))}
             for e in lam if e.imag > 1e-6]
    modes.sort(key=lambda m: m["f_hz"])
    for i, m in enumerate(modes, 1):
        m["mode"] = i
    return modes, float(t[keep][-1])


def free_vibration(cfg: Config, v: float, mmf_kat: float, damping: float = 0.0, dof: int = 3,
                   duration: float = 20.0, kick_z: float = 1e-4, kick_pitch: float = 1e-4,
                   skip: float = 0.5, order: int = 4, linear_limit: float = 1e-3,
                   floquet: FloquetResult | None = None) -> FreeVibration:
    """Kick the coupled model off its periodic orbit and fit its free vibration.

    Parameters
    ----------
    cfg, v, mmf_kat, damping, dof : as :func:`floquet_modes`
    duration : simulated time (s)
    kick_z, kick_pitch : initial displacement from the orbit, paper z (m, down) and pitch (rad)
    skip : seconds left out of the fit at the start
    order : matrix-pencil model order (4: the two heave-pitch pairs)
    linear_limit : the fit ends where |dz| or l |dpitch| first exceeds this (m)
    floquet : a :func:`floquet_modes` result at the same point (computed when None); its
        period map's ``build`` makes the lengthened diagram (e.g. the suspended vehicle's)
    """
    check_point(cfg, v, mmf_kat, damping, dof)
    if not (np.isfinite(duration) and duration > skip + 3.0):
        raise ConfigError("duration", duration, f"must be a finite time > skip + 3 = {skip + 3} s")
    fl = floquet_modes(cfg, v, mmf_kat, damping, dof) if floquet is None else floquet
    if (fl.v, fl.mmf_kat, fl.damping, fl.dof) != (v, mmf_kat, damping, dof):
        raise ValueError("the Floquet result belongs to another operating point")
    pmap = fl.period_map
    t_wall = time.perf_counter()
    model = pmap.model
    # the line reaches past the front SCM's window at the end of the run
    front = pmap.x0 + v * duration + max(model.scm_x) + (model.n_slots + 2) * pmap.pitch
    length = max(cfg.ground.track_length, front - model.line.x_first)
    long_cfg = cfg.replace(ground={"track_length": float(np.ceil(length))})
    diagram, h = pmap.build(long_cfg, v, mmf_kat, dof, damping=damping)
    if h.coils.model.line.x_first != model.line.x_first:
        raise RuntimeError("the lengthened line moved its coils")
    simulator = Simulator(diagram)
    ApplySimulatorConfig(fixed_step_config(pmap.period, pmap.period / pmap.steps)[1], simulator)
    ctx = simulator.get_mutable_context()
    pctx = h.plant.GetMyMutableContextFromRoot(ctx)
    s = fl.orbit.copy()
    iz, ip = HEAVE_PITCH_Q[dof]
    s[iz] += z_paper(kick_z)
    s[ip] += pitch_paper(kick_pitch)
    pmap.load(s, ctx, pctx, h.coils.GetMyMutableContextFromRoot(ctx))
    n = int(np.floor(duration / pmap.period + 1e-9))
    t = np.arange(n + 1) * pmap.period
    dz, dp = np.empty(n + 1), np.empty(n + 1)
    simulator.Initialize()
    for k in range(n + 1):
        if k:
            simulator.AdvanceTo(t[k])
        q = h.plant.GetPositions(pctx)
        dz[k] = z_paper(q[iz]) - z_paper(fl.orbit[iz])
        dp[k] = pitch_paper(q[ip]) - pitch_paper(fl.orbit[ip])
    lever = max(abs(x) for x in model.scm_x)
    modes, fit_end = fit_modes(t, dz, dp, pmap.period, skip, order, linear_limit, lever)
    return FreeVibration(t, dz, dp, modes, fit_end, fl, time.perf_counter() - t_wall)
