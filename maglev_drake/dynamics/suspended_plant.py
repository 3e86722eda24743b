"""The suspended vehicle in Drake: car body on bogies, and the kinematics of the points they carry.

The diagrams around it (coils, wheels, drive) are :mod:`maglev_drake.dynamics.suspended_builder`'s.

The MultibodyPlant (continuous, planar, 3-DOF body as :mod:`maglev_drake.dynamics.vehicle`):
the car body (mass m_B, C.G. at body point (x_c, c_B), pitch inertia J_B of
:mod:`maglev_drake.dynamics.suspension`) on the x -> z -> pitch joint chain; per bogie b a
PrismaticJoint from the body frame at body point (X_b, 0, 0) along the body's z axis (Drake z
up: coordinate s_b, paper offset d_b ~ -s_b) with the damper as the joint's damping c and a
``PrismaticSpring`` of stiffness k, nominal position -d0_b = -P_b / k (the moving-frame model's
natural offset: the bogie in the SCM plane at the design load), then with
``suspension.bogie_pitch`` a RevoluteJoint about y (relative pitch psi_b, a ``RevoluteSpring``
k_pitch when > 0) to the bogie body (mass m_b, pitch inertia J_b, C.G. at its centre); every
mass and stiffness planar, i.e. both sides' (doubled). Gravity by the plant.

SCM kinematics (:class:`SuspendedKinematics`, exact, Drake axes, theta the body's pitch,
phi = theta + psi_b the bogie's, a_k = X_k - X_b):

    x_k = x + X_b cos(theta) + s_b sin(theta) + a_k cos(phi)
    z_k = z - X_b sin(theta) + s_b cos(theta) - a_k sin(phi)

their rates by the chain rule, and the generalized force of the SCMs' vertical forces (world
vertical, both sides) Q = 2 sum_k F_z,k dz_k/dq. The coupled coil system
(:class:`maglev_drake.dynamics.systems.coil_current_system.CoilCurrentSystem` with
``kinematics``) evaluates the coils from these SCM motions (numpy reference path); the diagram
that wires them is :mod:`maglev_drake.dynamics.suspended_builder`'s.

Differences from the moving-frame model of :mod:`maglev_drake.dynamics.suspension`: the spring
acts along the body's z axis (the moving-frame model: the world vertical) and the bogie moves
along x with its slider (s_b sin theta); with s_b ~ 0 at the trim both are second order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, PrismaticJoint, PrismaticSpring,
                                    RevoluteJoint, RevoluteSpring, RotationalInertia,
                                    SpatialInertia, default_model_instance)

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import paper_to_drake, pitch_paper, z_paper
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.dynamics.vehicle import _add_planar_body


@dataclass(frozen=True)
class SuspendedHandles:
    """What :func:`add_suspended_vehicle` put into the plant: the body and its joints, per
    bogie its body, its prismatic joint and (or None) its pitch joint."""

    dof: int
    body: object
    joints: tuple
    bogies: tuple
    bogie_z: tuple
    bogie_pitch: tuple


def add_suspended_vehicle(builder, cfg: Config):
    """Add the continuous plant of the module docstring; return ``(plant, SuspendedHandles)``."""
    sv = SuspendedVehicle(cfg)
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    plant.set_name("plant")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg.vehicle.gravity])
    inst = default_model_instance()
    body_inertia = SpatialInertia.MakeFromCentralInertia(
        sv.m_body, paper_to_drake([sv.x_c, 0.0, sv.c_body]),
        RotationalInertia(sv.j_body, sv.j_body, sv.j_body))
    body, joints = _add_planar_body(plant, body_inertia, inst)
    bogies, zj, pj = add_bogies(plant, body, sv, RotationalInertia(sv.j_b, sv.j_b, sv.j_b), inst)
    plant.Finalize()
    assert [j.position_start() for j in joints] == [0, 1, 2]
    return plant, SuspendedHandles(3, body, joints, bogies, zj, pj)


def add_bogies(plant, body, sv: SuspendedVehicle, inertia, inst, lateral=()):
    """Per bogie b of ``sv``: a FixedOffsetFrame on ``body`` at body point (X_b, 0, 0), the
    PrismaticJoint along the body's z (damping c, ``PrismaticSpring`` k at -d0_b), then the
    ``lateral`` joints (6 DOF: ``(name, damping, stiffness)``, "y" a PrismaticJoint
    ``bogie_<b>_y``, "roll" a RevoluteJoint ``bogie_<b>_roll``, springs at 0), with
    ``pitch_free`` a RevoluteJoint about y (``RevoluteSpring`` k_pitch when > 0), the bogie
    body (mass m_b, central rotational inertia ``inertia``, Drake axes), massless links
    between. Returns (bogies, prismatic joints, pitch joints or None) as tuples."""
    bogies, zj, pj = [], [], []
    for b, xb in enumerate(sv.xb):
        name = f"bogie_{b + 1}"
        bogie = plant.AddRigidBody(name, inst, SpatialInertia.MakeFromCentralInertia(
            sv.m_b, [0.0, 0.0, 0.0], inertia))
        parent = plant.AddFrame(FixedOffsetFrame(f"{name}_attach", body.body_frame(),
                                                 RigidTransform([float(xb), 0.0, 0.0])))
        specs = [("z", [0.0, 0.0, 1.0], sv.c, sv.k, float(-sv.d0[b]))]
        specs += [(n, [0.0, 1.0, 0.0] if n == "y" else [1.0, 0.0, 0.0], c, k, 0.0)
                  for n, c, k in lateral]
        if sv.pitch_free:
            specs.append(("pitch", [0.0, 1.0, 0.0], 0.0, sv.k_p, 0.0))
        joints = {}
        for i, (kind, axis, c, k, rest) in enumerate(specs):
            child = (bogie if i == len(specs) - 1 else
                     plant.AddRigidBody(f"{name}_{kind}_link", inst, SpatialInertia.Zero()))
            slide = kind in ("z", "y")
            joint = plant.AddJoint((PrismaticJoint if slide else RevoluteJoint)(
                f"{name}_{kind}", parent, child.body_frame(), axis, damping=c))
            if k > 0:
                plant.AddForceElement((PrismaticSpring if slide else RevoluteSpring)(
                    joint, rest, k))
            joints[kind], parent = joint, child.body_frame()
        bogies.append(bogie)
        zj.append(joints["z"])
        pj.append(joints.get("pitch"))
    return tuple(bogies), tuple(zj), tuple(pj)


class SuspendedKinematics:
    """SCM motions and generalized forces of the suspended plant (module docstring).

    ``n_state``, ``n_v`` are known from the config; the joints' state indices are bound by
    :meth:`bind` once the plant is built. ``points``: ``(X, bogie)`` body abscissas (m) of
    other points carried by bogies and the bogie index of each (the landing wheels,
    :mod:`maglev_drake.dynamics.suspended_builder`); default the SCMs."""

    def __init__(self, cfg: Config, points=None):
        self.sv = sv = SuspendedVehicle(cfg)
        X, self.bogie_of = (sv.X, sv.bogie_of) if points is None else map(np.asarray, points)
        self.nq = 3 + sv.n_bogie * (2 if sv.pitch_free else 1)
        self.n_state, self.n_v = 2 * self.nq, self.nq
        self.arm = (X - sv.xb[self.bogie_of]).tolist()
        self.xb = sv.xb[self.bogie_of].tolist()
        self.iz = self.ip = None

    def bind(self, handles: SuspendedHandles) -> None:
        """Per point, the position index of its bogie's slider and pitch joint (-1: none)."""
        b = self.bogie_of
        self.iz = [handles.bogie_z[k].position_start() for k in b]
        self.ip = [-1 if handles.bogie_pitch[k] is None else handles.bogie_pitch[k].position_start()
                   for k in b]

    def _terms(self, state):
        q, v = state[:self.nq], state[self.nq:]
        th, thd = q[2], v[2]
        c, s = math.cos(th), math.sin(th)
        for k, (a, xb) in enumerate(zip(self.arm, self.xb)):
            sb, sbd = q[self.iz[k]], v[self.iz[k]]
            psi, psid = (q[self.ip[k]], v[self.ip[k]]) if self.ip[k] >= 0 else (0.0, 0.0)
            c2, s2 = math.cos(th + psi), math.sin(th + psi)
            yield k, q, v, thd, c, s, a, xb, sb, sbd, psid, c2, s2

    def scm_motion(self, state):
        """Paper x, z (down), x_dot, z_dot of each SCM (four lists)."""
        x_k, z_k, xd_k, zd_k = [], [], [], []
        for k, q, v, thd, c, s, a, xb, sb, sbd, psid, c2, s2 in self._terms(state):
            x_k.append(q[0] + xb * c + sb * s + a * c2)
            z_k.append(z_paper(q[1] - xb * s + sb * c - a * s2))
            xd_k.append(v[0] + (-xb * s + sb * c) * thd + sbd * s - a * s2 * (thd + psid))
            zd_k.append(z_paper(v[1] + (-xb * c - sb * s) * thd + sbd * c
                                - a * c2 * (thd + psid)))
        return x_k, z_k, xd_k, zd_k

    def generalized_force(self, state, fz):
        """Q (n_v) of the SCMs' vertical forces ``fz`` (one side, paper sign), both sides."""
        Q = np.zeros(self.n_v)
        for k, q, v, thd, c, s, a, xb, sb, sbd, psid, c2, s2 in self._terms(state):
            f = 2.0 * z_paper(float(fz[k]))          # Drake's upward force, both sides
            Q[1] += f
            Q[2] += f * (-xb * c - sb * s - a * c2)
            Q[self.iz[k]] += f * c
            if self.ip[k] >= 0:
                Q[self.ip[k]] += f * (-a * c2)
        return Q

    def plant_state(self, handles: SuspendedHandles, q_paper, x=0.0, x_dot=0.0) -> np.ndarray:
        """Plant state at rest (but x_dot) from the moving-frame coordinates ``q_paper`` of
        :class:`maglev_drake.dynamics.suspension.SuspendedVehicle`, x at ``x``."""
        sv = self.sv
        qd = np.zeros(self.nq)
        th = pitch_paper(q_paper[1])
        qd[0], qd[1], qd[2] = x, z_paper(q_paper[0]), th
        c, s = math.cos(th), math.sin(th)
        for b, xb in enumerate(sv.xb):
            bz = z_paper(q_paper[sv.iz[b]])                 # bogie centre, Drake z
            qd[handles.bogie_z[b].position_start()] = (bz - qd[1] + xb * s) / c
            if handles.bogie_pitch[b] is not None:
                qd[handles.bogie_pitch[b].position_start()] = pitch_paper(q_paper[sv.iphi[b]]) - th
        vel = np.zeros(self.nq)
        vel[0] = x_dot
        return np.concatenate([qd, vel])
