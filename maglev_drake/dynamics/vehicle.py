"""The car body in a continuous MultibodyPlant and the kinematics every force system shares.

Two models of the guide-wheel clamping (paper §2: the wheels leave x, z and pitch free):

* ``dof=3``: PrismaticJoint(x) -> PrismaticJoint(z) -> RevoluteJoint(y) through two massless
  bodies, so the plant's state is ``[x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d]``.
* ``dof=6``: an RpyFloatingJoint, ``q = [roll_d, pitch_d, yaw_d, x, y_d, z_d]`` and
  ``v = [w_W, v_WBo]`` (angular velocity and body-origin velocity, both in world), with one
  LinearBushingRollPitchYaw per guide wheel, stiff and damped only in its lateral y axis, between a
  world frame and the wheel's contact point on the body. The wheels hold y and yaw; roll is held by
  the magnets (left and right SCMs move oppositely, see :func:`scm_heights_lr`). The bushing reads
  its displacement in a frame halfway between world and body, so a yaw angle psi at travel x
  would add a spurious lateral reading ~ x psi / 2; with the symmetric forces of this package yaw
  stays exactly zero.

The body frame origin is the centre of the plane through the SCM centre lines; the C.G. sits at
body point ``(0, 0, cg_z)`` (paper axes, z down). Gravity acts along Drake's -z.

The SCM forces are vertical in the world (the ground coils do not rotate). A force ``f_i`` (paper
sign: levitation < 0) on body point ``r_i`` gives, in Drake's world axes, the spatial force about
the body origin ``tau = sum r_i x F_i``, ``F = sum F_i`` with ``F_i = (0, 0, -f_i)``. With the
joint velocities above this spatial force *is* the generalized force (``J^T F``):
``[F_x, F_z, tau_y]`` for ``dof=3`` and ``[tau, F]`` for ``dof=6``. No longitudinal force acts:
the paper assumes propulsion balances drag (m s_CG'' = 0), so x is free.

Paper and Drake angles: the two frames differ by a rotation of pi about x, under which
``R_x(r) R_y(p) R_z(y)`` composes the same way with ``(r, p, y)_paper = (r, -p, -y)_Drake``, i.e.
:func:`frames.paper_to_drake` applies to the roll-pitch-yaw triple exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config, VehicleConfig
from maglev_drake.dynamics.frames import paper_to_drake, pitch_paper, z_paper

DOFS = (3, 6)
N_STATE = {3: 6, 6: 12}
N_V = {3: 3, 6: 6}


def _check_dof(dof):
    if dof not in DOFS:
        raise ValueError(f"dof must be one of {DOFS}, got {dof!r}")


@dataclass(frozen=True)
class PaperKinematics:
    """Body-origin pose and rates in the paper convention (z down, pitch nose-up positive).

    Every field is a float or an array over the state's batch axes (AutoDiff objects allowed).
    ``roll``, ``yaw`` and ``roll_dot`` are 0 for ``dof=3``.
    """

    x: object
    z: object
    pitch: object
    x_dot: object
    z_dot: object
    pitch_dot: object
    roll: object = 0.0
    yaw: object = 0.0
    roll_dot: object = 0.0


@dataclass(frozen=True)
class VehicleHandles:
    """What :func:`add_vehicle` put into the plant."""

    dof: int
    body: object
    joints: tuple
    bushings: tuple


def add_vehicle(builder, cfg: Config, dof: int = 3):
    """Add a continuous MultibodyPlant holding the car body; return ``(plant, VehicleHandles)``.

    The plant is finalised, named ``"plant"`` and has no geometry (no SceneGraph needed).
    """
    from pydrake.math import RigidTransform   # pydrake here only: the kinematics below need none
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import (FixedOffsetFrame, LinearBushingRollPitchYaw,
                                        RpyFloatingJoint, default_model_instance)

    _check_dof(dof)
    veh = cfg.vehicle
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    plant.set_name("plant")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -veh.gravity])
    inertia = _spatial_inertia(veh)
    world = plant.world_frame()
    bushings = ()
    if dof == 3:
        body, joints = _add_planar_body(plant, inertia, default_model_instance())
    else:
        body = plant.AddRigidBody("car_body", inertia)
        joints = (plant.AddJoint(RpyFloatingJoint("floating", world, body.body_frame())),)
        gw = cfg.guide_wheels
        k = [0.0, gw.lateral_stiffness, 0.0]
        c = [0.0, gw.lateral_damping, 0.0]
        wheels = []
        for i, point in enumerate(zip(gw.x, gw.y, gw.z) if gw.enabled else ()):
            p_d = RigidTransform(paper_to_drake(point))
            rail = plant.AddFrame(FixedOffsetFrame(f"rail_{i + 1}", world, p_d))
            wheel = plant.AddFrame(FixedOffsetFrame(f"wheel_{i + 1}", body.body_frame(), p_d))
            wheels.append(plant.AddForceElement(
                LinearBushingRollPitchYaw(rail, wheel, [0.0] * 3, [0.0] * 3, k, c)))
        bushings = tuple(wheels)
    plant.Finalize()
    # paper_kinematics() relies on this ordering of the state vector.
    assert [j.position_start() for j in joints] == ([0, 1, 2] if dof == 3 else [0])
    assert plant.num_multibody_states() == N_STATE[dof]
    return plant, VehicleHandles(dof=dof, body=body, joints=joints, bushings=bushings)


def _spatial_inertia(veh: VehicleConfig):
    from pydrake.multibody.tree import RotationalInertia, SpatialInertia

    return SpatialInertia.MakeFromCentralInertia(
        veh.mass, paper_to_drake([0.0, 0.0, veh.cg_z]), RotationalInertia(*veh.inertia))


def _add_planar_body(plant, inertia, instance):
    """Car body on the x -> z -> pitch joint chain (dof=3) in model instance ``instance``."""
    from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, SpatialInertia

    body = plant.AddRigidBody("car_body", instance, inertia)
    slide_x = plant.AddRigidBody("slider_x", instance, SpatialInertia.Zero())
    slide_z = plant.AddRigidBody("slider_z", instance, SpatialInertia.Zero())
    joints = (
        plant.AddJoint(PrismaticJoint("x", plant.world_frame(), slide_x.body_frame(),
                                      [1.0, 0.0, 0.0])),
        plant.AddJoint(PrismaticJoint("z", slide_x.body_frame(), slide_z.body_frame(),
                                      [0.0, 0.0, 1.0])),
        plant.AddJoint(RevoluteJoint("pitch", slide_z.body_frame(), body.body_frame(),
                                     [0.0, 1.0, 0.0])),
    )
    return body, joints


def add_planar_vehicles(builder, cfg: Config, n: int):
    """Add a continuous MultibodyPlant holding ``n`` independent 3-DOF car bodies, vehicle k in
    its own model instance ``"vehicle_k"``; return ``(plant, [VehicleHandles] * n)``.

    Each vehicle is the ``dof=3`` body of :func:`add_vehicle`. The vehicles' states are not
    assumed contiguous in the plant's state: read vehicle k's ``[x, z_d, theta_d]`` at the
    joints' ``position_start()`` and its rates at ``num_positions() + velocity_start()``
    (:func:`planar_state_index`).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n!r}")
    from pydrake.multibody.plant import MultibodyPlant

    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    plant.set_name("plant")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg.vehicle.gravity])
    inertia = _spatial_inertia(cfg.vehicle)
    handles = []
    for k in range(n):
        body, joints = _add_planar_body(plant, inertia, plant.AddModelInstance(f"vehicle_{k}"))
        handles.append(VehicleHandles(dof=3, body=body, joints=joints, bushings=()))
    plant.Finalize()
    assert plant.num_multibody_states() == n * N_STATE[3]
    return plant, handles


def planar_state_index(plant, handles):
    """Indices (n, 6) into the plant's state of each vehicle's ``[x, z_d, theta_d, x_dot,
    z_dot_d, theta_dot_d]`` (the order :func:`paper_kinematics` reads for ``dof=3``)."""
    nq = plant.num_positions()
    return np.array([[j.position_start() for j in h.joints]
                     + [nq + j.velocity_start() for j in h.joints] for h in handles], dtype=int)


def paper_kinematics(state, dof: int) -> PaperKinematics:
    """Paper-convention pose and rates from the plant's state vector (batch axes first)."""
    _check_dof(dof)
    s = np.asarray(state)
    if s.shape[-1] != N_STATE[dof]:
        raise ValueError(f"state must have {N_STATE[dof]} entries for dof={dof}, "
                         f"got {s.shape[-1]}")
    s = [s[..., k] for k in range(s.shape[-1])]  # views; cheaper than moveaxis in a callback
    if dof == 3:
        return PaperKinematics(x=s[0], z=z_paper(s[1]), pitch=pitch_paper(s[2]), x_dot=s[3],
                               z_dot=z_paper(s[4]), pitch_dot=pitch_paper(s[5]))
    roll, pitch, yaw = np.moveaxis(paper_to_drake(np.stack(s[:3], axis=-1)), -1, 0)  # exact
    # Drake's angular velocity in world -> roll-pitch-yaw rates (R = Rz(y) Ry(p) Rx(r)).
    p_d, y_d = s[1], s[2]
    wx, wy, wz = s[6], s[7], s[8]
    roll_dot = (np.cos(y_d) * wx + np.sin(y_d) * wy) / np.cos(p_d)
    pitch_dot_d = -np.sin(y_d) * wx + np.cos(y_d) * wy
    return PaperKinematics(x=s[3], z=z_paper(s[5]), pitch=pitch, x_dot=s[9],
                           z_dot=z_paper(s[11]), pitch_dot=pitch_paper(pitch_dot_d),
                           roll=roll, yaw=yaw, roll_dot=roll_dot)


def paper_state(dof: int, z, pitch=0.0, x=0.0, x_dot=0.0, z_dot=0.0, pitch_dot=0.0):
    """Plant state vector (float) for a paper-convention pose and rates; y, roll, yaw are 0."""
    _check_dof(dof)
    z_d, p_d = z_paper(z), pitch_paper(pitch)
    if dof == 3:
        return np.array([x, z_d, p_d, x_dot, z_paper(z_dot), pitch_paper(pitch_dot)], float)
    # With roll = yaw = 0 and only a pitch rate, w_W = (0, pitch_dot_d, 0).
    return np.array([0.0, p_d, 0.0, x, 0.0, z_d,
                     0.0, pitch_paper(pitch_dot), 0.0, x_dot, 0.0, z_paper(z_dot)], float)


def set_initial_state(plant, plant_context, dof: int, z0, pitch0=0.0, v=0.0, z_dot0=0.0,
                      pitch_dot0=0.0):
    """Set the plant's state from paper units: height z0 (m, down), pitch0 (rad, nose up),
    forward speed v, and the heave and pitch rates; x starts at 0."""
    plant.SetPositionsAndVelocities(
        plant_context, paper_state(dof, z0, pitch0, x_dot=v, z_dot=z_dot0, pitch_dot=pitch_dot0))


def scm_heights_lr(kin: PaperKinematics, scm_x, scm_y):
    """Heights (paper z, down) of the SCM centres, shape ``(..., 2, n)``: left then right.

    Body point ``(X, Y, 0)`` sits at ``z - X sin(pitch) + Y cos(pitch) sin(roll)``; the left
    SCMs are at Y = -scm_y (y points right). For ``dof=3`` both rows are equal.
    """
    # (frames.scm_heights gives the first two terms but fails on a 0-d AutoDiff pitch: np.sin
    # of a 0-d object array returns a bare scalar.) Angles get their trailing axes first.
    z, pitch, roll = (np.asarray(a)[..., None, None] for a in (kin.z, kin.pitch, kin.roll))
    lateral = np.array([[-scm_y], [scm_y]])
    return z - np.asarray(scm_x) * np.sin(pitch) + lateral * np.cos(pitch) * np.sin(roll)


def _rotation_rows(rpy_d):
    """Rows of R_WB = Rz(y) Ry(p) Rx(r) for Drake roll-pitch-yaw angles (scalars or arrays)."""
    r, p, y = rpy_d
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def _vertical_forces_to_generalized(f_paper, points_paper, kin: PaperKinematics, dof):
    """Generalized force of world-vertical forces ``f_paper`` (paper sign, shape (..., n)) at body
    points ``points_paper`` (paper body axes, shape (n, 3))."""
    # Angle by angle (not stacked): an object array mixing floats and AutoDiff breaks np.cos.
    flip = paper_to_drake(np.ones(3))
    rows = _rotation_rows([np.asarray(a)[..., None] * s
                           for a, s in zip((kin.roll, kin.pitch, kin.yaw), flip)])
    pts = paper_to_drake(points_paper).T  # (3, n) in Drake body axes
    rx = sum(rows[0][k] * pts[k] for k in range(3))
    ry = sum(rows[1][k] * pts[k] for k in range(3))
    fz_d = -np.asarray(f_paper)  # world-vertical force in Drake's z
    fz = fz_d.sum(axis=-1)
    tau_x, tau_y = (ry * fz_d).sum(axis=-1), (-rx * fz_d).sum(axis=-1)
    zero = 0.0 * fz
    if dof == 3:
        return np.stack([zero, fz, tau_y], axis=-1)
    return np.stack([tau_x, tau_y, zero, zero, zero, fz], axis=-1)


def generalized_force_from_scm(fz_paper, kin: PaperKinematics, scm_x, dof: int, scm_y=None):
    """Plant generalized force of the SCM vertical forces (J^T F).

    Parameters
    ----------
    fz_paper : array (..., n) or (..., 2n)
        Per-SCM vertical force, paper sign (levitation < 0). With n entries they are one side's
        forces and the other side carries the same (total twice); with 2n, left 1..n then
        right 1..n.
    kin : PaperKinematics
        From :func:`paper_kinematics` of the same state.
    scm_x : array (n,)
        Body X of the SCM centres (SCM centres at body points (X_i, -+scm_y, 0)).
    dof : 3 or 6
    scm_y : float, optional
        Lateral offset of the SCM centre lines. Needed only for per-side forces with dof=6 (the
        roll moment); equal sides give no roll moment and their lateral lever arms cancel.

    Returns
    -------
    array (..., nv)
        Generalized force in the plant's velocity order (Drake axes).
    """
    _check_dof(dof)
    xs = np.asarray(scm_x, float)
    n = len(xs)
    f = np.asarray(fz_paper)
    if dof == 3 and f.shape[-1] in (n, 2 * n):
        # planar: Q = (0, F_z,d, M_y,d) with world lever arm X cos(pitch); no points needed
        both = 2.0 if f.shape[-1] == n else 1.0
        fx = f if f.shape[-1] == n else f[..., :n] + f[..., n:]
        total = np.sum(fx, axis=-1)
        moment = np.sum(fx * xs, axis=-1) * np.cos(kin.pitch)
        return np.stack([0.0 * total, -both * total, both * moment], axis=-1)
    if f.shape[-1] == n:
        f = np.concatenate([f, f], axis=-1)
        scm_y = 0.0 if scm_y is None else scm_y
    elif f.shape[-1] != 2 * n:
        raise ValueError(f"fz_paper must have {n} or {2 * n} entries, got {f.shape[-1]}")
    elif scm_y is None:
        if dof == 6:
            raise ValueError("scm_y is needed for per-side SCM forces with dof=6")
        scm_y = 0.0
    points = np.column_stack([np.tile(xs, 2), np.repeat([-scm_y, scm_y], n), np.zeros(2 * n)])
    return _vertical_forces_to_generalized(f, points, kin, dof)


def gravity_generalized_force(kin: PaperKinematics, veh: VehicleConfig, dof: int):
    """Generalized force of gravity (weight m g at the C.G.), the same as the plant computes."""
    _check_dof(dof)
    weight = veh.mass * veh.gravity * np.ones(np.shape(kin.z) + (1,))
    return _vertical_forces_to_generalized(weight, np.array([[0.0, 0.0, veh.cg_z]]), kin, dof)
