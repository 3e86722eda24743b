"""The skyhook controller in the loop: damper-coil forces on the SCMs of the rigid body, with
the actuator's lag and force limit (:mod:`maglev_drake.dynamics.control_law`).

Paper axes (z down, pitch nose up); forces per side, positive down, both sides alike. SCM k's
absolute vertical velocity z_dot_k (:func:`skyhook_damper_system.scm_vertical_velocities`) is
what the noise-free Kalman filter of ``control_law`` estimates exactly (its error dynamics are
autonomous and start at zero: the filter is started on the true state), so the law's command
is r_k = -c_s z_dot_k. The actuator's internal force f_k (state, N, one per SCM) follows the
command clipped to the force limit F through one first-order lag T = 1 / w_a + tau
(:meth:`ControlLaw.lag`), and the force it applies is f_k clipped again (the actuator's
output saturates):

    f_k' = (clip(r_k, -F, F) - f_k) / T,   applied force clip(f_k, -F, F),

so the applied force never exceeds F, also where an RK step straddles the clip's kink (its
stages then overshoot the state by ~2 %, measured). The forces act on the body like the ideal
skyhook's (J^T F, :func:`maglev_drake.dynamics.vehicle.generalized_force_from_scm`); with T -> 0
and no clipping this is :class:`SkyhookDamperSystem`. The power fed into the vehicle is
P = sum_sides sum_k f_k z_dot_k (negative: the actuators absorb).

Input ``vehicle_state`` in the plant's layout (dof = 3): the plant's state itself with ideal
sensors (its state output has no feed-through, so no algebraic loop), or the estimator's
(:class:`~maglev_drake.dynamics.systems.estimator_system.EstimatorSystem`) with
``control.sensors = "simulated"``; outputs ``generalized_force``, ``actuator_forces`` (2n, left 1..n then right 1..n, paper
sign) and ``actuator_power`` (W). Scalar types float and AutoDiffXd; the float derivative
and generalized force in closed form (:func:`fast_rate`, :func:`fast_generalized_force`).

The suspended vehicle's actuators between each bogie and the body, the same lag and limit on
the skyhook/groundhook law, are :class:`BogieControlSystem` (its docstring).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.systems.skyhook_damper_system import scm_vertical_velocities
from maglev_drake.dynamics.vehicle import N_STATE, N_V, generalized_force_from_scm, paper_kinematics

DOF = 3


def clip1(x, limit: float):
    """One value clipped to [-limit, limit] (float or AutoDiff, through comparisons)."""
    return min(max(x, -limit), limit)


def clip(r, limit: float):
    """Elementwise clip to [-limit, limit] (float arrays of any shape; AutoDiff vectors
    through comparisons)."""
    if r.dtype != object:
        return np.clip(r, -limit, limit)
    return np.array([clip1(x, limit) for x in r], dtype=object)


def control_rates(force, state, vehicle, law: ControlLaw):
    """(f', z_dot_k (one side)): the module docstring's lag for one plant state."""
    kin = paper_kinematics(state, DOF)
    zd = scm_vertical_velocities(kin, vehicle.scm_x, vehicle.scm_y)[: len(vehicle.scm_x)]
    return (clip(-law.sky * zd, law.limit) - force) / law.lag, zd


def control_outputs(force, state, vehicle, limit: float):
    """(generalized force, 2n applied SCM forces, power into the vehicle) of actuator states
    ``force`` (one side, paper sign, clipped to +-``limit``) at plant state(s) ``state``
    (batch axes first)."""
    kin = paper_kinematics(state, DOF)
    zd = scm_vertical_velocities(kin, vehicle.scm_x, vehicle.scm_y)
    applied = clip(np.asarray(force), limit)
    f2 = np.concatenate([applied, applied], axis=-1)
    tau = generalized_force_from_scm(f2, kin, vehicle.scm_x, DOF, vehicle.scm_y)
    return tau, f2, (f2 * zd).sum(axis=-1)


def fast_rate(force, state, scm_x, law: ControlLaw) -> list:
    """Float closed form of :func:`control_rates` (dof 3, roll 0): z_dot_k = z_dot - X_k
    cos(pitch) pitch_dot (Drake axes: z_d = -z, theta_d = -pitch), plain floats (evaluated at
    every stage). Equal to the general path to round-off (tested)."""
    zd, pd = z_paper(state[4]), math.cos(state[2]) * pitch_paper(state[5])
    c, F, T = law.sky, law.limit, law.lag
    return [(clip1(-c * (zd - X * pd), F) - f) / T for X, f in zip(scm_x, force)]


def fast_generalized_force(force, state, scm_x, limit: float) -> list:
    """Float closed form of :func:`control_outputs`' generalized force: for the applied forces
    f_k per side, [0, -2 sum f_k, 2 cos(pitch) sum X_k f_k] (as ``skyhook_tau_3dof``)."""
    a = [clip1(f, limit) for f in force]
    return [0.0, -2.0 * sum(a), 2.0 * math.cos(state[2]) * sum(X * f for X, f in zip(scm_x, a))]


@TemplateSystem.define("ControlSystem_", T_list=[float, AutoDiffXd])
def ControlSystem_(T):

    class Impl(LeafSystem_[T]):
        """Skyhook damper coils with lag and force limit at the SCMs (module docstring).

        Parameters
        ----------
        cfg : Config
            ``[control]`` (enabled, ``where`` resolving to ``scm``) and the SCM positions.
        """

        def _construct(self, cfg: Config, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.cfg, self.law, self.vehicle = cfg, ControlLaw(cfg), cfg.vehicle
            if self.law.site != "scm":
                raise ValueError(f"the control system acts at the SCMs, not {self.law.site!r}")
            n = len(cfg.vehicle.scm_x)
            self.DeclareContinuousState(n)
            self.DeclareVectorInputPort("vehicle_state", N_STATE[DOF])
            self._x = [float(X) for X in cfg.vehicle.scm_x]
            gen = self._fast_force if T is float else (lambda c: self._out(c)[0])
            self.DeclareVectorOutputPort("generalized_force", N_V[DOF],
                                         lambda c, out: out.SetFromVector(gen(c)))
            self.DeclareVectorOutputPort("actuator_forces", 2 * n,
                                         lambda c, out: out.SetFromVector(self._out(c)[1]))
            self.DeclareVectorOutputPort("actuator_power", 1,
                                         lambda c, out: out.SetFromVector([self._out(c)[2]]))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.cfg, converter=converter)

        def _force(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _out(self, context):
            state = self.get_input_port(0).Eval(context)
            return control_outputs(self._force(context), state, self.vehicle, self.law.limit)

        def _fast_force(self, context):
            return fast_generalized_force(self._force(context).tolist(),
                                          self.get_input_port(0).Eval(context).tolist(), self._x,
                                          self.law.limit)

        def DoCalcTimeDerivatives(self, context, derivatives):
            x, f = self.get_input_port(0).Eval(context), self._force(context)
            rate = (fast_rate(f.tolist(), x.tolist(), self._x, self.law) if T is float
                    else control_rates(f, x, self.vehicle, self.law)[0])
            derivatives.get_mutable_vector().SetFromVector(rate)

    return Impl


ControlSystem = ControlSystem_[None]


def bogie_velocities(state, kin) -> tuple[list, list]:
    """(z_dot_att,b, z_dot_b) per bogie (paper, down +) of one suspended plant state: the world
    vertical velocity of the body's attachment point (body point (X_b, 0), Drake z_dot - X_b
    cos(theta) theta_dot) and of the bogie centre (``kin``: the bound
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedKinematics` of the centres)."""
    nq = kin.nq
    c, zd, thd = math.cos(state[2]), state[nq + 1], state[nq + 2]
    return [z_paper(zd - xb * c * thd) for xb in kin.xb], kin.scm_motion(state)[3]


def bogie_rates(force, state, kin, law: ControlLaw) -> list:
    """f_b' = (clip(c_s z_dot_att,b - c_g z_dot_b, -F, F) - f_b) / T per bogie (module
    docstring of :class:`BogieControlSystem`)."""
    att, bog = bogie_velocities(state, kin)
    return [(clip1(law.sky * a - law.ground * b, law.limit) - f) / law.lag
            for a, b, f in zip(att, bog, force)]


def bogie_outputs(force, state, kin, limit: float):
    """(generalized force (n_v), applied forces (2 n_bogie, left then right, paper sign), power
    into the vehicle (W)) of actuator states ``force`` at one plant state: the pair u_b along
    the slider's axis is the generalized force -2 u_b on the slider (Drake axis up, both
    sides), its power the generalized force times the slider rate."""
    applied = [clip1(float(f), limit) for f in force]
    Q = np.zeros(kin.n_v)
    for i, u in zip(kin.iz, applied):
        Q[i] -= 2.0 * u
    return Q, np.array(applied + applied), float(Q @ np.asarray(state)[kin.nq:])


class BogieControlSystem(LeafSystem_[float]):
    """Skyhook/groundhook actuators between each bogie and the car body, with lag and force
    limit, in the suspended diagram (:mod:`maglev_drake.dynamics.suspended_builder`).

    Paper axes (z down), forces per side, both sides alike. Per bogie b the actuator force
    u_b (state, N, positive pushing the bogie down and the body up) acts along the slider's
    axis (the body's z, the spring's): on the bogie +u_b, on the body -u_b at its attachment
    point (X_b, 0), i.e. the generalized force -2 u_b on the slider coordinate s_b (Drake, up)
    and the power P = -2 sum_b u_b s_b_dot fed into the vehicle (< 0: the actuators absorb).
    The law (:mod:`maglev_drake.dynamics.control_law`, noise-free estimator) on the world
    vertical velocities of the attachment point and the bogie centre
    (:func:`bogie_velocities`), through the one lag T and the clip at F as :class:`ControlSystem`:

        u_b' = (clip(c_s z_dot_att,b - c_g z_dot_b, -F, F) - u_b) / T,   applied clip(u_b, -F, F).

    Equal gains c_s = c_g = c: the command is c d/dt(s_b cos(theta)) (Drake), with T -> 0 the
    generalized force -2 c s_b_dot cos(theta) + 2 c s_b sin(theta) theta_dot, the passive
    damper c_z = c (the plant's joint damping -2 c_z s_b_dot) to second order in theta.

    Input ``vehicle_state`` (the suspended plant's); outputs ``generalized_force``,
    ``actuator_forces`` (2 n_bogie) and ``actuator_power`` (W). Scalar type float only (the
    suspended run integrates in floats; the Floquet route differentiates its period map by
    finite differences).

    Parameters
    ----------
    cfg : Config
        ``[control]`` (``where`` resolving to ``bogie``) and ``[suspension]``.
    kin : SuspendedKinematics
        Of the bogie centres (``points = (xb, range(n_bogie))``), bound by the diagram's
        builder once the plant exists.
    """

    def __init__(self, cfg: Config, kin):
        super().__init__()
        self.law, self.kin = ControlLaw(cfg), kin
        if self.law.site != "bogie":
            raise ValueError(f"the bogie control system acts at the bogies, not {self.law.site!r}")
        nb = kin.sv.n_bogie
        self.DeclareContinuousState(nb)
        self.DeclareVectorInputPort("vehicle_state", kin.n_state)
        for name, size, k in (("generalized_force", kin.n_v, 0), ("actuator_forces", 2 * nb, 1),
                              ("actuator_power", 1, 2)):
            self.DeclareVectorOutputPort(
                name, size, lambda c, out, k=k: out.SetFromVector(np.atleast_1d(self._out(c)[k])))

    def _out(self, context):
        return bogie_outputs(context.get_continuous_state_vector().CopyToVector(),
                             self.get_input_port(0).Eval(context), self.kin, self.law.limit)

    def DoCalcTimeDerivatives(self, context, derivatives):
        f = context.get_continuous_state_vector().CopyToVector().tolist()
        x = self.get_input_port(0).Eval(context).tolist()
        derivatives.get_mutable_vector().SetFromVector(bogie_rates(f, x, self.kin, self.law))
