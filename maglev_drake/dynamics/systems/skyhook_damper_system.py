"""Idealised "skyhook" dampers: a vertical force -c z_dot_k at every SCM position, both sides.

Paper axes (z down, pitch nose-up positive). SCM k of side s sits at body point
(X_k, -+Y, 0), at height z_k = z - X_k sin(pitch) + Y_s cos(pitch) sin(roll), so its absolute
vertical velocity is

    z_dot_k = z_dot - X_k cos(pitch) pitch_dot
              + Y_s (cos(pitch) cos(roll) roll_dot - sin(pitch) sin(roll) pitch_dot),

and its damper pushes on the body with the world-vertical force f_k = -c z_dot_k (paper sign:
a body moving down, z_dot_k > 0, is pushed up). "Skyhook": the reference is the inertial frame,
not the track or the bogie, so this is what an active damping coil or a controller acting on
the SCM's absolute velocity would have to supply; a passive damper between body and ground
cannot realise it. It removes the power P = sum_k f_k z_dot_k = -c sum_k z_dot_k^2 <= 0 from
the body; the output ``damper_power`` is the absorbed power c sum_k z_dot_k^2 >= 0, both sides.

Input ``vehicle_state`` (the plant's state); outputs ``generalized_force`` (J^T F via
:func:`maglev_drake.dynamics.vehicle.generalized_force_from_scm`, to be summed with the
levitation force into the plant's applied_generalized_force port), ``scm_forces`` (2n, left
1..n then right 1..n, paper sign) and ``damper_power`` (W). Scalar types float and AutoDiffXd
(the numpy of :func:`skyhook_forces` is array-generic), so a diagram holding it can be
linearised.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from maglev_drake.config import VehicleConfig
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.vehicle import (N_STATE, N_V, generalized_force_from_scm,
                                           paper_kinematics)


def scm_vertical_velocities(kin, scm_x, scm_y):
    """Absolute vertical velocities (paper, down +) of the SCM centres, shape (..., 2n):
    left 1..n then right 1..n (left SCMs at Y = -scm_y)."""
    z, p, r = (np.asarray(a)[..., None] for a in (kin.z_dot, kin.pitch, kin.roll))
    pd, rd = np.asarray(kin.pitch_dot)[..., None], np.asarray(kin.roll_dot)[..., None]
    cp, sp = np.cos(p), np.sin(p)
    common = z - np.asarray(scm_x) * cp * pd
    lateral = cp * np.cos(r) * rd - sp * np.sin(r) * pd
    return np.concatenate([common - scm_y * lateral, common + scm_y * lateral], axis=-1)


def skyhook_forces(state, vehicle: VehicleConfig, damping, dof: int):
    """Skyhook forces of a plant state (batch axes first; float or AutoDiff).

    Returns
    -------
    f : (..., 2n) world-vertical SCM forces, paper sign (N)
    tau : (..., nv) their generalized force (Drake axes)
    power : (...,) absorbed power c sum z_dot_k^2 (W), both sides
    """
    kin = paper_kinematics(state, dof)
    zd = scm_vertical_velocities(kin, vehicle.scm_x, vehicle.scm_y)
    f = -damping * zd
    tau = generalized_force_from_scm(f, kin, vehicle.scm_x, dof, vehicle.scm_y)
    return f, tau, -(f * zd).sum(axis=-1)


def skyhook_tau_3dof(state, damping: float, sums) -> list:
    """:func:`skyhook_forces`' generalized force for dof=3 (roll = 0, both sides equal) in
    closed form, float only: with z_dot_k = z_dot - X_k cos(pitch) pitch_dot and
    f_k = -c z_dot_k per side, [0, -2 sum f_k, 2 cos(pitch) sum X_k f_k] (Drake axes:
    z_d = -z, theta_d = -pitch); ``sums`` = (n, sum X_k, sum X_k^2). Equal to the general path
    to round-off (tested)."""
    _, _, theta, _, zd_d, thd_d = state.tolist()
    n, sx, sxx = sums
    c, cp = damping, math.cos(theta)
    zd, pd = z_paper(zd_d), pitch_paper(thd_d)       # paper z_dot, pitch_dot
    f_sum = -c * (n * zd - cp * pd * sx)             # sum_k f_k, one side
    m_sum = -c * (sx * zd - cp * pd * sxx)           # sum_k X_k f_k
    return [0.0, -2.0 * f_sum, 2.0 * cp * m_sum]


@TemplateSystem.define("SkyhookDamperSystem_", T_list=[float, AutoDiffXd])
def SkyhookDamperSystem_(T):

    class Impl(LeafSystem_[T]):
        """Skyhook dampers -c z_dot_k at the SCM positions, both sides.

        Parameters
        ----------
        vehicle : VehicleConfig
            SCM positions (``scm_x``, ``scm_y``).
        damping : float
            c per SCM position and side (N s/m), >= 0.
        dof : 3 or 6
            The plant model (:func:`maglev_drake.dynamics.vehicle.add_vehicle`).
        """

        def _construct(self, vehicle, damping, dof=3, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not (np.isfinite(damping) and damping >= 0):
                raise ValueError(f"damping must be a finite c >= 0 N s/m, got {damping!r}")
            self.vehicle, self.damping, self.dof = vehicle, float(damping), dof
            n = len(vehicle.scm_x)
            state = self.DeclareVectorInputPort("vehicle_state", N_STATE[dof])
            self._eval = self.DeclareCacheEntry(
                "skyhook_forces",
                ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc),
                {state.ticket()})
            deps = {self._eval.ticket()}
            if T is float and dof == 3:  # evaluated at every step: closed form, no cache
                X = np.asarray(vehicle.scm_x, float)
                self._sums = (float(n), float(X.sum()), float((X * X).sum()))
                self.DeclareVectorOutputPort("generalized_force", N_V[dof],
                                             self._calc_generalized_force_3dof,
                                             {state.ticket()})
            else:
                self.DeclareVectorOutputPort(
                    "generalized_force", N_V[dof],
                    lambda c, out: out.SetFromVector(self._eval.Eval(c)[1]), deps)
            self.DeclareVectorOutputPort(
                "scm_forces", 2 * n,
                lambda c, out: out.SetFromVector(self._eval.Eval(c)[0]), deps)
            self.DeclareVectorOutputPort(
                "damper_power", 1,
                lambda c, out: out.SetFromVector([self._eval.Eval(c)[2]]), deps)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.vehicle, other.damping, other.dof, converter=converter)

        def _calc_generalized_force_3dof(self, context, out):
            out.SetFromVector(skyhook_tau_3dof(self.get_input_port(0).Eval(context),
                                               self.damping, self._sums))

        def _calc(self, context, value):
            x = self.get_input_port(0).Eval(context)
            value.set_value(skyhook_forces(x, self.vehicle, self.damping, self.dof))

    return Impl


SkyhookDamperSystem = SkyhookDamperSystem_[None]
