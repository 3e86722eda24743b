"""The LQG controller in the loop, gain-scheduled by the measured speed (issue 26): the law of
:mod:`maglev_drake.dynamics.gain_schedule` through the actuators of
:mod:`maglev_drake.dynamics.systems.control_system` (the same lag, limit and clip).

Paper axes (z DOWN, pitch nose up); forces per side, positive down, both sides alike. From the
input ``vehicle_state`` (Drake axes; converted with :mod:`maglev_drake.dynamics.frames`) the
system takes the measured speed v = x_dot and the route's coordinates q, q_dot:

* rigid body, actuators at the SCMs (``control.where`` resolving to ``scm``): q = (z, gamma) of
  the body origin, n_act = the SCMs (per side);
* suspended body, actuators between each bogie and the body (``bogie``): q = (z, theta, z_1,
  z_2, ...) of :class:`~maglev_drake.dynamics.suspension.SuspendedVehicle` (bogie centres'
  heights from :class:`~maglev_drake.dynamics.suspended_plant.SuspendedKinematics`; free bogie
  pitch is refused by the design, unobservable), n_act = the bogies.

The estimator: the Kalman filters of :mod:`maglev_drake.dynamics.control_law` are exact when
noise-free and started on the true state (their error dynamics are autonomous), so with ideal
sensors the input is the true state; with ``control.sensors = "simulated"`` the builder wires
the estimated ``vehicle_state`` in its place
(:func:`~maglev_drake.dynamics.builders.controller_state`). Command and actuator (state: the n_act forces u, N):

    r = -P(v) (q - q0(v)) - D(v) q_dot,   u' = (clip(r, -F, F) - u) / T,   applied clip(u, -F, F),

T = 1 / w_a + tau (:attr:`ControlLaw.lag`, the lag lumping of the Drake systems) and F =
``control.force_limit``. The applied forces act as :class:`ControlSystem`'s (SCMs: J^T F,
:func:`control_outputs`) or :class:`BogieControlSystem`'s (bogies: equal and opposite on bogie
and body, :func:`bogie_outputs`), which also give the power into the vehicle. Zero gains give
the open loop (u decays to 0 from u = 0: it stays there).

Outputs ``generalized_force``, ``actuator_forces`` (2 n_act, left then right, paper sign) and
``actuator_power`` (W), as the skyhook systems, so the run loop's record is theirs. Scalar
type float (the Floquet route differentiates the period map by finite differences).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.systems.control_system import (bogie_outputs, clip,
                                                          control_outputs,
                                                          fast_generalized_force)
from maglev_drake.dynamics.vehicle import N_STATE, N_V

DOF = 3


class LqgSystem(LeafSystem_[float]):
    """The gain-scheduled LQG actuators (module docstring).

    Parameters
    ----------
    cfg : Config
        ``[control]`` (``kind = "lqg"``) and the vehicle.
    schedule : GainSchedule
        The designs (:func:`maglev_drake.studies.stability.lqg_schedule`).
    kin : SuspendedKinematics, optional
        Of the bogie centres (``points = (xb, range(n_bogie))``), bound by the builder once the
        plant exists: the suspended vehicle (``bogie`` actuators); None: the rigid body.
    """

    def __init__(self, cfg: Config, schedule, kin=None):
        super().__init__()
        self.law, self.schedule, self.kin = ControlLaw(cfg), schedule, kin
        self.vehicle = cfg.vehicle
        if self.law.site != ("scm" if kin is None else "bogie"):
            raise ValueError(f"actuators at {self.law.site!r} need "
                             f"{'the bogie kinematics' if kin is None else 'the rigid body'}")
        n_act = len(cfg.vehicle.scm_x) if kin is None else kin.sv.n_bogie
        if schedule.P.shape[1] != n_act:
            raise ValueError(f"the schedule has {schedule.P.shape[1]} actuators, not {n_act}")
        self._x = [float(X) for X in cfg.vehicle.scm_x]
        self.DeclareContinuousState(n_act)
        self.DeclareVectorInputPort("vehicle_state", N_STATE[DOF] if kin is None else kin.n_state)
        n_v = N_V[DOF] if kin is None else kin.n_v
        for name, size, k in (("generalized_force", n_v, 0), ("actuator_forces", 2 * n_act, 1),
                              ("actuator_power", 1, 2)):
            self.DeclareVectorOutputPort(
                name, size, lambda c, out, k=k: out.SetFromVector(np.atleast_1d(self._out(c, k))))

    def coordinates(self, state):
        """(v, q, q_dot) of one plant state (module docstring; paper axes)."""
        s = np.asarray(state, float)
        if self.kin is None:
            return s[3], [z_paper(s[1]), pitch_paper(s[2])], [z_paper(s[4]), pitch_paper(s[5])]
        kin, sv = self.kin, self.kin.sv
        nq = kin.nq
        q, qd = np.zeros(sv.n), np.zeros(sv.n)
        q[:2], qd[:2] = (z_paper(s[1]), pitch_paper(s[2])), (z_paper(s[nq + 1]),
                                                               pitch_paper(s[nq + 2]))
        _, z_b, _, zd_b = kin.scm_motion(s)
        q[sv.iz], qd[sv.iz] = z_b, zd_b
        return s[nq], q, qd

    def command(self, state) -> np.ndarray:
        """r = -P(v) (q - q0(v)) - D(v) q_dot (N, per actuator and side) at one plant state."""
        return self.schedule.command(*self.coordinates(state))

    def _out(self, context, k: int):
        force = context.get_continuous_state_vector().CopyToVector()
        state = self.get_input_port(0).Eval(context)
        limit = self.law.limit
        if self.kin is not None:
            return bogie_outputs(force, state, self.kin, limit)[k]
        if k == 0:
            return fast_generalized_force(force.tolist(), state.tolist(), self._x, limit)
        return control_outputs(force, state, self.vehicle, limit)[k]

    def DoCalcTimeDerivatives(self, context, derivatives):
        force = context.get_continuous_state_vector().CopyToVector()
        r = self.command(self.get_input_port(0).Eval(context))
        derivatives.get_mutable_vector().SetFromVector((clip(r, self.law.limit) - force)
                                                       / self.law.lag)
