"""Both sides' ground-coil circuits (optionally cross-connected) driving the 6-DOF car body.

The physics is :mod:`maglev_drake.em.two_side_circuit` (its docstring states the meshes, EMFs
and forces); this system is a thin Drake wrapper of its numpy :func:`evaluate`. The coil line,
window, coupling taper and steady start are those of the one-side model
(:mod:`maglev_drake.dynamics.systems.coil_current_system`, read-only), so with a symmetric
vehicle the figure-eight meshes of both sides carry exactly the one-side model's currents.

Plant state (``dynamics/vehicle.py``, dof=6): q = [roll_d, pitch_d, yaw_d, x, y_d, z_d], v =
[w_W, v_WBo] in Drake's world axes (z up, y left). Paper pose (x, y, z, roll, pitch, yaw) =
(x, -y_d, -z_d, roll_d, -pitch_d, -yaw_d) and the paper twist is the Drake one with y and z
flipped (``frames.paper_to_drake``, exact for the angular velocity too). The generalized force
is the spatial force about the body origin, [sum r_k x F_k, sum F_k] in Drake axes, r_k = R r_k
the SCM centre relative to the origin: exactly J^T F for the RpyFloatingJoint's velocities. F_k
holds the lateral and vertical forces; the drag is balanced by the propulsion at each SCM (the
paper's assumption, as in the one-side model) and is an output only.

State: the mesh currents (kA) of every coil position of the line, [a_L, a_R(, g)]. Outputs:
``generalized_force`` (6), ``scm_forces`` (2n F_z, paper sign, left 1..n then right),
``scm_forces_xyz`` (6n: F_x, F_y, F_z per SCM, left then right, paper axes), ``drag`` (N),
``joule_power`` (W), ``magnetic_energy`` (J), ``scm_power`` (W), all of both sides.

With ``kinematics`` (the suspended vehicle's
:class:`~maglev_drake.dynamics.suspended_plant_6dof.SuspendedKinematics6`) the input is that
plant's state, the SCMs are evaluated at their bogie poses (world positions and velocities,
:func:`two_side_circuit.evaluate_points`) and the generalized force is the kinematics' J^T F on
the bogie frames (n_v entries).
Float only (no linearisation: the lateral modes come from the moving-frame route,
:mod:`maglev_drake.em.lateral_response`).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from maglev_drake.config import Config, ConfigError
from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.em.coupled_model import MARGIN, coupled_model, coupling_table, steady_currents
from maglev_drake.em.coil_window import coupling_terms
from maglev_drake.em.two_side_circuit import (TwoSideModel, body_points, evaluate,
                                              evaluate_compiled, evaluate_points,
                                              evaluate_points_compiled, joule_power, kernel_args,
                                              magnetic_energy, mesh_constants)


def two_side_model(cfg: Config, mmf_kat: float, motional=None, margin: float = MARGIN,
                   x_first=None, coil_offsets=None, lateral_offsets=None, n_coils=None):
    """:class:`TwoSideModel` on the one-side model's line and window; also that one-side model.

    ``coil_offsets`` and ``lateral_offsets``: per coil of the whole line, (n,) for both walls
    alike or (2, n) left then right, in m: vertical (paper z down) and lateral (towards the SCMs,
    narrowing the gap). None = zeros."""
    one = coupled_model(cfg, mmf_kat, motional, margin, x_first, None, n_coils)
    table = coupling_table(one.par, one.cut, one.n_slots)
    full = int(cfg.ground.track_length / one.par.pitch) + 1
    offs = [_per_wall(name, a, full, one.line.n_coils) for name, a in
            (("coil_offsets", coil_offsets), ("lateral_offsets", lateral_offsets))]
    model = TwoSideModel(
        par=one.par, line=one.line, points=body_points(one.scm_x, cfg.vehicle.scm_y),
        scm_inputs=one.scm_inputs, motional=one.motional, cut=one.cut, n_slots=one.n_slots,
        offsets=offs[0], lateral=offs[1], mesh=mesh_constants(cfg, one.par.L, one.par.R),
        taper=table.taper, terms=coupling_terms(one.par), taper_width=table.taper_width)
    return model, one


def _per_wall(name, a, full, n):
    """(2, n) offsets of both walls from None, (full,) or (2, full) values (m)."""
    if a is None:
        return None
    a = np.asarray(a, float)
    if a.shape == (full,):
        a = np.stack([a, a])
    if a.shape != (2, full) or not np.all(np.isfinite(a)):
        raise ConfigError(name, f"shape {a.shape}",
                          f"must be {full} finite offsets (m) per coil, or 2 x {full} (left, right)")
    return a[:, :n]


def paper_pose_twist(state):
    """(pose, twist) of :func:`two_side_circuit.scm_kinematics` from a 6-DOF plant state."""
    s = np.asarray(state, float)
    rpy = paper_to_drake(s[0:3])
    pos = paper_to_drake(s[3:6])
    return (np.concatenate([pos, rpy]),
            np.concatenate([paper_to_drake(s[9:12]), paper_to_drake(s[6:9])]))


def generalized_force(ev) -> np.ndarray:
    """[sum r x F, sum F] in Drake axes (6) of an evaluation's per-SCM F_y and F_z: the drag F_x
    is balanced by the propulsion at each SCM (the paper's assumption, as the one-side model:
    x is free), so it is an output only."""
    f = ev.forces.reshape(-1, 3)
    r = ev.arms.reshape(-1, 3)
    fy, fz = f[:, 1], f[:, 2]                      # r x (0, fy, fz), summed (np.cross is slow)
    tau = [float(r[:, 1] @ fz - r[:, 2] @ fy), -float(r[:, 0] @ fz), float(r[:, 0] @ fy)]
    return np.concatenate([paper_to_drake(tau), paper_to_drake([0.0, fy.sum(), fz.sum()])])


class TwoSideCoilCurrentSystem(LeafSystem):
    """Mesh currents of both walls driven by the 6-DOF body's motion; forces on the body.

    Inputs ``vehicle_state`` (12, or the ``kinematics``' plant state) and ``scm_currents``
    (2n, as the one-side system's; left unconnected it reads [polarity * MMF, 0]). Parameters:
    see :func:`two_side_model`; ``fast``: evaluate through the compiled kernel (default) or the
    numpy reference; ``kinematics``: SCMs on bogies (module docstring).
    """

    def __init__(self, cfg: Config, mmf_kat: float, motional=None, margin: float = MARGIN,
                 x_first=None, coil_offsets=None, lateral_offsets=None, n_coils=None,
                 fast: bool = True, kinematics=None):
        super().__init__()
        self.cfg, self.dof, self.fast, self.kinematics = cfg, 6, bool(fast), kinematics
        n_state, n_v = (12, 6) if kinematics is None else (kinematics.n_state, kinematics.n_v)
        self.model, self.one_side = two_side_model(cfg, mmf_kat, motional, margin, x_first,
                                                   coil_offsets, lateral_offsets, n_coils)
        self.kernel_args = kernel_args(self.model) if self.fast else None
        n = self.model.n_scm
        self._state_port = self.DeclareVectorInputPort("vehicle_state", n_state)
        self._scm_port = self.DeclareVectorInputPort("scm_currents", 2 * n)
        self.DeclareContinuousState(self.model.n_state)
        inputs = {self._state_port.ticket(), self._scm_port.ticket(), self.xc_ticket()}
        self._eval = self.DeclareCacheEntry(
            "two_side_evaluation",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc), inputs)
        deps = {self._eval.ticket()}
        outputs = {
            "generalized_force": (n_v, lambda e: e[0]),
            "scm_forces": (2 * n, lambda e: e[1].forces[..., 2].ravel()),
            "scm_forces_xyz": (6 * n, lambda e: e[1].forces.ravel()),
            "drag": (1, lambda e: [e[1].forces[..., 0].sum()]),
            "scm_power": (1, lambda e: [e[1].scm_power]),
        }
        for name, (size, get) in outputs.items():
            self.DeclareVectorOutputPort(
                name, size, lambda c, out, g=get: out.SetFromVector(np.asarray(
                    g(self._eval.Eval(c)), float)), deps)
        for name, law in (("joule_power", joule_power), ("magnetic_energy", magnetic_energy)):
            self.DeclareVectorOutputPort(
                name, 1, lambda c, out, f=law: out.SetAtIndex(0, f(
                    self.model, c.get_continuous_state_vector().CopyToVector())),
                {self.xc_ticket()})

    def evaluate(self, state, i_ka, scm_inputs=None):
        """:func:`two_side_circuit.evaluate` (with ``fast``, its compiled kernel; with
        ``kinematics`` at the SCMs' bogie poses) for a plant state and mesh currents (kA)."""
        return self.evaluate_with_force(state, i_ka, scm_inputs)[1]

    def evaluate_with_force(self, state, i_ka, scm_inputs=None):
        """(generalized force, :meth:`evaluate`) for a plant state and mesh currents (kA)."""
        if self.kinematics is not None:
            mo = self.kinematics.motion(state)
            e = (evaluate_points_compiled(self.model, self.kernel_args, i_ka, mo.pos, mo.vel,
                                          scm_inputs) if self.fast
                 else evaluate_points(self.model, i_ka, mo.pos, mo.vel, scm_inputs))
            return self.kinematics.generalized_force(mo, e.forces), e
        if self.fast:
            e = evaluate_compiled(self.model, self.kernel_args, i_ka, *paper_pose_twist(state),
                                  scm_inputs)
        else:
            e = evaluate(self.model, i_ka, *paper_pose_twist(state), scm_inputs)
        return generalized_force(e), e

    def _calc(self, context, value):
        u = self._scm_port.Eval(context) if self._scm_port.HasValue(context) else None
        value.set_value(self.evaluate_with_force(
            self._state_port.Eval(context), context.get_continuous_state_vector().CopyToVector(),
            u))

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(self._eval.Eval(context)[1].rate)

    def steady_state(self, z0, v, pitch0=0.0, x0=0.0):
        """Mesh currents (kA) of the centred vehicle's periodic steady state at a held pose: each
        figure-eight mesh the one-side model's over its own wall's vertical offsets, no guidance
        current (exact for equal walls; with unequal walls a start transient remains)."""
        from dataclasses import replace

        walls = [None, None] if self.model.offsets is None else list(self.model.offsets)
        parts = [steady_currents(replace(self.one_side, offsets=off), self.cfg, v, z0, pitch0, x0)
                 for off in walls]
        if self.model.mesh.cross_connected:
            parts.append(np.zeros_like(parts[0]))
        return np.concatenate(parts)

    def set_steady_currents(self, context, z0, v, pitch0=0.0, x0=0.0):
        """Set the mesh currents in ``context`` to :meth:`steady_state`."""
        context.get_mutable_continuous_state_vector().SetFromVector(
            self.steady_state(z0, v, pitch0, x0))
