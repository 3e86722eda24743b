"""Coupled electromechanical model: ground-coil currents as continuous Drake state.

Circuit of one side (``maglev_drake.em.circuit``; left and right are identical and not connected,
so one side is simulated and its vertical forces doubled), for coil j and SCM k:

    L di_j/dt = -R i_j - sum_k (dM_jk/dx x_dot_k + dM_jk/dz z_dot_k) I_k - sum_k M_jk dI_k/dt
    F_{x,z;k} = I_k sum_j i_j dM_jk/d(x, z),    M_jk = M(x_k - x_j, z_k - delta_j)

with SCM k at paper position x_k = x + X_k cos(pitch), z_k = z - X_k sin(pitch) and velocities
x_dot_k = x_dot - X_k sin(pitch) pitch_dot, z_dot_k = z_dot - X_k cos(pitch) pitch_dot
(z DOWN, levitation F_z < 0, pitch nose-up positive). ``motional=False`` drops the z_dot term
(the paper's v G I).

SCM currents: input port ``scm_currents``, 2n values (n = 4 SCMs of ONE side, front to rear;
the other side carries the same, as the model assumes): I_1..I_n in kA-turns with their polarity
sign, then dI_1/dt..dI_n/dt in kAt/s (a ``TrajectorySource`` with ``output_derivative_order=1``
gives exactly this layout). The forces use the instantaneous I_k; the rates drive the
transformer EMF -M_jk dI_k/dt. ``builders.build_coupled_diagram`` feeds [polarity * MMF, 0] from
a ``ConstantVectorSource`` by default. Power balance (one side):
sum_k F_k . v_k + sum_j R i_j^2 + d/dt(1/2 L sum i^2) = P_scm = -sum_jk i_j M_jk dI_k/dt,
the power the changing SCM currents feed into the ground coils (output ``scm_power``).

Coil offsets: ``coil_offsets`` delta_j (m, paper z down, one per coil of the line; default
None = zeros) shift coil j vertically, for guideway irregularity: the SCM's height relative to
the coil is z_k - delta_j. A uniform delta equals the vehicle at height z - delta (tested). The vertical forces drive the plant through its
``applied_generalized_force`` port (J^T F of both sides); the drag F_x is an output only (the
paper: propulsion balances it, x is free). Roll is not modelled here (left = right); with the
6-DOF body the symmetric forces keep roll and yaw at zero.

State: the currents of ALL coils of the line (``track_length / pitch + 1``, 556 for 200 m; a
run needs only those it can reach, :func:`coils_reached`, which ``studies.simulate`` keeps), in
kA so that Drake's absolute error control sees O(1..10) numbers. Each derivative evaluates the
coupling only inside the window of the coils within reach of an SCM (``coil_window``: n_slots
per SCM, 8 for the reference); every other coil obeys di/dt = -i/tau exactly (a vectorised
scale of the whole state). Compared with a ring buffer indexed by coil number mod W, this keeps
the state continuous without any reset event when a coil leaves the window (its current simply
keeps decaying), keeps the whole wake in the energy balance, and costs a few microseconds for
the 556-vector operations. The window is a discrete choice taken from the float x; the coupling
dM/dx, dM/dz of the window comes from :class:`maglev_drake.em.coil_window.CouplingTable` (C2
spline of the closed form, tapered smoothly to zero at the window ends, so the derivative is
smooth in time and an error-controlled integrator is not tripped by coils entering/leaving).
The per-SCM scalars are plain Python floats (four SCMs: cheaper than numpy calls). This numpy
:func:`evaluate` is the reference; the system evaluates through the compiled kernel of
:mod:`maglev_drake.em.coupled_kernel` (the same equations and table, tested equal to 1e-12;
``fast=False`` selects the reference), for dof=3 in one call from the plant state to the
generalized force.

With the compiled kernel and dof=3 the generalized force (the plant's input) and the time
derivative each make their own kernel call from the ports and the state
(:func:`maglev_drake.em.coupled_kernel.evaluate_3dof`, a few us): cheaper than sharing a Python
cache entry, whose round trips cost more than the kernel (bench/profile_coupled.py). One cache
entry per context holds the evaluation for everything else (SCM forces, drag, SCM power, the
numpy reference, dof=6, a height outside the coupling table). Float only: the
coupled model cannot be linearised about a moving x anyway (DESIGN §5); the mean-force model
serves for linearisation.

Initial currents: zero in a default context (the magnets meet idle coils: a start transient
of a few tau), or the periodic steady state of the vehicle at a fixed pose and speed,
:func:`steady_currents` / :meth:`CoilCurrentSystem.set_steady_currents`, superposed from the
single-SCM response kernel of :func:`maglev_drake.em.force_tables.current_kernel` (with coil
offsets, each coil's kernel at its own relative heights: still exact for a held pose).
``builders.CoupledHandles.initialize`` uses the steady state by default.

Integration (bench/bench_coupled.py, 10 s at 14 m/s, 310 kAt): RK5 with fixed 5 ms steps and
no error control is within 4 um in z and 1 urad in pitch of a 0.5 ms reference at t = 10 s
with 14014 evaluations; RK5 with error control rejects about every other step (Drake's step
controller) and is slower for the same accuracy. Note: with the motional EMF the heave-pitch
oscillation of the reference vehicle grows slowly (negative magnetic damping, e-folding time
~6 s); without it (``motional=False``) the vehicle is unstable within ~2 s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from maglev_drake.em.circuit import CoilParameters, coil_parameters, joule_power, magnetic_energy
from maglev_drake.em.coil_window import CoilLine, CouplingTable, first_slot, window_slots
from maglev_drake.config import Config, ConfigError
from maglev_drake.em.force_tables import current_kernel
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.vehicle import N_STATE, N_V, paper_kinematics

KA = 1e3  # state unit of the currents, A
# Coupling kept to |dx| < reach + MARGIN: the coupling there is ~7e-5 of its peak (the force
# tables keep more, force_tables.FRONT_MARGIN; the difference in mean force is measured in
# tests/test_coupled.py and bench/bench_coupled.py).
MARGIN = 1.0
# Slack (m) on the distance x = v t a run covers in :func:`coils_reached`: x_dot differs from v
# only through the pitch acting on the offset C.G. (cg_z), by mm/s.
REACH_SLACK = 5.0


@dataclass(frozen=True)
class CoupledModel:
    """Constants of one side's circuit: line, coils, SCMs and the coupling window."""

    par: CoilParameters
    line: CoilLine
    scm_x: np.ndarray        # (n,) body X of the SCMs (m)
    scm_current: np.ndarray  # (n,) I_k = polarity * MMF (A)
    motional: bool
    cut: float               # coupling cut: reach + margin (m)
    n_slots: int
    slots: np.ndarray        # arange(n_slots)
    scm_x_list: tuple        # scm_x as Python floats
    offsets: np.ndarray | None  # (n_coils,) vertical coil offsets delta_j (m, down), or None
    scm_inputs: np.ndarray   # (2n,) default ``scm_currents`` input: [polarity * MMF (kAt), 0]

    @property
    def n_scm(self) -> int:
        return len(self.scm_x)


def coupled_model(cfg: Config, mmf_kat: float, motional: bool | None = None,
                  margin: float = MARGIN, x_first: float | None = None,
                  coil_offsets=None, n_coils: int | None = None) -> CoupledModel:
    """Model constants from a config.

    Parameters
    ----------
    mmf_kat : SCM MMF (kA-turns)
    motional : include the z_dot dM/dz EMF (default ``cfg.numerics.motional_emf``)
    margin : coupling kept to |dx| < reach + margin (m)
    x_first : position of coil 0 in the vehicle's x (default: the rear SCM at x = 0 has coils
        behind it out to the cut, so a steady start sees its whole wake)
    coil_offsets : (n_coils,) vertical coil offsets delta_j (m, paper z down) of the whole line
        (``track_length / pitch + 1`` coils); None = zeros
    n_coils : keep only the first ``n_coils`` coils of the line (default all; see
        :func:`coils_reached`)
    """
    par = coil_parameters(cfg)
    veh = cfg.vehicle
    scm_x = np.asarray(veh.scm_x, float)
    cut = par.reach + margin
    if x_first is None:
        x_first = scm_x.min() - cut - par.pitch
    full = int(cfg.ground.track_length / par.pitch) + 1
    line = CoilLine(float(x_first), par.pitch, full if n_coils is None else min(int(n_coils), full))
    current_kat = np.asarray(veh.polarity, float) * mmf_kat
    n_slots = window_slots(par, margin)
    motional = cfg.numerics.motional_emf if motional is None else bool(motional)
    if coil_offsets is not None:
        coil_offsets = np.asarray(coil_offsets, float)
        if coil_offsets.shape != (full,) or not np.all(np.isfinite(coil_offsets)):
            raise ConfigError("coil_offsets", f"shape {coil_offsets.shape}",
                              f"must be {full} finite offsets (m), one per coil")
        coil_offsets = coil_offsets[:line.n_coils]
    return CoupledModel(
        par=par, line=line, scm_x=scm_x, scm_current=current_kat * KA, motional=motional,
        cut=cut, n_slots=n_slots, slots=np.arange(n_slots), scm_x_list=tuple(scm_x.tolist()),
        offsets=coil_offsets,
        scm_inputs=np.concatenate([current_kat, np.zeros_like(current_kat)]))


def start_on_line(cfg: Config, margin: float = MARGIN) -> float:
    """``x_first`` of a run that starts at rest near the beginning of the line (a profile run
    from v = 0: no wake to follow): coil 0 one pitch behind the rear SCM's reach, so that the
    line's far end lies as far ahead as the line allows."""
    par = coil_parameters(cfg)
    return float(min(cfg.vehicle.scm_x)) - par.reach - par.pitch


def line_end_distance(cfg: Config, x_first: float | None = None) -> float:
    """Largest distance (m) the body can travel from x = 0 with its front SCM still over the
    line (at or behind its last coil)."""
    m = coupled_model(cfg, 0.0, x_first=x_first)
    return float(m.line.positions()[-1] - m.scm_x.max())


def coils_reached(cfg: Config, v: float, duration: float, margin: float = MARGIN,
                  x_first: float | None = None) -> int:
    """Coils of the line, from coil 0, that a run of ``duration`` s from x = 0 at speed ``v``
    can couple to: up to the last window slot of the front SCM at x = v duration +
    :data:`REACH_SLACK` (the whole line when that is longer). The coils beyond never enter a
    window, so in the full line too their current and its rate stay exactly zero: a run on the
    first ``coils_reached`` coils is the same run to the bit (tests/test_coupled_fast.py), with
    fewer states for the integrator's vector operations."""
    m = coupled_model(cfg, 0.0, margin=margin, x_first=x_first)
    j0, _ = first_slot(m.line, v * duration + REACH_SLACK + float(m.scm_x.max()), m.cut)
    return int(min(m.line.n_coils, max(j0 + m.n_slots + 1, 1)))


class Evaluation(NamedTuple):
    """One evaluation of the coupled model (one side; the outputs double it)."""

    fx: np.ndarray       # (n,) per-SCM F_x (N), drag < 0
    fz: np.ndarray       # (n,) per-SCM F_z (N), paper sign
    x_dot: np.ndarray    # (n,) SCM velocities (m/s)
    z_dot: np.ndarray
    rate: np.ndarray     # di/dt of every coil (kA/s)
    scm_power: float     # P_scm = -sum_jk i_j M_jk dI_k/dt (W, one side)


def scm_motion(model: CoupledModel, x, z, pitch, x_dot, z_dot, pitch_dot):
    """Paper positions and velocities of the SCMs, four (n,) arrays."""
    c, s = math.cos(pitch), math.sin(pitch)
    X = model.scm_x
    return (x + c * X, z - s * X, x_dot - (s * pitch_dot) * X, z_dot - (c * pitch_dot) * X)


def evaluate(model: CoupledModel, table: CouplingTable, i_ka: np.ndarray, x, z, pitch, x_dot,
             z_dot, pitch_dot, scm_inputs=None) -> Evaluation:
    """Forces on the SCMs and the rate of every coil current for a body pose and rates.

    Float only; the per-SCM scalars are plain Python (four SCMs: cheaper than numpy calls).
    ``table`` is the :class:`CouplingTable` of ``model``; ``scm_inputs`` the ``scm_currents``
    input (2n: kAt, kAt/s; default ``model.scm_inputs``).
    """
    c, s = math.cos(pitch), math.sin(pitch)
    x_k, z_k, xd_k, zd_k = [], [], [], []
    for X in model.scm_x_list:
        x_k.append(x + c * X)
        z_k.append(z - s * X)
        xd_k.append(x_dot - s * pitch_dot * X)
        zd_k.append(z_dot - c * pitch_dot * X)
    return evaluate_scms(model, table, i_ka, x_k, z_k, xd_k, zd_k, scm_inputs)


def evaluate_scms(model: CoupledModel, table: CouplingTable, i_ka: np.ndarray, x_k, z_k, xd_k,
                  zd_k, scm_inputs=None) -> Evaluation:
    """:func:`evaluate` for SCM positions and velocities given one by one (paper x, z down;
    lists of n floats): the core of the body-pose form, and the form a vehicle whose SCMs ride
    on bogies needs (:mod:`maglev_drake.dynamics.suspended_plant`)."""
    if scm_inputs is None:
        scm_inputs = model.scm_inputs
    n = model.n_scm
    cur = scm_inputs[:n] * KA                              # I_k (A)
    emf_scale = np.empty((n, 3))                           # rate[kA/s] = g . (.., .., ..)
    emf_scale[:, 0] = -cur / (KA * model.par.L)
    emf_scale[:, 1] = emf_scale[:, 0] * float(model.motional)
    emf_scale[:, 2] = scm_inputs[n:] * (-1.0 / model.par.L)
    line, n_s = model.line, model.n_slots
    j0, delta, zk, vel = [], [], z_k, []
    for k in range(n):
        j, d = first_slot(line, x_k[k], model.cut)
        j0.append(j)
        delta.append(d)
        vel.append(xd_k[k])
        vel.append(zd_k[k])
    J = np.add.outer(j0, model.slots)
    if model.offsets is None:
        g = table(delta, zk)                               # (n, m, [dM/dx, dM/dz, M])
    else:
        off = model.offsets[np.clip(J, 0, line.n_coils - 1)]
        g = table.per_slot(delta, np.asarray(zk)[:, None] - off)
    vel = np.array(vel).reshape(-1, 2)
    vel3 = np.column_stack([vel, np.ones(n)])
    j_lo = min(j0)
    if j_lo < 0 or max(j0) + n_s > line.n_coils:           # the window runs off the line
        off = (J < 0) | (J >= line.n_coils)
        g = np.where(off[..., None], 0.0, g)
        J = np.clip(J, 0, line.n_coils - 1)
        j_lo = int(J.min())
    f = (i_ka[J][:, None, :] @ g)[:, 0]                  # (n, [sum i dM/dx, .. dM/dz, .. M])
    e = g @ (vel3 * emf_scale)[:, :, None]                 # (n, m, 1) kA/s
    rate = i_ka * (-1.0 / model.par.tau)
    band = np.bincount((J - j_lo).ravel(), e.ravel())
    rate[j_lo:j_lo + len(band)] += band
    fs = cur * KA                                          # F = I_k sum_j i_j[A] dM_jk
    p_scm = -KA * KA * float(scm_inputs[n:] @ f[:, 2])
    return Evaluation(f[:, 0] * fs, f[:, 1] * fs, vel[:, 0], vel[:, 1], rate, p_scm)


def kernel_args(model: CoupledModel, table: CouplingTable) -> tuple:
    """Constant leading arguments of :func:`maglev_drake.em.coupled_kernel.evaluate_fast`
    (the scalars as Python floats: numba types a numpy scalar argument ~0.6 us slower)."""
    from maglev_drake.em.coupled_kernel import pack

    offsets = np.zeros(0) if model.offsets is None else model.offsets
    return (table.table, pack(model.line, model.cut, model.n_slots, table),
            np.ascontiguousarray(model.scm_x), offsets, float(1.0 / model.par.tau),
            float(1.0 / model.par.L), float(model.motional))


def evaluate_compiled(model: CoupledModel, table: CouplingTable, args: tuple, i_ka, x, z,
                      pitch, x_dot, z_dot, pitch_dot, scm_inputs=None) -> Evaluation:
    """:func:`evaluate` through the compiled kernel (``args`` from :func:`kernel_args`); the
    numpy reference where a height leaves the coupling table."""
    from maglev_drake.em.coupled_kernel import evaluate_fast

    u = model.scm_inputs if scm_inputs is None else np.asarray(scm_inputs, float)
    rate = np.empty(model.line.n_coils)
    f = np.empty((model.n_scm, 5))
    if not evaluate_fast(*args, i_ka, x, z, pitch, x_dot, z_dot, pitch_dot, u, rate, f):
        return evaluate(model, table, i_ka, x, z, pitch, x_dot, z_dot, pitch_dot, u)
    n = model.n_scm
    return Evaluation(f[:, 0], f[:, 1], f[:, 3], f[:, 4], rate,
                      -KA * KA * float(u[n:] @ f[:, 2]))


def steady_currents(model: CoupledModel, cfg: Config, v: float, z, pitch=0.0, x=0.0,
                    scm_current_kat=None):
    """Periodic steady-state coil currents (kA) for the vehicle at a fixed pose, speed v.

    Each coil's current is the superposition of the single-SCM response kernel of every SCM at
    its height relative to the coil, z_k - delta_j (exact for a diagonal L and a held pose: a
    coil's history depends on its own offset only), extended past the kernel's span by its
    exponential decay; coils ahead of the coupling carry none. One kernel per distinct relative
    height that a coil behind the front of the coupling sees (4 without offsets). SCM currents
    ``scm_current_kat`` (n, kAt with polarity; default the model's).
    """
    par = model.par
    xk, zk, _, _ = scm_motion(model, x, z, pitch, v, 0.0, 0.0)
    h = cfg.numerics.kernel_step
    s = np.arange(-model.cut - par.pitch, cfg.numerics.kernel_span + h, h)
    dx = xk[:, None] - model.line.positions()               # (n, n_coils)
    heights = np.broadcast_to(zk[:, None], dx.shape)
    if model.offsets is not None:
        heights = heights - model.offsets
    behind = dx >= s[0]                                     # coils the SCM has reached
    uniq, inv = np.unique(heights[behind], return_inverse=True)
    kern = current_kernel(par, v, uniq, s)                  # (nu, ns), A per SCM ampere
    row = np.zeros(dx.shape, int)
    row[behind] = inv.ravel()
    current = (model.scm_current if scm_current_kat is None
               else np.asarray(scm_current_kat, float) * KA)
    i = np.zeros(model.line.n_coils)
    for k in range(model.n_scm):
        ik = np.zeros(model.line.n_coils)
        inside = behind[k] & (dx[k] <= s[-1])
        r = row[k, inside]
        u = (dx[k, inside] - s[0]) / h
        lo = np.minimum(u.astype(int), len(s) - 2)
        w = u - lo
        ik[inside] = (1 - w) * kern[r, lo] + w * kern[r, lo + 1]
        past = dx[k] > s[-1]
        ik[past] = kern[row[k, past], -1] * np.exp(-(dx[k, past] - s[-1]) / (v * par.tau))
        i += current[k] * ik
    return i / KA


def fast_generalized_force(fz, x_k, pitch, dof, yaw=0.0):
    """J^T F of per-SCM vertical forces ``fz`` (one side, both sides equal) at body X ``x_k``.

    The same as ``vehicle.generalized_force_from_scm`` for equal sides, in closed form (that
    function is general and ~100x slower): dof=3 gives [0, F_z,d, tau_y,d]; dof=6
    [tau_d, 0, 0, F_z,d], with the Drake angles from the paper's (roll = 0).
    """
    fz = np.asarray(fz).tolist()
    f = 2.0 * sum(fz)
    mx = 2.0 * math.cos(pitch) * sum(x * fk for x, fk in zip(x_k, fz))   # both sides
    if dof == 3:
        return np.array([0.0, -f, mx])
    yaw_d = pitch_paper(yaw)
    return np.array([-math.sin(yaw_d) * mx, math.cos(yaw_d) * mx, 0.0, 0.0, 0.0, -f])


class CoilCurrentSystem(LeafSystem):
    """Ground-coil currents of one side driven by the car body's motion; forces on the body.

    Inputs ``vehicle_state`` (the plant's state) and ``scm_currents`` (2n: SCM currents of one
    side in kAt with polarity, then their rates in kAt/s; see the module docstring; left
    unconnected it reads [polarity * MMF, 0]). Continuous
    state: every coil current (kA). Outputs ``generalized_force`` (to the plant),
    ``scm_forces`` (8 fz, paper sign, left 1..4 then right 1..4, equal), ``drag`` (total F_x of
    both sides, N), ``joule_power`` (both sides, W), ``magnetic_energy`` (1/2 L sum i^2, both
    sides, J), ``scm_power`` (P_scm of both sides, W).

    Parameters
    ----------
    cfg : Config
    mmf_kat : SCM MMF (kA-turns): the default input and the steady start
    dof : 3 or 6, the plant model
    motional, margin, x_first, coil_offsets, n_coils : see :func:`coupled_model`
    fast : evaluate with the compiled kernel :func:`maglev_drake.em.coupled_kernel.evaluate_fast`
        (the numpy :func:`evaluate` where a height leaves the coupling table, or with
        ``fast=False``)
    wheels : :class:`maglev_drake.dynamics.landing_wheels.WheelParameters`, optional: the
        landing wheels' force added to ``generalized_force`` (the fused fast path of the whole
        run: one Python callback per derivative instead of a second system and an Adder, which
        cost ~0.6x the plain run's integration, bench/bench_whole_run.py;
        :class:`maglev_drake.dynamics.systems.landing_wheel_system.LandingWheelSystem` is the
        same force as its own element, tested equal)
    kinematics : for a plant other than the car body of :mod:`maglev_drake.dynamics.vehicle`
        (SCMs on bogies): an object with ``n_state``, ``n_v``, ``scm_motion(state)`` (four
        lists: paper x, z, x_dot, z_dot of each SCM) and ``generalized_force(state, fz)``
        (J^T F of both sides); evaluated by the numpy :func:`evaluate_scms`, dof=3 only
    """

    def __init__(self, cfg: Config, mmf_kat: float, dof: int = 3, motional=None,
                 margin: float = MARGIN, x_first=None, coil_offsets=None, fast: bool = True,
                 n_coils: int | None = None, wheels=None, kinematics=None):
        super().__init__()
        if wheels is not None and kinematics is not None:
            raise ValueError("landing wheels act on the car body's plant, not on bogies")
        self.cfg, self.dof, self.wheels, self.kinematics = cfg, dof, wheels, kinematics
        self._wtau = np.empty(3)
        self.model = coupled_model(cfg, mmf_kat, motional, margin, x_first, coil_offsets,
                                   n_coils)
        self.table = coupling_table(self.model.par, self.model.cut, self.model.n_slots)
        self.kernel_args = kernel_args(self.model, self.table)
        self.fast = fast
        self._scm_x = [float(x) for x in self.model.scm_x]
        n = self.model.n_scm
        # scratch of the compiled 3-DOF path, overwritten by every call (never cached)
        self._f, self._tau = np.empty((n, 5)), np.empty(3)
        self._rate = np.empty(self.model.line.n_coils)
        n_state, n_v = ((N_STATE[dof], N_V[dof]) if kinematics is None
                        else (kinematics.n_state, kinematics.n_v))
        state = self._state_port = self.DeclareVectorInputPort("vehicle_state", n_state)
        scm = self._scm_port = self.DeclareVectorInputPort("scm_currents", 2 * n)
        self.DeclareContinuousState(self.model.line.n_coils)
        inputs = {state.ticket(), scm.ticket(), self.xc_ticket()}
        self._eval = self.DeclareCacheEntry(
            "coupled_evaluation",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc), inputs)
        deps = {self._eval.ticket()}
        self.DeclareVectorOutputPort("generalized_force", n_v, self._calc_generalized_force,
                                     inputs)
        self.DeclareVectorOutputPort(
            "scm_forces", 2 * n, lambda c, out: out.SetFromVector(
                np.tile(self._eval.Eval(c)[1].fz, 2)), deps)
        self.DeclareVectorOutputPort(
            "drag", 1, lambda c, out: out.SetAtIndex(0, 2.0 * np.sum(self._eval.Eval(c)[1].fx)),
            deps)
        self.DeclareVectorOutputPort(
            "scm_power", 1, lambda c, out: out.SetAtIndex(0, 2.0 * self._eval.Eval(c)[1].scm_power),
            deps)
        par = self.model.par
        for name, law, const in (("joule_power", joule_power, par.R),
                                 ("magnetic_energy", magnetic_energy, par.L)):
            self.DeclareVectorOutputPort(  # both sides: twice one side's
                name, 1, lambda c, out, f=law, k=const: out.SetAtIndex(
                    0, 2.0 * float(f(KA * _currents(c), k))), {self.xc_ticket()})

    @property
    def fast(self) -> bool:
        """Evaluate through the compiled kernel (True) or the numpy reference (False)."""
        return self._fast

    @fast.setter
    def fast(self, fast: bool):
        self._fast = bool(fast) and self.kinematics is None
        self._compiled3 = self._fast and self.dof == 3
        if self._compiled3:   # numba is imported only by a system that uses it
            from maglev_drake.em.coupled_kernel import evaluate_3dof

            self._kernel3 = functools.partial(evaluate_3dof, *self.kernel_args)
            if self.wheels is not None:
                from maglev_drake.dynamics.landing_wheels import wheel_tau3

                self._wheel3 = functools.partial(wheel_tau3, self.wheels.packed())

    def body_motion(self, state):
        """(x, z, pitch, x_dot, z_dot, pitch_dot, yaw), paper convention, of a plant state."""
        if self.dof == 3:
            x, zd, pd, xd, zdd, pdd = state.tolist()
            return x, z_paper(zd), pitch_paper(pd), xd, z_paper(zdd), pitch_paper(pdd), 0.0
        k = paper_kinematics(state, self.dof)
        return (float(k.x), float(k.z), float(k.pitch), float(k.x_dot), float(k.z_dot),
                float(k.pitch_dot), float(k.yaw))

    def evaluate(self, state, i_ka, scm_inputs=None, fast=None) -> Evaluation:
        """:func:`evaluate` (or with ``fast``, default this system's choice, the compiled
        kernel) for a plant state, coil currents (kA) and ``scm_currents`` input."""
        if self.kinematics is not None:
            return evaluate_scms(self.model, self.table, i_ka,
                                 *self.kinematics.scm_motion(state), scm_inputs)
        fast = self.fast if fast is None else fast
        motion = self.body_motion(state)[:6]
        if fast:
            return evaluate_compiled(self.model, self.table, self.kernel_args, i_ka, *motion,
                                     scm_inputs)
        return evaluate(self.model, self.table, i_ka, *motion, scm_inputs)

    def _compiled_3dof(self, context, rate) -> bool:
        """The compiled 3-DOF path: generalized force into ``self._tau``, SCM forces into
        ``self._f``, di/dt into ``rate``; False (outputs meaningless) where a height leaves the
        coupling table. The generalized force and the derivative each call it instead of
        sharing a cache entry: a second kernel call costs less than the cache's Python
        round trips (bench/profile_coupled.py)."""
        u = (self._scm_port.Eval(context) if self._scm_port.HasValue(context)
             else self.model.scm_inputs)
        return self._kernel3(self._state_port.Eval(context),
                             context.get_continuous_state_vector().value(), u, rate, self._f,
                             self._tau)

    def _calc_generalized_force(self, context, out):
        if self._compiled3 and self._compiled_3dof(context, self._rate):
            if self.wheels is not None:
                self._wheel3(self._state_port.Eval(context), self._wtau)
                out.SetFromVector(self._tau + self._wtau)
            else:
                out.SetFromVector(self._tau)
        else:
            out.SetFromVector(self._eval.Eval(context)[0])

    def _calc(self, context, value):
        """The cached evaluation: outputs other than the generalized force, the reference path
        and dof=6."""
        state = self._state_port.Eval(context)
        i_ka = context.get_continuous_state_vector().CopyToVector()
        scm = self._scm_port.Eval(context) if self._scm_port.HasValue(context) else None
        if self.kinematics is not None:
            e = self.evaluate(state, i_ka, scm)
            value.set_value((self.kinematics.generalized_force(state, e.fz), e))
            return
        *motion, yaw = self.body_motion(state)
        if self.fast:   # the numpy reference where the kernel leaves its coupling table
            e = evaluate_compiled(self.model, self.table, self.kernel_args, i_ka, *motion, scm)
        else:
            e = evaluate(self.model, self.table, i_ka, *motion, scm)
        tau = fast_generalized_force(e.fz, self._scm_x, motion[2], self.dof, yaw)
        if self.wheels is not None:
            from maglev_drake.dynamics.landing_wheels import wheel_loads

            loads = wheel_loads(self.wheels, motion[1], motion[2], motion[4], motion[5])
            tau = tau + fast_generalized_force(-loads, self.wheels.x.tolist(), motion[2],
                                               self.dof, yaw)
        value.set_value((tau, e))

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._compiled3 and self._compiled_3dof(context, self._rate):
            derivatives.get_mutable_vector().SetFromVector(self._rate)
        else:
            derivatives.get_mutable_vector().SetFromVector(self._eval.Eval(context)[1].rate)

    def set_steady_currents(self, context, z0, v, pitch0=0.0, x0=0.0, scm_current_kat=None):
        """Set this system's currents in ``context`` to the periodic steady state at a pose
        (coil offsets included; SCM currents ``scm_current_kat``, default the model's)."""
        context.get_mutable_continuous_state_vector().SetFromVector(
            steady_currents(self.model, self.cfg, v, z0, pitch0, x0, scm_current_kat))


def _currents(context):
    """The coil currents in ``context`` (kA)."""
    return context.get_continuous_state_vector().CopyToVector()


@functools.lru_cache(maxsize=4)
def coupling_table(par: CoilParameters, cut: float, n_slots: int) -> CouplingTable:
    """:class:`CouplingTable` shared by the systems of one process, read from the on-disk
    cache (``force_tables.cache_dir()``; it takes ~1 s to build)."""
    from maglev_drake.em.force_tables import cache_dir

    return CouplingTable.cached(par, cut, n_slots, cache_dir())
