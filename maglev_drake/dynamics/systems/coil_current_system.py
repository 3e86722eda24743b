"""Drake system of the coupled model: ground-coil currents as continuous Drake state.

The physics (circuit equations, SCM kinematics, signs, the coil window, the steady state) is
:mod:`maglev_drake.em.coupled_model`'s; this module holds the LeafSystem that carries it.

Ports: input ``vehicle_state`` (the plant's state) and ``scm_currents`` (2n: SCM currents of one
side in kAt with polarity, then their rates in kAt/s; a ``TrajectorySource`` with
``output_derivative_order=1`` gives this layout; unconnected it reads [polarity * MMF, 0]). The
vertical forces of both sides drive the plant through its ``applied_generalized_force`` port
(J^T F, :func:`fast_generalized_force`, Drake axes through ``dynamics.frames``); the drag F_x is
an output only (propulsion balances it, x is free). With the 6-DOF body the symmetric forces keep
roll and yaw at zero.

State: the currents (kA) of all coils of the line, or of the first ``n_coils``
(``coupled_model.coils_reached``). Coils outside every window decay as di/dt = -i/tau by one
vectorised scale of the state: no reset event when a coil leaves the window, the whole wake in
the energy balance.

Caching: with the compiled kernel and dof=3 the generalized force and the time derivative each
make their own kernel call (:func:`maglev_drake.em.coupled_kernel.evaluate_3dof`, a few us):
cheaper than a shared Python cache entry (bench/profile_coupled.py). One cache entry per context
holds the evaluation for everything else (SCM forces, drag, SCM power, the numpy reference,
dof=6, a height outside the coupling table). Float only: the coupled model cannot be linearised
about a moving x (DESIGN §5). Initial currents: zero, or the steady state
(:meth:`CoilCurrentSystem.set_steady_currents`).

Integration (bench/bench_coupled.py, 10 s at 14 m/s, 310 kAt): RK5 with fixed 5 ms steps and
no error control is within 4 um in z and 1 urad in pitch of a 0.5 ms reference at t = 10 s
with 14014 evaluations; RK5 with error control rejects about every other step and is slower for
the same accuracy. With the motional EMF the heave-pitch oscillation of the reference vehicle
grows slowly (e-folding time ~6 s); without it (``motional=False``) it is unstable within ~2 s.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from maglev_drake.config import Config
from maglev_drake.em.circuit import joule_power, magnetic_energy
from maglev_drake.em.coupled_model import (KA, MARGIN, Evaluation, coupled_model, coupling_table,
                                           evaluate, evaluate_compiled, evaluate_scms,
                                           kernel_args, steady_currents)
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.vehicle import N_STATE, N_V, paper_kinematics


def fast_generalized_force(fz, x_k, pitch, dof, yaw=0.0):
    """J^T F of per-SCM vertical forces ``fz`` (one side, both sides equal) at body X ``x_k``.

    The same as ``vehicle.generalized_force_from_scm`` for equal sides, in closed form (that
    function is general and ~100x slower): dof=3 gives [0, F_z,d, tau_y,d]; dof=6
    [tau_d, 0, 0, F_z,d], with the Drake angles from the paper's (roll = 0). Drake-free code,
    but in Drake's generalized coordinates, so it lives in the dynamics layer, not in
    :mod:`maglev_drake.em.coupled_model`.
    """
    fz = np.asarray(fz).tolist()
    f = 2.0 * sum(fz)
    mx = 2.0 * math.cos(pitch) * sum(x * fk for x, fk in zip(x_k, fz))   # both sides
    if dof == 3:
        return np.array([0.0, -f, mx])
    yaw_d = pitch_paper(yaw)
    return np.array([-math.sin(yaw_d) * mx, math.cos(yaw_d) * mx, 0.0, 0.0, 0.0, -f])


class CoilCurrentSystem(LeafSystem):
    """Ground-coil currents of one side driven by the car body's motion; forces on the body.

    Inputs ``vehicle_state`` (the plant's state) and ``scm_currents`` (2n: SCM currents of one
    side in kAt with polarity, then their rates in kAt/s; see the module docstring; left
    unconnected it reads [polarity * MMF, 0]). Continuous
    state: every coil current (kA). Outputs ``generalized_force`` (to the plant),
    ``scm_forces`` (8 fz, paper sign, left 1..4 then right 1..4, equal), ``drag`` (total F_x of
    both sides, N), ``joule_power`` (both sides, W), ``magnetic_energy`` (1/2 L sum i^2, both
    sides, J), ``scm_power`` (P_scm of both sides, W).

    Parameters
    ----------
    cfg : Config
    mmf_kat : SCM MMF (kA-turns): the default input and the steady start
    dof : 3 or 6, the plant model
    motional, margin, x_first, coil_offsets, n_coils : see
        :func:`~maglev_drake.em.coupled_model.coupled_model`
    fast : evaluate with the compiled kernel :func:`maglev_drake.em.coupled_kernel.evaluate_fast`
        (the numpy :func:`~maglev_drake.em.coupled_model.evaluate` where a height leaves the
        coupling table, or with ``fast=False``)
    wheels : :class:`maglev_drake.dynamics.landing_wheels.WheelParameters`, optional: the
        landing wheels' force added to ``generalized_force`` (the fused fast path of the whole
        run: one Python callback per derivative instead of a second system and an Adder, which
        cost ~0.6x the plain run's integration, bench/bench_whole_run.py;
        :class:`maglev_drake.dynamics.systems.landing_wheel_system.LandingWheelSystem` is the
        same force as its own element, tested equal)
    kinematics : for a plant other than the car body of :mod:`maglev_drake.dynamics.vehicle`
        (SCMs on bogies): an object with ``n_state``, ``n_v``, ``scm_motion(state)`` (four
        lists: paper x, z, x_dot, z_dot of each SCM) and ``generalized_force(state, fz)``
        (J^T F of both sides); evaluated by the numpy
        :func:`~maglev_drake.em.coupled_model.evaluate_scms`, dof=3 only
    """

    def __init__(self, cfg: Config, mmf_kat: float, dof: int = 3, motional=None,
                 margin: float = MARGIN, x_first=None, coil_offsets=None, fast: bool = True,
                 n_coils: int | None = None, wheels=None, kinematics=None):
        super().__init__()
        if wheels is not None and kinematics is not None:
            raise ValueError("landing wheels act on the car body's plant, not on bogies")
        self.cfg, self.dof, self.wheels, self.kinematics = cfg, dof, wheels, kinematics
        self._wtau = np.empty(3)
        self.model = coupled_model(cfg, mmf_kat, motional, margin, x_first, coil_offsets,
                                   n_coils)
        self.table = coupling_table(self.model.par, self.model.cut, self.model.n_slots)
        self.kernel_args = kernel_args(self.model, self.table)
        self.fast = fast
        self._scm_x = [float(x) for x in self.model.scm_x]
        n = self.model.n_scm
        # scratch of the compiled 3-DOF path, overwritten by every call (never cached)
        self._f, self._tau = np.empty((n, 5)), np.empty(3)
        self._rate = np.empty(self.model.line.n_coils)
        n_state, n_v = ((N_STATE[dof], N_V[dof]) if kinematics is None
                        else (kinematics.n_state, kinematics.n_v))
        state = self._state_port = self.DeclareVectorInputPort("vehicle_state", n_state)
        scm = self._scm_port = self.DeclareVectorInputPort("scm_currents", 2 * n)
        self.DeclareContinuousState(self.model.line.n_coils)
        inputs = {state.ticket(), scm.ticket(), self.xc_ticket()}
        self._eval = self.DeclareCacheEntry(
            "coupled_evaluation",
            ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc), inputs)
        deps = {self._eval.ticket()}
        self.DeclareVectorOutputPort("generalized_force", n_v, self._calc_generalized_force,
                                     inputs)
        self.DeclareVectorOutputPort(
            "scm_forces", 2 * n, lambda c, out: out.SetFromVector(
                np.tile(self._eval.Eval(c)[1].fz, 2)), deps)
        self.DeclareVectorOutputPort(
            "drag", 1, lambda c, out: out.SetAtIndex(0, 2.0 * np.sum(self._eval.Eval(c)[1].fx)),
            deps)
        self.DeclareVectorOutputPort(
            "scm_power", 1, lambda c, out: out.SetAtIndex(0, 2.0 * self._eval.Eval(c)[1].scm_power),
            deps)
        par = self.model.par
        for name, law, const in (("joule_power", joule_power, par.R),
                                 ("magnetic_energy", magnetic_energy, par.L)):
            self.DeclareVectorOutputPort(  # both sides: twice one side's
                name, 1, lambda c, out, f=law, k=const: out.SetAtIndex(
                    0, 2.0 * float(f(KA * _currents(c), k))), {self.xc_ticket()})

    @property
    def fast(self) -> bool:
        """Evaluate through the compiled kernel (True) or the numpy reference (False)."""
        return self._fast

    @fast.setter
    def fast(self, fast: bool):
        self._fast = bool(fast) and self.kinematics is None
        self._compiled3 = self._fast and self.dof == 3
        if self._compiled3:   # numba is imported only by a system that uses it
            from maglev_drake.em.coupled_kernel import evaluate_3dof

            self._kernel3 = self.kernel_args.bind(evaluate_3dof)
            if self.wheels is not None:
                from maglev_drake.dynamics.landing_wheels import wheel_tau3

                self._wheel3 = functools.partial(wheel_tau3, self.wheels.packed())

    def body_motion(self, state):
        """(x, z, pitch, x_dot, z_dot, pitch_dot, yaw), paper convention, of a plant state."""
        if self.dof == 3:
            x, zd, pd, xd, zdd, pdd = state.tolist()
            return x, z_paper(zd), pitch_paper(pd), xd, z_paper(zdd), pitch_paper(pdd), 0.0
        k = paper_kinematics(state, self.dof)
        return (float(k.x), float(k.z), float(k.pitch), float(k.x_dot), float(k.z_dot),
                float(k.pitch_dot), float(k.yaw))

    def evaluate(self, state, i_ka, scm_inputs=None, fast=None) -> Evaluation:
        """:func:`~maglev_drake.em.coupled_model.evaluate` (or with ``fast``, default this
        system's choice, the compiled kernel) for a plant state, coil currents (kA) and
        ``scm_currents`` input."""
        if self.kinematics is not None:
            return evaluate_scms(self.model, self.table, i_ka,
                                 *self.kinematics.scm_motion(state), scm_inputs)
        fast = self.fast if fast is None else fast
        motion = self.body_motion(state)[:6]
        if fast:
            return evaluate_compiled(self.model, self.table, self.kernel_args, i_ka, *motion,
                                     scm_inputs)
        return evaluate(self.model, self.table, i_ka, *motion, scm_inputs)

    def _compiled_3dof(self, context, rate) -> bool:
        """The compiled 3-DOF path: generalized force into ``self._tau``, SCM forces into
        ``self._f``, di/dt into ``rate``; False (outputs meaningless) where a height leaves the
        coupling table. The generalized force and the derivative each call it instead of
        sharing a cache entry: a second kernel call costs less than the cache's Python
        round trips (bench/profile_coupled.py)."""
        u = (self._scm_port.Eval(context) if self._scm_port.HasValue(context)
             else self.model.scm_inputs)
        return self._kernel3(self._state_port.Eval(context),
                             context.get_continuous_state_vector().value(), u, rate, self._f,
                             self._tau)

    def _calc_generalized_force(self, context, out):
        if self._compiled3 and self._compiled_3dof(context, self._rate):
            if self.wheels is not None:
                self._wheel3(self._state_port.Eval(context), self._wtau)
                out.SetFromVector(self._tau + self._wtau)
            else:
                out.SetFromVector(self._tau)
        else:
            out.SetFromVector(self._eval.Eval(context)[0])

    def _calc(self, context, value):
        """The cached evaluation: outputs other than the generalized force, the reference path
        and dof=6."""
        state = self._state_port.Eval(context)
        i_ka = context.get_continuous_state_vector().CopyToVector()
        scm = self._scm_port.Eval(context) if self._scm_port.HasValue(context) else None
        if self.kinematics is not None:
            e = self.evaluate(state, i_ka, scm)
            value.set_value((self.kinematics.generalized_force(state, e.fz), e))
            return
        *motion, yaw = self.body_motion(state)
        if self.fast:   # the numpy reference where the kernel leaves its coupling table
            e = evaluate_compiled(self.model, self.table, self.kernel_args, i_ka, *motion, scm)
        else:
            e = evaluate(self.model, self.table, i_ka, *motion, scm)
        tau = fast_generalized_force(e.fz, self._scm_x, motion[2], self.dof, yaw)
        if self.wheels is not None:
            from maglev_drake.dynamics.landing_wheels import wheel_loads

            loads = wheel_loads(self.wheels, motion[1], motion[2], motion[4], motion[5])
            tau = tau + fast_generalized_force(-loads, self.wheels.x.tolist(), motion[2],
                                               self.dof, yaw)
        value.set_value((tau, e))

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._compiled3 and self._compiled_3dof(context, self._rate):
            derivatives.get_mutable_vector().SetFromVector(self._rate)
        else:
            derivatives.get_mutable_vector().SetFromVector(self._eval.Eval(context)[1].rate)

    def set_steady_currents(self, context, z0, v, pitch0=0.0, x0=0.0, scm_current_kat=None):
        """Set this system's currents in ``context`` to the periodic steady state at a pose
        (coil offsets included; SCM currents ``scm_current_kat``, default the model's)."""
        context.get_mutable_continuous_state_vector().SetFromVector(
            steady_currents(self.model, self.cfg, v, z0, pitch0, x0, scm_current_kat))


def _currents(context):
    """The coil currents in ``context`` (kA)."""
    return context.get_continuous_state_vector().CopyToVector()
