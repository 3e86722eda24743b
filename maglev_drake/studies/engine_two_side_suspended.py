"""A suspended 6-DOF two-wall run on the compiled engine, through the run loop's record and judge.

:mod:`maglev_drake.dynamics.compiled_two_side_suspended` integrates the car body on its bogies
between both walls with the Drake diagram's equations
(:func:`~maglev_drake.dynamics.suspended_builder.build_suspended_two_wall_diagram`), tableau and
steps on the moving coil window; the coil system and its data are those of the rigid engine's
:func:`maglev_drake.studies.engine_two_side.prepare` (the line the Drake route builds). The run
loop resamples the plant's 2 nq states (the quintic on the pairs with q_dot = v: the
translation and the bogie joints), locates a stop on the SCMs' bogie heights, and the record is
the Drake route's :class:`~maglev_drake.studies.suspended_run.SuspendedRecorder6` with its
per-sample evaluation compiled: the window's mesh currents by the cubic Hermite of the step's
two ends (the Drake route's interpolation), the SCM forces, state rates, energies (the plant's
potential: gravity and every joint spring) and guide-wheel loads from the compiled equations,
the Joule power and magnetic energy of the window plus the retired meshes' (W_r(t) decaying
as exp(-2 (t - t_q) R_m / L_m), :mod:`maglev_drake.studies.engine_two_side`).
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from maglev_drake.dynamics import compiled_two_side as ct
from maglev_drake.dynamics import compiled_two_side_suspended as cs
from maglev_drake.dynamics.compiled_engine import KA
from maglev_drake.em.two_side_kernel import _rotation
from maglev_drake.studies import engine_two_side as et
from maglev_drake.studies import run_loop
from maglev_drake.studies.suspended_run import SuspendedRecorder6
from maglev_drake.vehicle_model import VehicleModel


@njit(cache=True)
def _window(d, base, wgeo, woff, wlat, placed):
    """Place the window at coil ``base`` unless it is there (``placed``); returns ``base``."""
    if base != placed:
        ct.place_window(d, base, wgeo, woff, wlat)
    return base


@njit(cache=True)
def samples(d, t, w, er_log, times, seg, ps, out):
    """Per sample times[i] on step seg[i] at the plant state ps[i]: into ``out`` = (fxyz (N,
    2n, 3), xdot (N, 2 nq), scalars (N, 5): drag, Joule power, magnetic energy, kinetic and
    potential energy, wheel loads (N, n_w)) (module docstring); ``w`` the work arrays."""
    T, XA, XDA, XB, XDB, BASE, PEND = er_log
    fxyz, xdot, scal, loads = out
    nb, W = 2 * t.nq, int(d.line[3])
    y, yd = np.empty(XA.shape[1]), np.empty(XA.shape[1])
    woff = np.zeros((2, W) if d.offsets.size else (0, 0))
    wlat = np.zeros((2, W) if d.lateral.size else (0, 0))
    wgeo, pose, twist, placed = d.geo.copy(), np.empty(6), np.empty(6), -1
    for i in range(times.size):
        q = seg[i]
        placed = _window(d, BASE[q], wgeo, woff, wlat, placed)
        h = T[q + 1] - T[q] if q + 1 < T.size else 1.0
        y[:nb] = ps[i]
        et._hermite(XA[q, nb:], XDA[q, nb:], XB[q, nb:], XDB[q, nb:], h, (times[i] - T[q]) / h,
                    y[nb:])
        cs.derivative(d, t, wgeo, woff, wlat, y, yd, w)
        fxyz[i] = w.forces
        xdot[i] = yd[:nb]
        dt = times[i] - T[q]
        scal[i, 0], scal[i, 1] = w.forces[:, 0].sum(), et._joule(d, y[nb:], PEND[q], dt)
        scal[i, 2] = _magnetic(d, y[nb:], PEND[q], dt)
        ke, pe, spring = cs.energies(t, y, w)
        scal[i, 3], scal[i, 4] = ke, pe + spring
        if d.wheels.shape[0] > 0:
            cs.body_twelve(t, y, w.body)
            ct.paper_pose_twist(w.body, pose, twist)
            ct.wheel_loads(d, _rotation(pose), pose, twist, loads[i])


@njit(cache=True)
def _magnetic(d, cur, pend, dt):
    """Magnetic energy (J, both walls) of the window's mesh currents ``cur`` (kA) and the
    retired meshes' pending energy ``pend`` ``dt`` s into the step."""
    W = int(d.line[3])
    out = 0.0
    for c in range(cur.size):
        out += d.half_l[0 if c < 2 * W else 1] * (KA * cur[c]) ** 2
    for kind in range(2):
        out += pend[kind] * np.exp(-2.0 * dt * d.rl[kind])
    return out


@njit(cache=True)
def heights(t, w, ps, out):
    """The SCMs' heights (paper z, left then right) on their bogies at every plant state."""
    for i in range(ps.shape[0]):
        cs.scm_points(t, ps[i], w)
        out[i] = w.pos[:, 2]


class CompiledRecorder6(SuspendedRecorder6):
    """:class:`SuspendedRecorder6` of an engine run: the same record, evaluated compiled."""

    def __init__(self, cfg, d, t: cs.TreeData, er, accelerations):
        from maglev_drake.dynamics.suspended_plant_6dof import SuspendedKinematics6

        self.cfg, self.profile, self.d, self.t, self.er = cfg, None, d, t, er
        self.kin = SuspendedKinematics6(cfg)
        self.sv, self.accelerations = self.kin.sv, accelerations
        self.iz = t.qi[:, 0].tolist()
        self.ip = t.qi[:, -1].tolist() if self.sv.pitch_free else []

    def _states(self, t, ps, steps):
        return ps

    def _evaluate(self, t, ps) -> dict:
        d, tr, er = self.d, self.t, self.er
        N, n2 = len(t), tr.scm_b.size
        seg, xb, xdb = et.segments(er, t)
        out = (np.empty((N, n2, 3)), np.empty((N, 2 * tr.nq)), np.empty((N, 5)),
               np.zeros((N, d.wheels.shape[0])))
        log = (er.t, er.x, er.xd, xb, xdb, er.base, er.pending)
        samples(d, tr, cs.work_arrays(tr), log, np.asarray(t, float), seg, np.ascontiguousarray(ps, float), out)
        fxyz, xdot, scal, loads = out
        ev = {"scm_forces": fxyz[..., 2], "scm_forces_xyz": fxyz.reshape(N, -1), "xdot": xdot,
              "drag": scal[:, :1], "joule_power": scal[:, 1:2],
              "magnetic_energy": scal[:, 2:3], "ke": scal[:, 3], "pe": scal[:, 4]}
        if d.wheels.shape[0] > 0:
            ev["wheel_loads"] = loads
        return ev

    def _heave(self, ps) -> np.ndarray:
        return centre_heights(self.t, ps)


def centre_heights(t: cs.TreeData, ps) -> np.ndarray:
    """The bogie centres' heights (N, n_bogie, paper z) at the plant states ``ps``."""
    out = np.empty((len(ps), t.xb.size))
    _centres(t, cs.work_arrays(t), np.ascontiguousarray(ps, float), out)
    return out


@njit(cache=True)
def _centres(t, w, ps, out):
    """:func:`centre_heights` into ``out``."""
    for i in range(ps.shape[0]):
        cs.frames(t, ps[i], w.R, w.F, w.J)
        for b in range(t.xb.size):
            out[i, b] = -w.F[1 + b, 0, 2]


def run(vehicle: VehicleModel, mmf_kat: float, z0: float, pitch0: float, v0: float,
        duration: float, integrator, lateral0=(0.0, 0.0, 0.0)):
    """Step 2 on the engine: ``(model, run)`` for :func:`run_loop.resample` (:func:`columns`);
    arguments those of :func:`maglev_drake.studies.engine_two_side.run`."""
    coils, d = et.prepare(vehicle, mmf_kat, duration)
    t = cs.tree_data(vehicle.cfg)
    plant0, i0, base = cs.start(d, t, coils, z0, pitch0, v0, lateral0)
    t_wall = time.perf_counter()
    er = cs.run(d, t, plant0, i0, base, integrator[1], duration)
    ran = et.finished(d, er, integrator, time.perf_counter() - t_wall)

    work = cs.work_arrays(t)

    def scm_heights(state):
        s = np.atleast_2d(np.asarray(state, float))
        out = np.empty((s.shape[0], t.scm_b.size))
        heights(t, work, np.ascontiguousarray(s), out)
        return out.reshape(np.shape(state)[:-1] + (-1,))

    record = CompiledRecorder6(vehicle.cfg, d, t, er, run_loop._paper_accelerations)
    return run_loop.Model(None, None, dataset=record, heights=scm_heights), ran


def columns(cfg):
    """(plant columns of the step log, (position, velocity) pairs with q_dot = v) for
    :func:`run_loop.resample`: the plant's 2 nq states; the translation and the bogie joints."""
    nq = cs.tree_data(cfg).nq
    return np.arange(2 * nq), [(i, nq + i) for i in range(3, nq)]
