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
the moving-frame modes of :mod:`maglev_drake.studies.stability` do not. Two engines integrate
it (``engine``): the lengthened Drake diagram in Drake's Simulator, or the compiled engine
(:mod:`maglev_drake.dynamics.compiled_engine`: the same equations, RK5 tableau and steps on a
moving coil window; rigid or suspended, 3-DOF, with the ``[control]`` controller, skyhook or
LQG with its gain schedule, ideal sensors), both from the one kicked reduced state
:func:`kicked_orbit` (the orbit's coil currents j_lo .. j_hi: the Drake diagram's line coils,
the engine's window slots; its last ``n_control`` entries, the Drake controller's states, one
force per SCM or bogie: the engine's actuator states f_1..f_m in the same order;
:func:`window_start`). They differ by
round-off only (the step times k T sum differently), so the fitted sigma and f agree to
~1e-11 (tests/test_design_engine.py). On the compiled engine the orbit itself is shot on the
engine by default (:class:`CompiledPeriodMap`: the Floquet map's reduced state, shift and
steps, each period a compiled run, the actuator states read back at the period's end;
:func:`engine_orbit`): the same Newton iterations from the same guess land on the Drake orbit
to ~1e-9 finite-difference steps, and the whole check costs ~0.4 s instead of the Drake
diagram's seconds (with a controller too: the map equal to the Drake one to ~2e-11, the fit to
~4e-10, tests/test_design_engine.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from maglev_drake.config import Config, ConfigError
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.studies.control_run import control_schedule
from maglev_drake.vehicle_model import ENGINES
from maglev_drake.studies.floquet import (HEAVE_PITCH_Q, FloquetResult, PeriodMap, check_point,
                                          fixed_step_config, floquet_modes, periodic_orbit,
                                          start_guess)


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
    Floquet result it started from; ``engine`` the one that integrated it.
    """

    t: np.ndarray
    dz: np.ndarray
    dpitch: np.ndarray
    modes: list
    fit_end_s: float
    floquet: FloquetResult
    wall_time_s: float
    engine: str = "drake"

    def to_dict(self) -> dict:
        return {"v_mps": self.floquet.v, "mmf_kat": self.floquet.mmf_kat,
                "damping_ns_per_m": self.floquet.damping, "modes": self.modes,
                "duration_s": float(self.t[-1]), "samples": int(len(self.t)),
                "fit_end_s": self.fit_end_s,
                "dz_max_m": float(np.max(np.abs(self.dz))),
                "dpitch_max_rad": float(np.max(np.abs(self.dpitch))),
                "wall_time_s": self.wall_time_s, "engine": self.engine}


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
                   floquet: FloquetResult | None = None, engine: str = "drake") -> FreeVibration:
    """Kick the coupled model off its periodic orbit and fit its free vibration.

    Parameters
    ----------
    cfg, v, mmf_kat, damping, dof : as :func:`floquet_modes`
    duration : simulated time (s)
    kick_z, kick_pitch : initial displacement from the orbit, paper z (m, down) and pitch (rad)
    skip : seconds left out of the fit at the start
    order : matrix-pencil model order (4: the two heave-pitch pairs)
    linear_limit : the fit ends where |dz| or l |dpitch| first exceeds this (m)
    floquet : a :func:`floquet_modes` result at the same point, or an :func:`engine_orbit`
        (computed when None: Floquet's on drake, the engine's orbit on compiled); its period
        map's ``build`` makes the lengthened diagram (e.g. the suspended vehicle's)
    engine : ``"drake"`` (the period map's diagram in Drake's Simulator) or ``"compiled"``
        (:mod:`maglev_drake.dynamics.compiled_engine`, the same equations, tableau and steps,
        3-DOF, the ``[control]`` controller with ideal sensors): both start from
        :func:`kicked_orbit`
    """
    check_engine(cfg, v, mmf_kat, damping, dof, engine)
    if not (np.isfinite(duration) and duration > skip + 3.0):
        raise ConfigError("duration", duration, f"must be a finite time > skip + 3 = {skip + 3} s")
    fl = floquet if floquet is not None else (
        floquet_modes(cfg, v, mmf_kat, damping, dof) if engine == "drake"
        else rigid_engine_orbit(cfg, v, mmf_kat, damping))
    if (fl.v, fl.mmf_kat, fl.damping, fl.dof) != (v, mmf_kat, damping, dof):
        raise ValueError("the Floquet result belongs to another operating point")
    pmap = fl.period_map
    t_wall = time.perf_counter()
    long_cfg = lengthened(cfg, pmap, v, duration)
    s = kicked_orbit(fl, kick_z, kick_pitch)
    n = int(np.floor(duration / pmap.period + 1e-9))
    q = (_drake_samples if engine == "drake" else _compiled_samples)(long_cfg, pmap, s, n)
    t = np.arange(len(q)) * pmap.period
    iz, ip = HEAVE_PITCH_Q[dof]
    dz = z_paper(q[:, 0]) - z_paper(fl.orbit[iz])
    dp = pitch_paper(q[:, 1]) - pitch_paper(fl.orbit[ip])
    lever = max(abs(x) for x in pmap.model.scm_x)
    modes, fit_end = fit_modes(t, dz, dp, pmap.period, skip, order, linear_limit, lever)
    return FreeVibration(t, dz, dp, modes, fit_end, fl, time.perf_counter() - t_wall, engine)


def check_engine(cfg: Config, v, mmf_kat, damping, dof, engine: str) -> None:
    """:func:`check_point` and the engine (before any work): ``drake`` or ``compiled``, the
    compiled engine for the 3-DOF vehicle (with or without its ``[control]`` controller)."""
    check_point(cfg, v, mmf_kat, damping, dof)
    if engine not in ENGINES:
        raise ConfigError("engine", engine, f"must be one of {ENGINES}")
    if engine == "compiled" and dof != 3:
        raise ConfigError("engine", engine, "compiled runs the 3-DOF vehicle; use engine drake")


def lengthened(cfg: Config, pmap, v: float, duration: float) -> Config:
    """``cfg`` with a line that reaches past the front SCM's window at the end of the run
    (module docstring), its coils where they were."""
    model = pmap.model
    front = pmap.x0 + v * duration + max(model.scm_x) + (model.n_slots + 2) * pmap.pitch
    length = max(cfg.ground.track_length, front - model.line.x_first)
    return cfg.replace(ground={"track_length": float(np.ceil(length))})


def kicked_orbit(fl: FloquetResult, kick_z: float, kick_pitch: float) -> np.ndarray:
    """The start of both engines: the orbit's reduced state (:class:`PeriodMap` layout: the
    plant's state, x relative to x0, then the coil currents j_lo .. j_hi, kA) with the body
    kicked by ``kick_z`` (paper z, m) and ``kick_pitch`` (rad)."""
    s = fl.orbit.copy()
    iz, ip = HEAVE_PITCH_Q[fl.dof]
    s[iz] += z_paper(kick_z)
    s[ip] += pitch_paper(kick_pitch)
    return s


def _drake_samples(long_cfg: Config, pmap, s, n: int) -> np.ndarray:
    """Body (z, pitch) (Drake axes) at t_k = k T, k = 0..n, of the lengthened diagram from the
    reduced state ``s`` (loaded by the period map)."""
    diagram, h = pmap.build(long_cfg, pmap.v, pmap.mmf_kat, pmap.dof, damping=pmap.damping,
                            schedule=control_schedule(pmap.cfg, pmap.mmf_kat))
    if h.coils.model.line.x_first != pmap.model.line.x_first:
        raise RuntimeError("the lengthened line moved its coils")
    simulator = Simulator(diagram)
    ApplySimulatorConfig(fixed_step_config(pmap.period, pmap.period / pmap.steps)[1], simulator)
    ctx = simulator.get_mutable_context()
    pctx = h.plant.GetMyMutableContextFromRoot(ctx)
    control = diagram.GetSubsystemByName("control") if pmap.n_control else None
    pmap.load(s, ctx, pctx, h.coils.GetMyMutableContextFromRoot(ctx),
              None if control is None else control.GetMyMutableContextFromRoot(ctx))
    iq = list(HEAVE_PITCH_Q[pmap.dof])
    out = np.empty((n + 1, 2))
    simulator.Initialize()
    for k in range(n + 1):
        if k:
            simulator.AdvanceTo(k * pmap.period)
        out[k] = h.plant.GetPositions(pctx)[iq]
    return out


def window_start(pmap, d, s) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """(body state, window currents, base coil, actuator states) of the compiled engine ``d``
    from the reduced state ``s``: the plant's state with x + x0, coils j_lo .. j_hi in their
    window slots (the others carry no current, as :meth:`PeriodMap.load` leaves them), and the
    last ``n_control`` entries (the Drake controller's context: one force per SCM or bogie, in
    the engine's order of f_1..f_m) as the engine's actuator states."""
    from maglev_drake.dynamics import compiled_control as cc
    from maglev_drake.dynamics import compiled_engine as ce

    body = np.array(s[:pmap.n_plant], float)
    body[pmap.x_index] += pmap.x0
    base = int(ce._base(d, body))
    W = int(d.line[3])
    lo = pmap.j_lo - base
    if lo < 0 or lo + pmap.n_coils > W:
        raise RuntimeError(f"the orbit's coils {pmap.j_lo}..{pmap.j_hi} lie outside the "
                           f"engine's window from coil {base} ({W} coils)")
    i = np.zeros(W)
    i[lo:lo + pmap.n_coils] = s[pmap.n_plant:pmap.n_plant + pmap.n_coils]
    nc = pmap.n_control
    if nc != cc.n_states(d.control):
        raise RuntimeError(f"the map carries {nc} actuator states, the engine "
                           f"{cc.n_states(d.control)}")
    return body, i, base, np.array(s[pmap.size - nc:pmap.size], float)


def engine_data(cfg: Config, pmap):
    """The compiled engine's data of ``pmap``'s diagram on ``cfg``'s line (its coils where
    ``pmap``'s are): the same SCMs, landing wheels (none on the suspended Floquet diagram),
    skyhook and ``[control]`` controller (the LQG with the map's gain schedule,
    :func:`~maglev_drake.studies.control_run.control_schedule` of ``pmap.cfg``)."""
    from maglev_drake.dynamics import compiled_engine as ce
    from maglev_drake.em.coupled_model import coupled_model

    model = coupled_model(cfg, pmap.mmf_kat)
    if model.line.x_first != pmap.model.line.x_first:
        raise RuntimeError("the lengthened line moved its coils")
    d = ce.pack(cfg, model, damping=pmap.damping,
                schedule=control_schedule(pmap.cfg, pmap.mmf_kat))
    return d._replace(wheels=np.zeros(0)) if cfg.suspension.enabled else d


def _compiled_samples(long_cfg: Config, pmap, s, n: int) -> np.ndarray:
    """:func:`_drake_samples` on the compiled engine (:func:`engine_data`); fixed steps T / N,
    every N-th step logged. A run that leaves the stroke or the table ends the samples there."""
    from maglev_drake.dynamics import compiled_engine as ce

    d = engine_data(long_cfg, pmap)
    body, i, base, f = window_start(pmap, d, s)
    er = ce.run(d, body, i, base, pmap.period / pmap.steps, n * pmap.period, f)
    rows = er.body[::pmap.steps]
    if er.steps == er.n_steps and not np.isclose(er.t[-1], n * pmap.period, rtol=1e-12):
        raise RuntimeError(f"the engine's steps missed t = {n * pmap.period} s")
    return rows[:, list(HEAVE_PITCH_Q[pmap.dof])]


class CompiledPeriodMap(PeriodMap):
    """:class:`PeriodMap` whose one-period run is the compiled engine's: the Drake map
    ``pmap``'s reduced state, coil-index shift, line, steps and finite-difference steps, each
    period integrated by :func:`~maglev_drake.dynamics.compiled_engine.run` from
    :func:`window_start` (the same equations and steps: the same map to round-off), the
    controller's actuator states, when there is one, the last ``n_control`` entries both ways."""

    def __init__(self, pmap: PeriodMap):
        vars(self).update(vars(pmap))
        self.engine = engine_data(pmap.cfg, pmap)
        self.evaluations = 0

    def __call__(self, s, record=None):
        """S(X(T)) from reduced state ``s`` (no step record on the engine)."""
        from maglev_drake.dynamics import compiled_engine as ce

        if record is not None:
            raise ValueError("the compiled period map records no steps")
        d = self.engine
        body, i, base, f = window_start(self, d, s)
        er = ce.run(d, body, i, base, self.period / self.steps, self.period, f)
        self.evaluations += 1
        lo = self.j_lo + 1 - int(er.base[-1])       # coil j_lo + 1 in the last window
        if er.steps < er.n_steps or lo < 0 or lo + self.n_coils > int(d.line[3]):
            raise RuntimeError("the compiled period left the stroke, the table or its window")
        end = er.x[-1]
        plant = end[:self.n_plant].copy()
        plant[self.x_index] -= self.x0 + self.pitch
        return np.concatenate([plant, end[self.n_plant + lo:self.n_plant + lo + self.n_coils],
                               end[end.size - self.n_control:]])


def engine_orbit(pmap: PeriodMap, guess) -> FloquetResult:
    """The periodic orbit of ``pmap``'s diagram by Newton shooting
    (:func:`~maglev_drake.studies.floquet.periodic_orbit`) on its :class:`CompiledPeriodMap`
    from ``guess``: an orbit-only :class:`FloquetResult` (``modes`` empty, ``monodromy`` the
    engine's at the guess, ``period_map`` the Drake map), the start of :func:`free_vibration`."""
    t0 = time.perf_counter()
    cmap = CompiledPeriodMap(pmap)
    phi = cmap.monodromy(guess)
    orbit, iterations, residual = periodic_orbit(cmap, guess, phi)
    return FloquetResult(
        v=float(pmap.v), mmf_kat=float(pmap.mmf_kat), damping=float(pmap.damping),
        dof=int(pmap.dof), period_s=pmap.period, steps_per_period=pmap.steps, modes=[],
        trim={"x0_m": pmap.x0}, electrical_exponents=[], newton_iterations=iterations,
        residual=residual, period_runs=cmap.evaluations,
        wall_time_s=time.perf_counter() - t0, orbit=orbit, monodromy=phi, period_map=pmap)


def rigid_engine_orbit(cfg: Config, v: float, mmf_kat: float, damping: float = 0.0):
    """:func:`engine_orbit` of the rigid 3-DOF vehicle from :func:`floquet_modes`'s start
    (the mean-force trim with its periodic steady currents)."""
    z, pitch = start_guess(cfg, v, mmf_kat, 3)
    pmap = PeriodMap(cfg, v, mmf_kat, damping, 3)
    return engine_orbit(pmap, pmap.initial_guess(z, pitch))
