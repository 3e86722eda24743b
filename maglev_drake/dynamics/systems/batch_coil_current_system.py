"""Coupled coil currents of N independent 3-DOF vehicles in one system (batched coupled model).

Vehicle k (plant state gathered at its rows of ``state_index``, as
:func:`maglev_drake.dynamics.vehicle.planar_state_index`) runs over
its own coil line (the same line geometry, its own currents) at its own MMF and speed: the
equations of :mod:`maglev_drake.dynamics.systems.coil_current_system` for every vehicle, one
compiled loop over the vehicles per derivative
(:func:`maglev_drake.em.coupled_kernel.evaluate_batch`), so the per-derivative Python and
Drake overhead is shared by the batch. Where a vehicle's height leaves the coupling table its
evaluation falls back to the numpy reference :func:`coupled_model.evaluate`.

Input ``plant_state``; continuous state: N x n_coils coil currents (kA, vehicle-major, vehicle
k's coil j at ``k * n_coils + j``); output ``generalized_force`` (3N: every vehicle's J^T F of
both sides at its velocity indices). Constant SCM currents polarity x MMF_k (no current
programme, no coil offsets: the sweep's model). ``active`` (N bools, default all True): a
runner sets a vehicle inactive once its run has ended (touchdown, out of range); its coils
then stop changing and its body feels no magnetic force, which changes nothing for the other
vehicles (they do not interact) and keeps the stopped one from leaving the tables' range.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from maglev_drake.config import Config
from maglev_drake.em.coupled_model import (
    MARGIN, coupled_model, coupling_table, evaluate, kernel_args, steady_currents)
from maglev_drake.dynamics.vehicle import paper_kinematics


class BatchCoilCurrentSystem(LeafSystem):
    """Coil currents and SCM forces of N vehicles.

    Parameters
    ----------
    cfg : Config
    mmf_kats : array (N,)
        Each vehicle's MMF (kAt).
    state_index : int array (N, 6)
        Plant-state indices of each vehicle's ``[x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d]``.
    motional, n_coils : see :func:`coupled_model.coupled_model` (each vehicle on the first
        ``n_coils`` coils of its line: those its run can reach, ``coils_reached``)
    """

    def __init__(self, cfg: Config, mmf_kats, state_index, motional=None,
                 n_coils: int | None = None):
        super().__init__()
        mmf_kats = np.asarray(mmf_kats, float)
        self.cfg = cfg
        self.state_index = np.asarray(state_index, int)
        n_veh = len(mmf_kats)
        if self.state_index.shape != (n_veh, 6):
            raise ValueError(f"state_index must have shape ({n_veh}, 6), "
                             f"got {self.state_index.shape}")
        self.models = [coupled_model(cfg, m, motional, MARGIN, n_coils=n_coils) for m in mmf_kats]
        m0 = self.models[0]
        self.table = coupling_table(m0.par, m0.cut, m0.n_slots)
        self.kernel_args = kernel_args(m0, self.table)
        self.inputs = np.stack([m.scm_inputs for m in self.models])      # (N, 2n)
        self.n_coils = m0.line.n_coils
        self.active = np.ones(n_veh, bool)
        self._v_index = self.state_index[:, 3:] - self.state_index.size // 2
        state = self._state_port = self.DeclareVectorInputPort("plant_state",
                                                               self.state_index.size)
        self.DeclareContinuousState(n_veh * self.n_coils)
        self._eval = self.DeclareCacheEntry(
            "batch_coupled_evaluation",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc),
            {state.ticket(), self.xc_ticket()})
        self.DeclareVectorOutputPort(
            "generalized_force", 3 * n_veh,
            lambda c, out: out.SetFromVector(self._eval.Eval(c)[0]), {self._eval.ticket()})

    def poses(self, plant_state):
        """(N, 6) paper x, z, pitch, x_dot, z_dot, pitch_dot of every vehicle."""
        kin = paper_kinematics(np.asarray(plant_state)[self.state_index], 3)
        return np.column_stack([kin.x, kin.z, kin.pitch, kin.x_dot, kin.z_dot, kin.pitch_dot])

    def _calc(self, context, value):
        from maglev_drake.em.coupled_kernel import evaluate_batch

        ps = self._state_port.Eval(context)
        i_ka = context.get_continuous_state_vector().CopyToVector()
        n_veh, nc = len(self.state_index), self.n_coils
        rate = np.empty(n_veh * nc)
        f = np.empty((n_veh, self.models[0].n_scm, 5))
        tau = np.empty(3 * n_veh)
        ok = np.empty(n_veh, np.bool_)
        self.kernel_args.bind(evaluate_batch)(ps, self.state_index, self._v_index, i_ka,
                                              self.inputs, self.active, rate, f, tau, ok)
        if not ok.all():   # a height outside the coupling table: the numpy reference
            col = self.poses(ps)
            for v in np.flatnonzero(~ok):
                e = evaluate(self.models[v], self.table, i_ka[v * nc:(v + 1) * nc], *col[v])
                rate[v * nc:(v + 1) * nc] = e.rate
                mx = 2.0 * np.cos(col[v, 2]) * (e.fz @ self.models[v].scm_x)
                tau[self._v_index[v]] = (0.0, -2.0 * e.fz.sum(), mx)
        value.set_value((tau, rate))

    def DoCalcTimeDerivatives(self, context, derivatives):
        derivatives.get_mutable_vector().SetFromVector(self._eval.Eval(context)[1])

    def set_steady_currents(self, context, z0_m, v):
        """Every vehicle's periodic steady currents at (z0_m[k], pitch 0, x 0) and speed v[k]."""
        context.get_mutable_continuous_state_vector().SetFromVector(np.concatenate(
            [steady_currents(m, self.cfg, float(vk), float(z)) for m, z, vk
             in zip(self.models, np.broadcast_to(z0_m, len(self.models)),
                    np.broadcast_to(v, len(self.models)))]))
