"""Landing wheels of N independent 3-DOF vehicles in one system (the batched coupled model's).

The contact law of :mod:`maglev_drake.dynamics.landing_wheels` for every vehicle, one compiled
loop per evaluation (:func:`batch_wheel_tau3`). Input ``plant_state``; output
``generalized_force`` (3N: every vehicle's wheel force at its velocity indices, summed with the
coils' by the builder's Adder). No state.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydrake.systems.framework import LeafSystem

from maglev_drake.config import Config
from maglev_drake.dynamics.landing_wheels import wheel_parameters, wheel_tau3


@njit(cache=True)
def batch_wheel_tau3(packed, plant_state, index, v_index, tau):
    """:func:`wheel_tau3` of every vehicle: its state at ``plant_state[index[v]]``, its force
    into ``tau[v_index[v]]``."""
    tau_v = np.empty(3)
    for v in range(index.shape[0]):
        wheel_tau3(packed, plant_state[index[v]], tau_v)
        for c in range(3):
            tau[v_index[v, c]] = tau_v[c]


class BatchLandingWheelSystem(LeafSystem):
    """Wheel forces of N vehicles; ``state_index`` (N, 6) as
    :class:`maglev_drake.dynamics.systems.batch_coil_current_system.BatchCoilCurrentSystem`'s."""

    def __init__(self, cfg: Config, state_index):
        super().__init__()
        self.state_index = np.asarray(state_index, int)
        self._v_index = self.state_index[:, 3:] - self.state_index.size // 2
        self._packed = wheel_parameters(cfg).packed()
        self._tau = np.empty(self.state_index.size // 2)
        self._state = self.DeclareVectorInputPort("plant_state", self.state_index.size)
        self.DeclareVectorOutputPort("generalized_force", self.state_index.size // 2, self._calc)

    def _calc(self, context, out):
        batch_wheel_tau3(self._packed, self._state.Eval(context), self.state_index,
                         self._v_index, self._tau)
        out.SetFromVector(self._tau)
