"""The coupled electromechanical model of one side, free of Drake: equations, window, steady state.

Circuit of one side (``maglev_drake.em.circuit``; left and right are identical and not connected,
so one side is simulated and its vertical forces doubled), for coil j and SCM k:

    L di_j/dt = -R i_j - sum_k (dM_jk/dx x_dot_k + dM_jk/dz z_dot_k) I_k - sum_k M_jk dI_k/dt
    F_{x,z;k} = I_k sum_j i_j dM_jk/d(x, z),    M_jk = M(x_k - x_j, z_k - delta_j)

with SCM k at paper position x_k = x + X_k cos(pitch), z_k = z - X_k sin(pitch) and velocities
x_dot_k = x_dot - X_k sin(pitch) pitch_dot, z_dot_k = z_dot - X_k cos(pitch) pitch_dot.
Signs: paper axes only (z DOWN, levitation F_z < 0, pitch nose-up positive, drag F_x < 0); the
map to Drake's z-up axes is :mod:`maglev_drake.dynamics.frames`'s. ``motional=False`` drops the
z_dot term (the paper's v G I).

SCM currents: 2n values (n = 4 SCMs of ONE side, front to rear; the other side carries the same,
as the model assumes): I_1..I_n in kA-turns with their polarity sign, then dI_1/dt..dI_n/dt in
kAt/s (default [polarity * MMF, 0], ``CoupledModel.scm_inputs``). The forces use the
instantaneous I_k; the rates drive the transformer EMF -M_jk dI_k/dt. Power balance (one side):
sum_k F_k . v_k + sum_j R i_j^2 + d/dt(1/2 L sum i^2) = P_scm = -sum_jk i_j M_jk dI_k/dt.

Coil offsets delta_j (m, paper z down, one per coil of the line; None = zeros) shift coil j
vertically (guideway irregularity): the SCM's height relative to the coil is z_k - delta_j; a
uniform delta equals the vehicle at height z - delta. Roll is not modelled (left = right).

Currents are in kA (state unit :data:`KA`), so that an absolute error control sees O(1..10)
numbers. Window: each evaluation couples SCM k only to the ``n_slots`` coils within reach + margin
of it (``coil_window``); every other coil obeys di/dt = -i/tau exactly. The window is a
discrete choice taken from the float x; dM/dx, dM/dz of the window come from
:class:`maglev_drake.em.coil_window.CouplingTable` (C2 spline of the closed form, tapered
smoothly to zero at the window ends, so the rates are smooth in time). Coils beyond the front
SCM's last slot never enter a window, so their current stays exactly zero: a run needs only the
first :func:`coils_reached` coils. :func:`evaluate` (numpy) is the reference;
:func:`evaluate_compiled` is the same through :mod:`maglev_drake.em.coupled_kernel` (tested
equal to 1e-12), with the kernel's constant inputs as one :class:`KernelData`.

Steady state (:func:`steady_currents`): for a held pose and speed v, each coil's current is the
superposition of the single-SCM response kernel of
:func:`maglev_drake.em.force_tables.current_kernel` at the coil's relative heights (exact for a
diagonal L: a coil's history depends on its own offset only), extended past the kernel's span by
its exp(-t/tau) decay. The kernel's forcing -dM/dx / L on its grid depends on the relative height
only (not on v or the MMF), so it is kept per height in the process (:func:`_forcing`: a sweep's
cases at one height share it); the kernel is then the relaxation filter of those rows, the same
arithmetic as :func:`~maglev_drake.em.force_tables.current_kernel` (tests/test_sweep_fast.py:
equal to the bit). Assumptions: float only (no AutoDiff), rigid body kinematics above, both
sides equal.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from maglev_drake.config import Config, ConfigError
from maglev_drake.em.circuit import CoilParameters, coil_parameters, forcing_row
from maglev_drake.em.coil_window import CoilLine, CouplingTable, first_slot, window_slots
from maglev_drake.em.offset_kernel import interpolated_kernel

KA = 1e3  # state unit of the currents, A
# steady_currents: up to this many distinct relative heights get their own exact kernel (a
# smooth or uniformly offset line: one per SCM height); more (an irregular line) are
# interpolated from the height nodes (offset_kernel: < 1e-8 of the peak, as costly as ~4 kernels)
EXACT_HEIGHTS = 16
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


def window_size(model: CoupledModel) -> int:
    """W, the coils of the compiled engine's moving window
    (:mod:`maglev_drake.dynamics.compiled_engine`): those the SCMs can reach within one step,
    with margin (here, free of numba, so that a cost estimate imports no compiler)."""
    span = float(model.scm_x.max() - model.scm_x.min())
    return int(math.ceil(span / model.par.pitch)) + model.n_slots + 5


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


class KernelData(NamedTuple):
    """Constant inputs of the compiled kernels of :mod:`maglev_drake.em.coupled_kernel` and
    :mod:`maglev_drake.dynamics.coupled_floor` (their leading arguments, passed by field name)."""

    table: np.ndarray    # CouplingTable.table's spline coefficients, z-major (_z_major)
    geo: np.ndarray      # line and table constants, coupled_kernel.pack
    scm_x: np.ndarray    # (n,) body X of the SCMs (m), contiguous
    offsets: np.ndarray  # (n_coils,) coil offsets delta_j (m, down), or (0,) for none
    inv_tau: float       # 1 / tau (1/s)
    inv_L: float         # 1 / L (1/H)
    motional: float      # 1.0 with the z_dot dM/dz EMF, else 0.0

    def bind(self, kernel):
        """``kernel`` with these inputs as its seven leading arguments, unpacked by field name
        (a numba kernel takes the arrays and floats, not the tuple)."""
        return functools.partial(kernel, self.table, self.geo, self.scm_x, self.offsets,
                                 self.inv_tau, self.inv_L, self.motional)


@functools.lru_cache(maxsize=4)
def _z_major(table: CouplingTable) -> np.ndarray:
    """``table.table`` (coefficient (x, z) at row x nz + z) z-major, at row z nx + x, kept per
    table in the process (read-only): a run's SCMs move along x in a narrow band of heights, so
    the compiled lookups of successive evaluations then read neighbouring memory (measured ~16 %
    faster record and integration, the same values)."""
    nz = table.nz
    z_major = table.table.reshape(-1, nz, 3).transpose(1, 0, 2).reshape(-1, 3).copy()
    z_major.flags.writeable = False
    return z_major


def kernel_args(model: CoupledModel, table: CouplingTable) -> KernelData:
    """The :class:`KernelData` of ``model`` and its ``table`` (the scalars as Python floats:
    numba types a numpy scalar argument ~0.6 us slower)."""
    from maglev_drake.em.coupled_kernel import pack

    offsets = np.zeros(0) if model.offsets is None else model.offsets
    return KernelData(_z_major(table), pack(model.line, model.cut, model.n_slots, table),
                      np.ascontiguousarray(model.scm_x), offsets, float(1.0 / model.par.tau),
                      float(1.0 / model.par.L), float(model.motional))


def evaluate_compiled(model: CoupledModel, table: CouplingTable, kd: KernelData, i_ka, x, z,
                      pitch, x_dot, z_dot, pitch_dot, scm_inputs=None) -> Evaluation:
    """:func:`evaluate` through the compiled kernel (``kd`` from :func:`kernel_args`); the
    numpy reference where a height leaves the coupling table."""
    from maglev_drake.em.coupled_kernel import evaluate_fast

    u = model.scm_inputs if scm_inputs is None else np.asarray(scm_inputs, float)
    rate = np.empty(model.line.n_coils)
    f = np.empty((model.n_scm, 5))
    if not evaluate_fast(kd.table, kd.geo, kd.scm_x, kd.offsets, kd.inv_tau, kd.inv_L,
                         kd.motional, i_ka, x, z, pitch, x_dot, z_dot, pitch_dot, u, rate, f):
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
    height that a coil behind the front of the coupling sees (4 without offsets); more than
    :data:`EXACT_HEIGHTS` of them interpolated in height (:mod:`~maglev_drake.em.offset_kernel`,
    < 1e-8 of the peak). SCM currents ``scm_current_kat`` (n, kAt with polarity; default the model's).
    """
    par = model.par
    xk, zk, _, _ = scm_motion(model, x, z, pitch, v, 0.0, 0.0)
    h = cfg.numerics.kernel_step
    grid = (-model.cut - par.pitch, cfg.numerics.kernel_span + h, h)
    s = np.arange(*grid)
    dx = xk[:, None] - model.line.positions()               # (n, n_coils)
    heights = np.broadcast_to(zk[:, None], dx.shape)
    if model.offsets is not None:
        heights = heights - model.offsets
    behind = dx >= s[0]                                     # coils the SCM has reached
    uniq, inv = np.unique(heights[behind], return_inverse=True)
    # (nu, ns), A per SCM ampere; an irregular line's many heights from the height nodes
    kern = (interpolated_kernel if len(uniq) > EXACT_HEIGHTS else _kernel)(par, v, uniq, grid)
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


def _kernel(par: CoilParameters, v: float, z: np.ndarray, grid: tuple) -> np.ndarray:
    """:func:`~maglev_drake.em.force_tables.current_kernel` at heights ``z`` (nz,) on the grid
    ``np.arange(*grid)``, from the per-height forcing rows of :func:`_forcing`, filtered by the
    compiled :func:`~maglev_drake.em.relaxation_kernel.relaxation_rows` (lfilter's arithmetic)."""
    from maglev_drake.em.relaxation_kernel import relaxation_rows   # numba: when running

    s = np.arange(*grid)
    f = np.stack([_forcing(par, float(zi), grid) for zi in z])
    return relaxation_rows(f, 1.0 / (v * par.tau), s[1] - s[0])


@functools.lru_cache(maxsize=64)
def _forcing(par: CoilParameters, z: float, grid: tuple) -> np.ndarray:
    """:func:`~maglev_drake.em.circuit.forcing_row` at relative height ``z``, kept per
    process."""
    return forcing_row(par, z, grid)


@functools.lru_cache(maxsize=4)
def coupling_table(par: CoilParameters, cut: float, n_slots: int) -> CouplingTable:
    """:class:`CouplingTable` shared by the systems of one process, read from the on-disk
    cache (``force_tables.cache_dir()``; it takes ~1 s to build)."""
    from maglev_drake.em.force_tables import cache_dir

    return CouplingTable.cached(par, cut, n_slots, cache_dir())
