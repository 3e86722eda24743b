"""Landing wheels on the bogies of the suspended vehicle, as a Drake system.

Wheel w at body abscissa X_w (``landing_wheels.x``) rides on the bogie whose centre X_b is
nearest, at arm a_w = X_w - X_b on the bogie frame, so its height is that bogie point's
(:class:`maglev_drake.dynamics.suspended_plant.SuspendedKinematics`, paper z down); the
contact law of :func:`maglev_drake.dynamics.landing_wheels.point_loads` acts on that point: a
vertical force (both sides) whose generalized force 2 sum_w N_w dz_w/dq loads the bogie, and
through the spring the body.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from maglev_drake.config import Config
from maglev_drake.dynamics.landing_wheels import point_loads, wheel_parameters
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics
from maglev_drake.dynamics.suspension import SuspendedVehicle


def wheel_bogies(cfg: Config) -> np.ndarray:
    """Bogie index of each landing wheel: the bogie whose centre is nearest its abscissa."""
    xb = SuspendedVehicle(cfg).xb
    x = np.asarray(cfg.landing_wheels.x, float)
    return np.abs(x[:, None] - xb[None, :]).argmin(axis=1)


class BogieWheelSystem(LeafSystem):
    """Landing wheels on the bogies (module docstring). Input ``vehicle_state`` (the suspended
    plant's state); outputs ``generalized_force`` (n_v) and ``wheel_loads`` (2 n_w upward
    forces, N: left 1..n_w then right, equal)."""

    def __init__(self, cfg: Config):
        super().__init__()
        self.params = p = wheel_parameters(cfg)
        self.kin = SuspendedKinematics(cfg, points=(p.x, wheel_bogies(cfg)))
        self._state = self.DeclareVectorInputPort("vehicle_state", self.kin.n_state)
        self.DeclareVectorOutputPort("generalized_force", self.kin.n_v, self._calc_force)
        self.DeclareVectorOutputPort("wheel_loads", 2 * len(p.x), lambda c, out: out.SetFromVector(
            np.tile(self.loads(self._state.Eval(c)), 2)))

    def deflections(self, state):
        """Wheel deflections d (m, > 0 pressed) and rates (n_w each) at a plant state."""
        _, z, _, zd = self.kin.scm_motion(state)
        return np.asarray(z) - self.params.touchdown_z, np.asarray(zd)

    def loads(self, state) -> np.ndarray:
        """Per-wheel upward loads (n_w,) of one side."""
        return point_loads(self.params, *self.deflections(state))

    def _calc_force(self, context, out):
        state = self._state.Eval(context)
        out.SetFromVector(self.kin.generalized_force(state, -self.loads(state)))
