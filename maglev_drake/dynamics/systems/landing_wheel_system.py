"""Landing wheels as a force element of the diagram: the unilateral compliant contact of
:mod:`maglev_drake.dynamics.landing_wheels` applied through the plant's generalized force.

Input ``vehicle_state`` (the plant's state); outputs ``generalized_force`` (J^T F of the wheels
of both sides, summed with the magnets' by the builder's Adder) and ``wheel_loads`` (2 n_w
upward wheel forces, N: left 1..n_w then right, equal). No state: the contact is a force law of
the body's pose and rate, evaluated at every derivative, so the integrator never stops at a
contact; dof=3 through the compiled :func:`landing_wheels.wheel_tau3`, dof=6 through the numpy
reference.
"""

from __future__ import annotations

import functools

import numpy as np
from pydrake.systems.framework import LeafSystem

from maglev_drake.config import Config
from maglev_drake.dynamics.landing_wheels import wheel_loads, wheel_parameters, wheel_tau3
from maglev_drake.dynamics.vehicle import N_STATE, N_V, paper_kinematics


class LandingWheelSystem(LeafSystem):
    """Wheel forces on the car body from its state (see the module docstring)."""

    def __init__(self, cfg: Config, dof: int = 3):
        super().__init__()
        self.dof = dof
        self.params = wheel_parameters(cfg)
        self._tau3 = functools.partial(wheel_tau3, self.params.packed())
        self._scratch = np.empty(3)
        self._state = self.DeclareVectorInputPort("vehicle_state", N_STATE[dof])
        self.DeclareVectorOutputPort("generalized_force", N_V[dof], self._calc_force)
        self.DeclareVectorOutputPort("wheel_loads", 2 * len(self.params.x), self._calc_loads)

    def loads(self, state) -> np.ndarray:
        """Per-wheel upward loads (n_w,) of one side for a plant state."""
        k = paper_kinematics(np.asarray(state, float), self.dof)
        return wheel_loads(self.params, k.z, k.pitch, k.z_dot, k.pitch_dot)

    def _calc_force(self, context, out):
        state = self._state.Eval(context)
        if self.dof == 3:
            self._tau3(state, self._scratch)
            out.SetFromVector(self._scratch)
            return
        from maglev_drake.dynamics.systems.coil_current_system import fast_generalized_force

        k = paper_kinematics(state, self.dof)
        out.SetFromVector(fast_generalized_force(-self.loads(state), self.params.x.tolist(),
                                                 float(k.pitch), self.dof, float(k.yaw)))

    def _calc_loads(self, context, out):
        out.SetFromVector(np.tile(self.loads(self._state.Eval(context)), 2))
