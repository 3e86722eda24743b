"""Force-table levitation of N independent 3-DOF vehicles in one plant (batched table model).

Input ``plant_state``: the state of a plant built by
:func:`maglev_drake.dynamics.vehicle.add_planar_vehicles`. Vehicle k's state is gathered at its rows of
``state_index`` (:func:`maglev_drake.dynamics.vehicle.planar_state_index`) and all N x n SCM forces come
from one vectorised call of :class:`maglev_drake.dynamics.table_levitation.TableLevitation` on the batch
(every vehicle on the same speed's table). Vehicle k runs at its own MMF through the exact
scaling F ∝ MMF^2: its generalized force is ``scale[k]`` times that of the table, J^T F being
linear in the SCM forces. Outputs, computed once per context in a shared cache entry:

* ``generalized_force`` (3N): every vehicle's J^T F (both sides) at its velocity indices, to the
  plant's applied_generalized_force port;
* ``range_margin`` (N x 2n, vehicle-major): each SCM's distance inside the table's z range, m
  (negative: extrapolated, the runner must stop).

Float only, like :class:`maglev_drake.dynamics.systems.table_force_system.TableForceSystem`.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from maglev_drake.dynamics.table_levitation import ForceTable, TableLevitation, both_sides


class BatchTableForceSystem(LeafSystem):
    """SCM forces of N vehicles interpolated from one set of per-SCM force tables.

    Parameters
    ----------
    vehicle : VehicleConfig
        SCM positions, the same for every vehicle.
    table : ForceTable
        One table per SCM (both sides), at the reference MMF.
    scale : array (N,)
        Force factor of each vehicle, (MMF_k / MMF_table)^2.
    state_index : int array (N, 6)
        Plant-state indices of each vehicle's ``[x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d]``.
    """

    def __init__(self, vehicle, table: ForceTable, scale, state_index):
        super().__init__()
        self.scale = np.asarray(scale, float)
        self.state_index = np.asarray(state_index, int)
        n_veh = len(self.scale)
        if self.state_index.shape != (n_veh, 6):
            raise ValueError(f"state_index must have shape ({n_veh}, 6), "
                             f"got {self.state_index.shape}")
        self.table = table
        self.levitation = TableLevitation(vehicle, table, 3)
        self._v_index = self.state_index[:, 3:] - self.state_index.size // 2  # into v
        n_scm = 2 * len(vehicle.scm_x)
        state = self.DeclareVectorInputPort("plant_state", self.state_index.size)
        self._forces = self.DeclareCacheEntry(
            "table_forces",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc),
            {state.ticket()})
        self.DeclareVectorOutputPort("generalized_force", 3 * n_veh, self._calc_tau)
        self.DeclareVectorOutputPort(
            "range_margin", n_veh * n_scm,
            lambda c, out: out.SetFromVector(
                both_sides(table.margin(self._forces.Eval(c).z_scm)).ravel()))

    def vehicle_states(self, plant_state):
        """(..., N, 6) per-vehicle states from plant state(s) (..., 6N)."""
        return np.asarray(plant_state)[..., self.state_index]

    def _calc(self, context, value):
        value.set_value(self.levitation(self.vehicle_states(self.get_input_port(0).Eval(context))))

    def _calc_tau(self, context, out):
        tau = np.empty(self.state_index.size // 2)
        tau[self._v_index] = self.scale[:, None] * self._forces.Eval(context).tau
        out.SetFromVector(tau)
