"""Electromechanical heave-pitch modes of the coupled Drake model by Floquet analysis.

The coupled diagram (:func:`maglev_drake.dynamics.builders.build_coupled_diagram`: the car
body and every ground-coil current of the line as continuous state) is not time-invariant in
any frame Drake can linearise: the coupling of SCM k with coil j depends on x_k - x_j, and x
grows. But the line is periodic with the coil pitch p, so at constant mean speed v the motion
of the trimmed vehicle is a *periodic orbit with an index shift*: after T = p / v the body has
advanced one pitch and every state maps onto itself with coil j's current taken by coil j + 1,

    S(X(T)) = X(0),   S: x -> x - p, i_j -> i_{j+1}.

Small motions about the orbit obey the linear T-periodic variational equation; its monodromy
matrix Phi = S dX(T)/dX(0) has eigenvalues mu (Floquet multipliers) and the motions grow like
mu^(t/T), i.e. with exponents lambda = ln(mu) / T (principal branch: |Im lambda| < pi / T,
far above 2 Hz for any speed this model runs). A heave-pitch mode is a pair lambda = sigma +-
i 2 pi f: growth rate sigma = Re lambda (> 0 growing), damping ratio zeta = -Re lambda /
|lambda|, frequency f = |Im lambda| / 2 pi.

Why this route (issue 8, item 2) and not a moving-frame LeafSystem linearised with
``Linearize``: it analyses the very diagram the time-domain runs integrate, with no second
model of the physics (window, taper, wake, both EMF terms, the x-pitch inertia coupling of the
3-DOF joints) that could disagree with it; the moving-frame matrix H(Omega) of
:mod:`maglev_drake.studies.stability` is then an independent check, not a copy.

What is computed, all through Drake's ``Simulator`` (fixed-step RK5 of T / N, N >= 8 whole
steps per period and no longer than the coupled model's time-domain step of
:data:`maglev_drake.studies.simulate.INTEGRATOR`; a fixed-step map is a smooth function of its
initial state, an error-controlled one is not):

* The reduced state: the plant's state (x relative to the orbit's phase x0) and the currents
  of the coils j_lo .. j_hi that any SCM's coupling window (:func:`coil_window.first_slot`,
  ``n_slots`` per SCM) reaches during [0, T]. Coils behind j_lo only decay, di/dt = -i / tau,
  and are coupled to nothing again: they add multipliers exp(-T / tau) to a block-triangular
  Phi and are left out. The coil ahead of j_hi carries no current at 0 (it has not met a
  magnet); at T its value fills the last slot.
* The coupled trim (periodic orbit) by Newton shooting: unknowns all of the reduced state but
  x (the phase condition x(0) = x0); equations S(X(T)) = X(0) for all but x_dot, which the
  conserved longitudinal momentum makes periodic once the pitch rate is (x is free, no
  longitudinal force; the x equation fixes the mean speed to v). Start: the mean-force trim
  (:func:`maglev_drake.studies.modes.trim`) with the periodic steady currents at that pose.
  The Jacobian is Phi - I from the first monodromy; chord iterations reuse it.
* Phi by central finite differences, one Simulator run of one period per column and sign, with
  steps scaled to the state's units (1 um / 1 urad, 10 um/s, 10 mA); the modes change by
  < 1e-7 relative when all steps are scaled by 0.1 or 10. The eigenproblem is solved on
  D^-1 Phi D (D = those steps).
* Multipliers: two at 1 (the phase along the orbit and the longitudinal momentum), one 0 per
  slot that always enters empty, the electrical ones near exp(-T / tau) and the two heave-pitch
  pairs. The two oscillatory pairs with the largest Re lambda are the heave-pitch modes (the
  electrical exponents sit near -1 / tau = -39 1/s); sorted by frequency, mode 1 and 2.
* Mode shapes: the eigenvector's heave and pitch parts normalised as
  :mod:`maglev_drake.studies.modes` does (``heave**2 + (l pitch)**2 = 1``, larger share positive,
  l = max |X_i|), and the complex ratio heave / pitch (m/rad) as magnitude and phase.
* Trim: the mean of z and pitch over the orbit's period (trapezoid over the N steps; exact for
  the periodic orbit's harmonics below N / 2).

Skyhook dampers (``damping`` = c > 0, N s/m per SCM position and side,
:mod:`maglev_drake.dynamics.systems.skyhook_damper_system`) are added to the diagram by the
builder and enter the orbit and the monodromy like any other force; so does the ``[control]``
controller (:mod:`maglev_drake.dynamics.systems.control_system`), whose actuator forces (N)
are then the last entries of the reduced state (finite-difference step 1e-3 N).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from maglev_drake.config import Config, ConfigError, check_damping, check_mmf, check_speed
from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.em.coupled_model import steady_currents
from maglev_drake.em.coil_window import first_slot
from maglev_drake.dynamics.vehicle import DOFS, paper_kinematics, paper_state
from maglev_drake.studies.modes import _Q_VERTICAL, _shape
from maglev_drake.studies.control_run import control_schedule

# Position index of the plant's x per dof (vehicle.py's layouts); its velocity sits at
# num_positions + the same index (also with the suspension's bogie joints after the body's).
X_INDEX = {3: 0, 6: 3}
# Position indices of the body's z and pitch (Drake axes) in the plant's state, per dof.
HEAVE_PITCH_Q = {dof: q[1:] for dof, q in _Q_VERTICAL.items()}
# Fewest RK5 steps per coil period. The coil currents are driven at n v / p: with the time-domain
# model's 5 ms steps a period gets N = 6 at 14 m/s (sigma within 1e-4 of N = 20) but N = 3 at
# 30 m/s (0.8 % off) and N = 1 at 100 m/s, where sigma even changes sign (-0.018 instead of
# +0.022 1/s); from N = 8 on f and sigma change by < 1e-5 relative (N = 16) at 14-100 m/s.
MIN_STEPS = 8
# Finite-difference steps: positions (m, rad), velocities (m/s, rad/s), coil currents (kA).
FD_STEP = (1e-6, 1e-5, 1e-5)
FD_STEP_CONTROL = 1e-3   # actuator forces (N): ~ c x the velocity step at c = 100 N s/m
# Newton shooting stops when every residual is below this many finite-difference steps.
NEWTON_TOL = 1e-2
NEWTON_MAX = 20
# |lambda| (1/s) below which an exponent is one of the two trivial ones (phase along the orbit,
# longitudinal momentum: mu = 1, a Jordan pair that finite differences split by ~1e-3 1/s).
TRIVIAL = 0.1


def check_point(cfg, v, mmf_kat, damping, dof):
    """Raise :class:`ConfigError` for a bad operating point (before any work)."""
    check_speed("v", v, cfg)
    check_mmf("mmf_kat", mmf_kat)
    check_damping("damping", damping)
    if dof not in DOFS:
        raise ConfigError("dof", dof, f"must be one of {DOFS}")


def fixed_step_config(period: float, max_step: float | None = None):
    """(steps per period N, SimulatorConfig) of fixed-step RK5 with step T / N <= max_step;
    by default N >= :data:`MIN_STEPS` and T / N <= the coupled model's time-domain step."""
    from maglev_drake.studies.simulate import INTEGRATOR

    scheme, cap, _, _ = INTEGRATOR["coupled"]
    if max_step is None:
        n = max(MIN_STEPS, math.ceil(period / cap - 1e-9))
    else:
        n = max(1, math.ceil(period / max_step - 1e-9))
    return n, SimulatorConfig(integration_scheme=scheme, max_step_size=period / n,
                              use_error_control=False)


def period_window(model, scm_x, x0: float, spare: int = 0) -> tuple[int, int]:
    """First and last coil any SCM window reaches while the body moves one pitch from ``x0``
    (``spare`` more coils at each end); ValueError where that leaves the line."""
    lo = min(first_slot(model.line, x0 + X, model.cut)[0] for X in scm_x) - spare
    hi = max(first_slot(model.line, x0 + X + model.line.pitch, model.cut)[0]
             for X in scm_x) + model.n_slots - 1 + spare
    if lo < 0 or hi + 1 >= model.line.n_coils:
        raise ValueError(f"x0 = {x0} m puts the coupling window off the line")
    return lo, hi


class PeriodMap:
    """The coupled diagram's one-period map with the coil-index shift, on the reduced state.

    Reduced state ``s``: the plant's state (x minus ``x0``; Drake axes and units), then the
    currents (kA) of coils ``j_lo .. j_hi`` of the line. ``__call__(s)`` integrates one period
    T = p / v from s (the other coils idle) and returns S(X(T)) in the same layout.
    ``build`` makes the diagram (default :func:`build_coupled_diagram`; same call).
    """

    def __init__(self, cfg: Config, v: float, mmf_kat: float, damping: float = 0.0,
                 dof: int = 3, x0: float = 0.0, max_step: float | None = None, build=None):
        self.cfg, self.v, self.mmf_kat, self.damping, self.dof = cfg, v, mmf_kat, damping, dof
        self.build = build_coupled_diagram if build is None else build
        # the map of the deterministic loop: simulated sensors (time runs) enter as control_law's
        self.diagram, self.handles = self.build(cfg.replace(control={"sensors": "ideal"}), v,
                                                mmf_kat, dof, damping=damping,
                                                schedule=control_schedule(cfg, mmf_kat))
        model = self.handles.coils.model
        self.model, self.x0 = model, float(x0)
        self.pitch = model.line.pitch
        self.period = self.pitch / v
        self.steps, sim_config = fixed_step_config(self.period, max_step)
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(sim_config, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = self.handles.plant.GetMyMutableContextFromRoot(self.context)
        self.coil_context = self.handles.coils.GetMyMutableContextFromRoot(self.context)
        # coils any SCM window reaches during [0, T] (the body moves one pitch)
        self.j_lo, self.j_hi = period_window(model, model.scm_x, x0)
        self.n_plant = self.handles.plant.num_multibody_states()
        self.n_coils = self.j_hi - self.j_lo + 1
        nq = self.handles.plant.num_positions()
        self.x_index, self.xdot_index = X_INDEX[dof], nq + X_INDEX[dof]
        self.control = next((sys for sys in self.diagram.GetSystems()
                             if sys.get_name() == "control"), None)
        self.n_control = 0 if self.control is None else self.control.num_continuous_states()
        self.fd_step = np.concatenate([np.full(nq, FD_STEP[0]),
                                       np.full(self.n_plant - nq, FD_STEP[1]),
                                       np.full(self.n_coils, FD_STEP[2]),
                                       np.full(self.n_control, FD_STEP_CONTROL)])
        self.evaluations = 0

    @property
    def size(self) -> int:
        return self.n_plant + self.n_coils + self.n_control

    def initial_guess(self, z, pitch):
        """Reduced state at paper pose (z, pitch) moving at v, with the steady currents there."""
        plant = paper_state(self.dof, z, pitch, x=0.0, x_dot=self.v)
        i = steady_currents(self.model, self.cfg, self.v, z, pitch, self.x0)
        return np.concatenate([plant, i[self.j_lo:self.j_hi + 1], np.zeros(self.n_control)])

    def load(self, s, context=None, plant_context=None, coil_context=None, control_context=None):
        """Write reduced state ``s`` into a root context (default: this map's own; another
        diagram's needs a line with the same coil positions, and its controller's context)."""
        ctx = self.context if context is None else context
        pctx = self.plant_context if plant_context is None else plant_context
        cctx = self.coil_context if coil_context is None else coil_context
        ctx.SetTime(0.0)
        plant = np.array(s[:self.n_plant], float)
        plant[self.x_index] += self.x0
        pctx.get_mutable_continuous_state_vector().SetFromVector(plant)  # [q; v]
        i = np.zeros(cctx.num_continuous_states())
        i[self.j_lo:self.j_hi + 1] = s[self.n_plant:self.n_plant + self.n_coils]
        cctx.get_mutable_continuous_state_vector().SetFromVector(i)
        if self.n_control:
            (self.control.GetMyMutableContextFromRoot(ctx) if control_context is None
             else control_context).SetContinuousState(s[self.n_plant + self.n_coils:])

    def __call__(self, s, record=None):
        """S(X(T)) from reduced state ``s``; ``record(t, plant_state)`` is called at each step."""
        self.load(s)
        if record is not None:
            def monitor(ctx):
                record(ctx.get_time(), self.handles.plant.GetPositionsAndVelocities(
                    self.handles.plant.GetMyContextFromRoot(ctx)).copy())
            self.simulator.set_monitor(monitor)
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self.period)
        if record is not None:
            self.simulator.clear_monitor()
        self.evaluations += 1
        plant = self.handles.plant.GetPositionsAndVelocities(self.plant_context).copy()
        plant[self.x_index] -= self.x0 + self.pitch
        i = self.coil_context.get_continuous_state_vector().CopyToVector()
        u = (self.control.GetMyContextFromRoot(self.context).get_continuous_state_vector()
             .CopyToVector() if self.n_control else np.zeros(0))
        return np.concatenate([plant, i[self.j_lo + 1:self.j_hi + 2], u])

    def monodromy(self, s):
        """Phi = d S(X(T)) / d X(0) at ``s`` by central differences (size x size)."""
        phi = np.empty((self.size, self.size))
        for k, h in enumerate(self.fd_step):
            e = np.zeros(self.size)
            e[k] = h
            phi[:, k] = (self(s + e) - self(s - e)) / (2 * h)
        return phi


@dataclass
class FloquetResult:
    """Floquet modes of the coupled model at one operating point (see the module docstring).

    ``modes``: dicts with ``mode`` (1, 2 by frequency), ``f_hz``, ``sigma_per_s`` (Re lambda,
    > 0 growing), ``zeta`` (-Re lambda / |lambda|), ``omega_rad_s`` (|lambda|), ``multiplier``
    (|mu|, arg mu in rad) and ``shape`` (``heave`` m, ``pitch`` rad, normalised;
    ``heave_per_pitch_m_per_rad`` and ``phase_deg``: the complex ratio heave / pitch).
    ``trim``: the periodic orbit's mean ``z_m`` (paper, down) and ``pitch_rad`` (nose up), and
    its state at x = x0. ``orbit``: the reduced state of the orbit at x0 (:class:`PeriodMap`
    layout); ``period_map``: the map itself (not serialised).
    """

    v: float
    mmf_kat: float
    damping: float
    dof: int
    period_s: float
    steps_per_period: int
    modes: list
    trim: dict
    electrical_exponents: list
    newton_iterations: int
    residual: float
    period_runs: int
    wall_time_s: float
    orbit: np.ndarray = field(repr=False)
    monodromy: np.ndarray = field(repr=False)
    period_map: PeriodMap = field(repr=False)

    def to_dict(self) -> dict:
        """Strict-JSON-able summary (no arrays beyond short lists, no NaN)."""
        return {"v_mps": self.v, "mmf_kat": self.mmf_kat, "damping_ns_per_m": self.damping,
                "dof": self.dof, "model": "coupled (Floquet, Drake Simulator)",
                "levitates": True,
                "period_s": self.period_s, "steps_per_period": self.steps_per_period,
                "modes": self.modes, "trim": self.trim,
                "electrical_exponents_per_s": self.electrical_exponents,
                "newton_iterations": self.newton_iterations,
                "shooting_residual": self.residual, "period_runs": self.period_runs,
                "wall_time_s": self.wall_time_s}


def periodic_orbit(pmap: PeriodMap, guess, jacobian=None):
    """Newton (chord) shooting for S(X(T)) = X(0); returns (orbit, iterations, residual).

    Residuals and unknowns are scaled by the finite-difference steps; the residual returned is
    the largest scaled one (in units of those steps)."""
    d = pmap.fd_step
    rows = np.array([k for k in range(pmap.size) if k != pmap.xdot_index])
    cols = np.array([k for k in range(pmap.size) if k != pmap.x_index])
    s = np.array(guess, float)

    def inverse(phi):
        J = (phi - np.eye(pmap.size))[np.ix_(rows, cols)] * (d[cols] / d[rows, None])
        return np.linalg.inv(J)

    inv = inverse(pmap.monodromy(s) if jacobian is None else jacobian)
    res_old = np.inf
    for it in range(1, NEWTON_MAX + 1):
        r = ((pmap(s) - s) / d)[rows]
        res = float(np.max(np.abs(r)))
        if res < NEWTON_TOL:
            break
        if res > 0.3 * res_old:  # the chord converges slowly: a fresh Jacobian
            inv = inverse(pmap.monodromy(s))
        s[cols] -= d[cols] * (inv @ r)
        res_old = res
    else:
        raise RuntimeError(f"periodic orbit not found: residual {res:.3g} steps after "
                           f"{NEWTON_MAX} iterations")
    return s, it, res


def _orbit_mean(pmap: PeriodMap, s):
    """Mean paper (z, pitch) over one period of the orbit from ``s`` (trapezoid over steps)."""
    t, x = [], []
    pmap(s, record=lambda tt, xx: (t.append(tt), x.append(xx)))
    t, x = np.asarray(t), np.asarray(x)
    kin = paper_kinematics(x, pmap.dof)
    mean = [float(np.trapezoid(np.asarray(a, float), t) / (t[-1] - t[0]))
            for a in (kin.z, kin.pitch)]
    return mean


def exponents(phi, fd_step, period):
    """Floquet multipliers and exponents of a monodromy (eigen of D^-1 Phi D); the eigenvectors
    in the state's units. Zero multipliers (slots entering empty) are dropped."""
    mu, w = np.linalg.eig((phi / fd_step[:, None]) * fd_step[None, :])
    keep = np.abs(mu) > 1e-12
    mu, w = mu[keep], w[:, keep] * fd_step[:, None]
    return mu, np.log(mu.astype(complex)) / period, w


def select_modes(lam, vec, dof, lever, nq, n=2):
    """The ``n`` heave-pitch modes among the exponents: the oscillatory ones (Im > 0) with the
    largest real parts, leaving out the trivial exponents (|lambda| < TRIVIAL: phase, momentum).
    Returns (modes sorted by frequency, remaining oscillatory/real exponents)."""
    osc = [k for k in range(len(lam)) if lam[k].imag > 0 and abs(lam[k]) > TRIVIAL]
    osc.sort(key=lambda k: -lam[k].real)
    if len(osc) < n:
        raise RuntimeError(f"found {len(osc)} oscillatory Floquet exponents, need {n}")
    modes = []
    iq = HEAVE_PITCH_Q[dof]
    for k in osc[:n]:
        e = complex(lam[k])
        heave, pitch = _shape(vec[:nq, k], dof, lever)
        zc, pc = z_paper(vec[iq[0], k]), pitch_paper(vec[iq[1], k])
        ratio = zc / pc
        modes.append({"f_hz": e.imag / (2 * np.pi), "sigma_per_s": e.real,
                      "zeta": -e.real / abs(e) + 0.0, "omega_rad_s": abs(e),
                      "shape": {"heave": float(heave), "pitch": float(pitch),
                                "heave_per_pitch_m_per_rad": float(abs(ratio)),
                                "phase_deg": float(np.degrees(np.angle(ratio)))}})
    modes.sort(key=lambda m: m["f_hz"])
    for i, m in enumerate(modes, 1):
        m["mode"] = i
    others = [complex(lam[k]) for k in range(len(lam))
              if k not in osc[:n] and lam[k].imag >= 0 and abs(lam[k]) > TRIVIAL]
    return modes, others


class NoLevitation(ValueError):
    """The magnets cannot carry the weight at this point: no trim, no orbit, no modes."""


def start_guess(cfg: Config, v: float, mmf_kat: float, dof: int = 3):
    """Paper (z, pitch) to start the shooting from: the mean-force trim; where its solver
    stalls (it does at some speeds, e.g. 20 m/s), a least-squares solve of the same balance
    from the level-body heave balance. :class:`NoLevitation` if the magnets cannot carry the
    weight."""
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.modes import _balance, trim

    curves = curves_for(cfg, v, mmf_kat)
    try:
        return trim(cfg, curves, dof)
    except ValueError as e:
        if "cannot carry" in str(e):
            raise NoLevitation(str(e)) from None
    veh = cfg.vehicle
    lift = np.array([2 * curves.force(np.full(len(veh.scm_x), z)).sum() for z in curves.z])
    z_level = curves.z[np.argmax(lift + veh.mass * veh.gravity <= 0)]
    sol = scipy.optimize.least_squares(_balance, [z_level, 0.0], args=(cfg, curves, dof),
                                       x_scale=[1e-3, 1e-3], xtol=1e-14)
    return float(sol.x[0]), float(sol.x[1])


def floquet_modes(cfg: Config, v: float, mmf_kat: float, damping: float = 0.0, dof: int = 3,
                  max_step: float | None = None, x0: float = 0.0) -> FloquetResult:
    """Heave-pitch modes of the coupled Drake model at (v, MMF) by Floquet analysis.

    Parameters
    ----------
    cfg : Config
    v : float
        Speed, m/s.
    mmf_kat : float
        SCM MMF, kA-turns.
    damping : float
        Skyhook damping c per SCM position and side (N s/m); 0: none.
    dof : 3 or 6
    max_step : float, optional
        Largest RK5 step (s): the step is T / N with N = ceil(T / max_step). Default: N >=
        :data:`MIN_STEPS` and T / N <= the coupled model's time-domain step.
    x0 : float
        Body x at the orbit's phase (m); the coupling window must lie on the line.

    Returns
    -------
    FloquetResult

    Raises
    ------
    ConfigError
        For a bad point (before any work).
    NoLevitation
        When the mean forces cannot carry the weight (no trim to start from).
    """
    check_point(cfg, v, mmf_kat, damping, dof)
    t0 = time.perf_counter()
    z_guess, pitch_guess = start_guess(cfg, v, mmf_kat, dof)
    pmap = PeriodMap(cfg, v, mmf_kat, damping, dof, x0, max_step)
    guess = pmap.initial_guess(z_guess, pitch_guess)
    phi = pmap.monodromy(guess)
    orbit, iterations, residual = periodic_orbit(pmap, guess, phi)
    phi = pmap.monodromy(orbit)
    mu, lam, vec = exponents(phi, pmap.fd_step, pmap.period)
    nq = pmap.handles.plant.num_positions()
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    modes, others = select_modes(lam, vec, dof, lever, nq)
    z_mean, pitch_mean = _orbit_mean(pmap, orbit)
    kin0 = paper_kinematics(orbit[:pmap.n_plant], dof)
    trim_d = {"z_m": z_mean, "pitch_rad": pitch_mean, "z0_m": float(kin0.z),
              "pitch0_rad": float(kin0.pitch), "x0_m": pmap.x0,
              "mean_force_z_m": z_guess, "mean_force_pitch_rad": pitch_guess}
    electrical = sorted(({"re": e.real, "im": e.imag} for e in others),
                        key=lambda d: -d["re"])
    return FloquetResult(
        v=float(v), mmf_kat=float(mmf_kat), damping=float(damping), dof=int(dof),
        period_s=pmap.period, steps_per_period=pmap.steps, modes=modes, trim=trim_d,
        electrical_exponents=electrical, newton_iterations=iterations, residual=residual,
        period_runs=pmap.evaluations, wall_time_s=time.perf_counter() - t0, orbit=orbit,
        monodromy=phi, period_map=pmap)
