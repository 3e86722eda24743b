"""Mean-force levitation: every SCM is a nonlinear spring F_i(z_i) (no x dependence, no damping).

Input ``vehicle_state`` (the plant's state); the physics is
:func:`maglev_drake.dynamics.mean_levitation.mean_force_model`.
Outputs ``generalized_force`` (J^T F, to the plant's applied_generalized_force port) and
``scm_forces`` (8 values, paper sign, left 1..4 then right 1..4), computed once per context in
a shared cache entry. Scalar types float and AutoDiffXd, so a diagram holding it can be
linearised.

:class:`SuspendedMeanForceSystem`: the same springs on the suspended plant
(:mod:`maglev_drake.dynamics.suspended_plant`): SCM k at the height z_k its bogie gives it
(:class:`~maglev_drake.dynamics.suspended_plant.SuspendedKinematics`), carrying F_k(z_k) on
each side, Q = 2 sum_k F_k dz_k/dq. Float only (the kinematics are).
"""

from __future__ import annotations

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
import numpy as np
from pydrake.systems.framework import LeafSystem, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from maglev_drake.dynamics.mean_levitation import mean_force_model
from maglev_drake.dynamics.vehicle import N_STATE, N_V


@TemplateSystem.define("MeanForceSystem_", T_list=[float, AutoDiffXd])
def MeanForceSystem_(T):

    class Impl(LeafSystem_[T]):
        """Mean-force SCM springs acting on the car body.

        Parameters
        ----------
        vehicle : VehicleConfig
            SCM positions (``scm_x``, ``scm_y``).
        curves : MeanForceCurves
            One curve per SCM (the same on both sides).
        dof : 3 or 6
            The plant model (:func:`maglev_drake.dynamics.vehicle.add_vehicle`).
        """

        def _construct(self, vehicle, curves, dof=3, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if curves.n_scm != len(vehicle.scm_x):
                raise ValueError(f"curves have {curves.n_scm} SCMs, the vehicle "
                                 f"{len(vehicle.scm_x)}")
            self.vehicle, self.curves, self.dof = vehicle, curves, dof
            n = len(vehicle.scm_x)
            state = self.DeclareVectorInputPort("vehicle_state", N_STATE[dof])
            self._forces = self.DeclareCacheEntry(
                "scm_and_generalized_forces",
                ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_forces),
                {state.ticket()})
            self.DeclareVectorOutputPort(
                "generalized_force", N_V[dof],
                lambda c, out: out.SetFromVector(self._forces.Eval(c)[1]))
            self.DeclareVectorOutputPort(
                "scm_forces", 2 * n, lambda c, out: out.SetFromVector(self._forces.Eval(c)[0]))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.vehicle, other.curves, other.dof, converter=converter)

        def _calc_forces(self, context, value):
            x = self.get_input_port(0).Eval(context)
            value.set_value(mean_force_model(x, self.vehicle, self.curves, self.dof))

    return Impl


MeanForceSystem = MeanForceSystem_[None]


class SuspendedMeanForceSystem(LeafSystem):
    """Mean-force SCM springs acting on the bogies of the suspended plant (module docstring).

    Parameters
    ----------
    kinematics : SuspendedKinematics
        Bound to the plant (:meth:`SuspendedKinematics.bind`).
    curves : MeanForceCurves
        One curve per SCM (the same on both sides).
    """

    def __init__(self, kinematics, curves):
        LeafSystem.__init__(self)
        self.kin, self.curves = kinematics, curves
        state = self.DeclareVectorInputPort("vehicle_state", kinematics.n_state)
        self.DeclareVectorOutputPort(
            "generalized_force", kinematics.n_v,
            lambda c, out: out.SetFromVector(self._forces(c)[1]), {state.ticket()})
        self.DeclareVectorOutputPort(
            "scm_forces", 2 * curves.n_scm,
            lambda c, out: out.SetFromVector(np.tile(self._forces(c)[0], 2)), {state.ticket()})

    def _forces(self, context):
        x = self.get_input_port(0).Eval(context)
        f = self.curves.force(np.asarray(self.kin.scm_motion(x)[1]))
        return f, self.kin.generalized_force(x, f)
