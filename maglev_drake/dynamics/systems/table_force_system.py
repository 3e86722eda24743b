"""Force-table levitation acting on the car body (paper §4 (1), the decoupled model).

Input ``vehicle_state`` (the plant's state). Each SCM's force is read from its own steady-state
table at its own track position and height (:class:`maglev_drake.dynamics.table_levitation.TableLevitation`).
Outputs, computed once per context in a shared cache entry:

* ``generalized_force`` (nv): J^T F of both sides, to the plant's applied_generalized_force port;
* ``scm_forces`` (2n): left 1..n then right 1..n, N, paper sign (levitation < 0);
* ``range_margin`` (2n): each SCM's distance inside the table's z range, m; negative means the
  force is being extrapolated and the run must stop (the runner's monitor checks it).

Float only: the table model depends on x and has no equilibrium to linearise about. For dof=3
without guideway offsets the forces come from the compiled kernel
(:class:`maglev_drake.dynamics.table_kernel.TableKernel`, equal to the numpy reference to 1e-12);
otherwise from the reference.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

import numpy as np

from maglev_drake.dynamics.table_levitation import ForceTable, TableForces, TableLevitation, both_sides
from maglev_drake.dynamics.vehicle import N_STATE, N_V


class TableForceSystem(LeafSystem):
    """SCM forces interpolated from per-SCM force tables F_z,i(x, z).

    Parameters
    ----------
    vehicle : VehicleConfig
        SCM positions (``scm_x``, ``scm_y``).
    table : ForceTable
        One table per SCM (the same on both sides).
    dof : 3 or 6
        The plant model (:func:`maglev_drake.dynamics.vehicle.add_vehicle`).
    height_offset : callable, optional
        Guideway offset under each SCM (:class:`TableLevitation`).
    lateral : LateralSpring, optional
        The two walls' lateral force, dof=6 (:class:`TableLevitation`).
    """

    def __init__(self, vehicle, table: ForceTable, dof: int = 3, height_offset=None,
                 lateral=None):
        super().__init__()
        self.vehicle, self.table, self.dof = vehicle, table, dof
        self.levitation = TableLevitation(vehicle, table, dof, height_offset, lateral)
        self.kernel = None
        if dof == 3 and height_offset is None and table.inv_hz is not None:
            from maglev_drake.dynamics.table_kernel import TableKernel

            self.kernel = TableKernel(vehicle, [table])
            self._id, self._one = np.zeros(1, np.int64), np.ones(1)
        n = len(vehicle.scm_x)
        state = self.DeclareVectorInputPort("vehicle_state", N_STATE[dof])
        self._forces = self.DeclareCacheEntry(
            "table_forces",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc),
            {state.ticket()})
        self.DeclareVectorOutputPort(
            "generalized_force", N_V[dof],
            lambda c, out: out.SetFromVector(self._forces.Eval(c).tau))
        self.DeclareVectorOutputPort(
            "scm_forces", 2 * n,
            lambda c, out: out.SetFromVector(both_sides(self._forces.Eval(c).f)))
        self.DeclareVectorOutputPort(
            "range_margin", 2 * n,
            lambda c, out: out.SetFromVector(both_sides(table.margin(self._forces.Eval(c).z_scm))))

    def _calc(self, context, value):
        state = self.get_input_port(0).Eval(context)
        if self.kernel is None:
            value.set_value(self.levitation(state))
            return
        tau, f, z = self.kernel.forces(state[None, :3], self._id, self._one)
        value.set_value(TableForces(tau[0], f, z))
