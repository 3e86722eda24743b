"""N independent 3-DOF vehicles on force tables, in one vectorised system (batched table model).

The sweep's table-model cases differ only in speed, z(0) and MMF. This system holds N planar car
bodies as its own continuous state, vehicle-major, ``x = [x_k, z_d,k, theta_d,k, x_dot_k,
z_dot_d,k, theta_dot_d,k]`` for k = 0 .. N-1 (Drake axes, z up: the order of
:func:`maglev_drake.dynamics.vehicle.planar_state_index` of a one-vehicle plant), and computes all
N x 2 x n SCM forces and all accelerations per derivative in one compiled call
(:mod:`maglev_drake.dynamics.table_kernel`): vehicle k reads the force table of its own speed,
``table_id[k]``, scaled by ``scale[k]`` = (MMF_k / MMF_table)^2 (F ∝ MMF^2 exactly).

Its dynamics are the ``dof=3`` MultibodyPlant's (x -> z -> pitch joint chain, gravity, the table
force applied as J^T F): the closed-form Lagrange equations of
:func:`maglev_drake.dynamics.planar_body.planar_accelerations`, equal to the plant's to 1e-12
(``tests/test_table_kernel.py``), and a batched run equals the single runs, which do use the
plant (``tests/test_batch.py``). Why not N bodies in one plant: a continuous MultibodyPlant of
10 three-joint chains alone (no force system yet) costs ~4 times this whole system's
derivative, forces included (8.3 against 2.2 us per vehicle, ``bench/bench_table_kernel.py``),
and the sweep would be bound by it.

Output ``vehicle_states`` (6N): the state. Float only, like the single
:class:`maglev_drake.dynamics.systems.table_force_system.TableForceSystem`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class BatchTableVehicleSystem(LeafSystem):
    """N planar vehicles under per-SCM table forces.

    Parameters
    ----------
    kernel : TableKernel
        The stacked force tables (one per speed) and the vehicle's SCM layout and inertia.
    table_id : int array (N,)
        Each vehicle's table in ``kernel``.
    scale : array (N,)
        Each vehicle's force factor, (MMF_k / MMF_table)^2.
    """

    def __init__(self, kernel, table_id, scale):
        super().__init__()
        self.kernel = kernel
        self.table_id = np.ascontiguousarray(table_id, dtype=np.int64)
        self.scale = np.ascontiguousarray(scale, dtype=float)
        n = len(self.scale)
        if self.table_id.shape != (n,) or n < 1:
            raise ValueError(f"table_id and scale must be 1-D of equal length >= 1, got "
                             f"{self.table_id.shape} and {self.scale.shape}")
        if self.table_id.min() < 0 or self.table_id.max() >= len(kernel.coef):
            raise ValueError(f"table_id must index the kernel's {len(kernel.coef)} tables")
        self.n_vehicles = n
        self._xdot, self._z = np.empty((n, 6)), np.empty((n, len(kernel.scm_x)))  # scratch
        self.DeclareContinuousState(BasicVector(np.zeros(6 * n)))
        self.DeclareVectorOutputPort(
            "vehicle_states", 6 * n,
            lambda c, out: out.SetFromVector(c.get_continuous_state_vector().CopyToVector()),
            {self.xc_ticket()})

    def set_states(self, context, states):
        """Set the (N, 6) Drake states ``[x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d]``."""
        context.SetContinuousState(np.asarray(states, float).reshape(-1))

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector().reshape(self.n_vehicles, 6)
        self.kernel.derivatives(x, self.table_id, self.scale, self._xdot, self._z)
        derivatives.get_mutable_vector().SetFromVector(self._xdot.reshape(-1))
