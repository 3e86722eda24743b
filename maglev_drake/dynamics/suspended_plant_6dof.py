"""The suspended vehicle in 6 DOF: a free car body on bogies, and the motion of the SCMs they carry.

The MultibodyPlant (continuous): the car body on the RpyFloatingJoint of
:func:`maglev_drake.dynamics.vehicle.add_vehicle` (``dof=6``: q = [roll_d, pitch_d, yaw_d, x,
y_d, z_d], v = [w_W, v_WBo], Drake axes z up, y left), then per bogie b exactly the joints of
:mod:`maglev_drake.dynamics.suspended_plant`
(:func:`~maglev_drake.dynamics.suspended_plant.add_bogies`): a PrismaticJoint from body point (X_b, 0, 0) along the body's z (slider s_b, spring k at
-d0_b = -P_b / k, damper c as joint damping), then the lateral suspension: with
``suspension.k_y > 0`` a PrismaticJoint along the body's y (sway u_b relative to the body, a
``PrismaticSpring`` 2 k_y at 0, damping 2 c_y: both sides), with ``suspension.k_roll > 0`` a
RevoluteJoint about the body's x through the bogie centre (roll r_b relative to the body,
``RevoluteSpring`` k_roll, damping c_roll: per bogie, not doubled), and with
``suspension.bogie_pitch`` a RevoluteJoint about the body's y. Each bogie is one rigid body for
both sides (masses, vertical stiffness and damping of ``[suspension]`` doubled, as the planar
plant); the bogie's yaw is the body's. ``k_y = 0`` (``k_roll = 0``) leaves out the sway (roll)
joint: the bogie follows the body's sway (roll), the laterally rigid bogie of the 6-DOF model
before the lateral suspension. The springs are joint forces, functions of the joint
coordinates only. The guide wheels act on the car body (the diagram's
:class:`~maglev_drake.dynamics.systems.guide_wheel_system.GuideWheelSystem` on the body's 12
states, :mod:`maglev_drake.dynamics.suspended_builder`).

Masses (paper axes, vehicle C.G. r_G = (0, 0, c), c = ``vehicle.cg_z``): the body keeps
m_B = m - sum m_b with its C.G. at r_B = (x_c, 0, c_B) of
:class:`~maglev_drake.dynamics.suspension.SuspendedVehicle`; bogie b is a mass m_b at its
centre r_b = (X_b, 0, 0) with the central inertia diag(J_b, J_b, J_b) ([estimate]: the config
gives only the bogie's pitch inertia J_b; its roll and yaw inertia are taken equal to it, as the
planar plant's isotropic bogie). The body's central inertia is what is left of the whole
vehicle's ``vehicle.inertia`` I_G (about r_G):

    I_B = I_G - m_B P(r_B - r_G) - sum_b [J_b 1 + m_b P(r_b - r_G)],   P(d) = |d|^2 1 - d d^T

(an xz product of inertia from the body's C.G. offset included). Its pitch entry is
:func:`maglev_drake.config.body_pitch_inertia`; stiff springs give back the rigid 6-DOF vehicle
(mass, C.G. and inertia tensor about the C.G. exactly).

SCM kinematics (:class:`SuspendedKinematics6`): SCM k of bogie b and side s is the bogie-frame
point (X_k - X_b, Y_s, 0) (paper; Y_L = -scm_y), its world position, velocity and translational
Jacobian J_k = dv_k/dv from the plant (``CalcPointsPositions``,
``CalcJacobianTranslationalVelocity`` with respect to v), converted to paper axes by
:func:`maglev_drake.dynamics.frames.paper_to_drake` only. The generalized force of the SCM
forces F_k (paper) is Q = sum_k J_k^T F_k (a frame flip is orthogonal, so paper and Drake
give the same Q); as in the rigid two-wall model the drag F_x is balanced by the propulsion at
each SCM and is left out of Q (x is free).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (JacobianWrtVariable, RotationalInertia, RpyFloatingJoint,
                                    SpatialInertia, default_model_instance)

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.dynamics.suspended_plant import SuspendedHandles, add_bogies
from maglev_drake.dynamics.suspension import SuspendedVehicle, body_inertia, lateral_joints
from maglev_drake.dynamics.vehicle import paper_state

_FLIP = np.diag(paper_to_drake(np.ones(3)))


def add_suspended_vehicle_6dof(builder, cfg: Config):
    """Add the plant of the module docstring; return ``(plant, SuspendedHandles)`` (dof 6,
    ``joints`` the floating joint)."""
    sv = SuspendedVehicle(cfg)
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    plant.set_name("plant")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg.vehicle.gravity])
    inst = default_model_instance()
    i_d = _FLIP @ body_inertia(cfg, sv) @ _FLIP
    body = plant.AddRigidBody("car_body", inst, SpatialInertia.MakeFromCentralInertia(
        sv.m_body, paper_to_drake([sv.x_c, 0.0, sv.c_body]),
        RotationalInertia(i_d[0, 0], i_d[1, 1], i_d[2, 2], i_d[0, 1], i_d[0, 2], i_d[1, 2])))
    joint = plant.AddJoint(RpyFloatingJoint("floating", plant.world_frame(), body.body_frame()))
    bogies, zj, pj = add_bogies(plant, body, sv, RotationalInertia(sv.j_b, sv.j_b, sv.j_b), inst,
                                lateral_joints(cfg))
    plant.Finalize()
    assert joint.position_start() == 0 and joint.velocity_start() == 0
    return plant, SuspendedHandles(6, body, (joint,), bogies, zj, pj)


class SCMMotion(NamedTuple):
    """World positions and velocities (2, n, 3) of the SCMs (paper axes, left then right) and
    their translational Jacobians (2n, 3, n_v) with respect to the plant's velocities."""

    pos: np.ndarray
    vel: np.ndarray
    jac: np.ndarray


class SuspendedKinematics6:
    """SCM motions and generalized forces of the 6-DOF suspended plant (module docstring).

    ``n_state``, ``n_v`` are known from the config; the plant is bound by :meth:`bind` once
    built (the kinematics keep a plant context of their own)."""

    def __init__(self, cfg: Config):
        self.sv = sv = SuspendedVehicle(cfg)
        self.nq = 6 + sv.n_bogie * (1 + sv.pitch_free + len(lateral_joints(cfg)))
        self.n_state, self.n_v = 2 * self.nq, self.nq
        n, y = len(sv.X), cfg.vehicle.scm_y
        self.n_scm = n
        self.rows, self.points = [], []
        for b, grp in enumerate(sv.groups):
            arm = sv.X[grp] - sv.xb[b]
            pts = np.column_stack([np.tile(arm, 2), np.repeat([-y, y], len(grp)),
                                   np.zeros(2 * len(grp))])
            self.rows.append(np.concatenate([grp, n + grp]))
            self.points.append(np.asarray(paper_to_drake(pts)).T.copy())   # (3, m), Drake
        self.plant = self.context = self.frames = None

    def bind(self, plant, handles: SuspendedHandles) -> None:
        """Use ``plant`` (finalised) and its bogie frames."""
        self.plant, self.context = plant, plant.CreateDefaultContext()
        self.frames = [b.body_frame() for b in handles.bogies]

    def motion(self, state) -> SCMMotion:
        """:class:`SCMMotion` at the plant state ``state``."""
        plant, ctx, world = self.plant, self.context, self.plant.world_frame()
        plant.SetPositionsAndVelocities(ctx, np.asarray(state, float))
        v = np.asarray(state, float)[self.nq:]
        n2 = 2 * self.n_scm
        pos, jac = np.empty((n2, 3)), np.empty((n2, 3, self.n_v))
        for rows, pts, frame in zip(self.rows, self.points, self.frames):
            pos[rows] = plant.CalcPointsPositions(ctx, frame, pts, world).T
            jac[rows] = plant.CalcJacobianTranslationalVelocity(
                ctx, JacobianWrtVariable.kV, frame, pts, world, world).reshape(len(rows), 3, -1)
        pos, jac = pos * _FLIP.diagonal(), jac * _FLIP.diagonal()[:, None]
        vel = jac @ v
        return SCMMotion(pos.reshape(2, -1, 3), vel.reshape(2, -1, 3), jac)

    def generalized_force(self, motion: SCMMotion, forces) -> np.ndarray:
        """Q = sum_k J_k^T F_k (n_v) of the SCM forces (2, n, 3, paper axes), F_x left out."""
        f = np.asarray(forces, float).reshape(-1, 3).copy()
        f[:, 0] = 0.0
        return np.einsum("kcv,kc->v", motion.jac, f)

    def centres(self, state) -> np.ndarray:
        """World positions (n_bogie, 3, paper axes) of the bogie centres."""
        plant, ctx = self.plant, self.context
        plant.SetPositionsAndVelocities(ctx, np.asarray(state, float))
        return np.array([paper_to_drake(plant.CalcPointsPositions(
            ctx, f, np.zeros((3, 1)), plant.world_frame())[:, 0]) for f in self.frames])

    def body_state(self, state) -> np.ndarray:
        """The car body's 12 states [q_body, v_body] (:func:`vehicle.paper_kinematics`'s order)."""
        s = np.asarray(state)
        return np.concatenate([s[..., :6], s[..., self.nq:self.nq + 6]], axis=-1)

    def selector(self) -> np.ndarray:
        """(12, n_state) matrix of :meth:`body_state`."""
        return self.body_state(np.eye(self.n_state)).T.copy()

    def plant_state(self, z0, pitch0=0.0, lateral0=(0.0, 0.0, 0.0), x_dot=0.0) -> np.ndarray:
        """Plant state: the body at (z0, pitch0) (paper) and ``lateral0`` = (y0 m, roll0, yaw0
        rad, paper) moving at ``x_dot``; every slider at s_b = 0 (each spring at its static
        deflection d0_b, the SCMs where the rigid body puts them) and psi_b = 0."""
        y0, roll0, yaw0 = lateral0
        body = paper_state(6, z0, pitch0, x_dot=x_dot)
        body[0], body[2] = paper_to_drake([roll0, 0.0, yaw0])[[0, 2]]
        body[4] = paper_to_drake([0.0, y0, 0.0])[1]
        out = np.zeros(self.n_state)
        out[:6], out[self.nq:self.nq + 6] = body[:6], body[6:]
        return out
