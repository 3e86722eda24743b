"""The suspended vehicle's diagrams: car body on bogies with the coupled coils (landing wheels,
drive, coil line) or with the mean-force springs (:func:`build_suspended_mean_diagram`).

The plant and the SCM kinematics are those of :mod:`maglev_drake.dynamics.suspended_plant`
(planar, 3-DOF body x, z, pitch; per bogie a slider s_b along the body's z, Drake z up, and
with ``suspension.bogie_pitch`` a relative pitch psi_b). Around it, as
:func:`maglev_drake.dynamics.builders.build_coupled_diagram` wires the rigid body:

* the coupled coil currents (:class:`CoilCurrentSystem` with ``kinematics``: the SCM motions
  from the bogie frames), coil offsets and the line cut to the run's reach (``n_coils``,
  ``x_first``), its ``scm_currents`` input from a constant source or a quench;
* the landing wheels under the bogies
  (:class:`~maglev_drake.dynamics.systems.bogie_wheel_system.BogieWheelSystem`);
* a speed profile: the feed-forward m a(t) on x (m the whole vehicle's mass: the bogies ride
  on the body's x joint), :func:`builders.propulsion_source` padded to the plant's velocities.

Start (:meth:`SuspendedCoupledHandles.initialize`): the body at (z0, pitch0), every slider at
s_b = 0 and psi_b = 0, i.e. each spring at its static deflection d0_b = P_b / k (it carries its
share P_b of the body weight, :meth:`SuspendedVehicle.static_loads`) and every SCM where the
rigid body at that pose puts it, so that the rigid vehicle's periodic steady currents at the
pose are the steady currents of this one (v > 0; idle coils at rest). Assumption: at the rigid
trim this is the suspended trim up to the body's own statics (exact for the level body).
No bump stops: the springs' travel is not limited (``suspension.stroke`` is a design
constraint of :mod:`maglev_drake.studies.design`, not a contact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from maglev_drake.config import Config
from maglev_drake.dynamics.builders import (CoupledHandles, MeanForceHandles, _vehicle_with_force,
                                           propulsion_source)
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics, add_suspended_vehicle
from maglev_drake.dynamics.systems.bogie_wheel_system import BogieWheelSystem
from maglev_drake.dynamics.systems.mean_force_system import SuspendedMeanForceSystem


def _plant_adder(*kins: SuspendedKinematics):
    """``add_plant`` of ``_vehicle_with_force``: the suspended plant, ``kins`` bound to it."""
    def add_plant(builder, cfg_, dof_):
        plant, handles = add_suspended_vehicle(builder, cfg_)
        for k in kins:
            k.bind(handles)
        return plant, handles

    return add_plant


def padded_propulsion(cfg: Config, profile, duration: float, n_v: int):
    """:func:`builders.propulsion_source` (3-DOF: m a(t) on x) padded with zeros to ``n_v``
    velocities, as one subsystem with output port 0."""
    builder = DiagramBuilder()
    source = builder.AddSystem(propulsion_source(cfg, profile, 3, duration))
    gain = builder.AddSystem(MatrixGain(np.eye(n_v, 3)))
    builder.Connect(source.get_output_port(0), gain.get_input_port(0))
    builder.ExportOutput(gain.get_output_port(0), "generalized_force")
    return builder.Build()


@dataclass(frozen=True)
class SuspendedCoupledHandles(CoupledHandles):
    """:class:`CoupledHandles` of the suspended diagram: ``vehicle`` the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`, ``wheels`` the
    :class:`BogieWheelSystem` (or None), ``kinematics`` the SCMs'."""

    kinematics: object = None

    def initialize(self, diagram_context, z0, pitch0=0.0, start="steady"):
        """Body at (z0, pitch0) moving at ``v``, sliders at the springs' static deflection
        (module docstring), coil currents ``"steady"`` (the pose's periodic steady state;
        zero at v = 0) or ``"zero"``."""
        if start not in ("steady", "zero"):
            raise ValueError(f"start must be 'steady' or 'zero', got {start!r}")
        kin = self.kinematics
        state = kin.plant_state(self.vehicle, kin.sv.from_rigid(z0, pitch0), x=0.0, x_dot=self.v)
        self.plant.SetPositionsAndVelocities(
            self.plant.GetMyMutableContextFromRoot(diagram_context), state)
        coil_context = self.coils.GetMyMutableContextFromRoot(diagram_context)
        if start == "steady" and self.v > 0:
            self.coils.set_steady_currents(coil_context, z0, self.v, pitch0)
        else:
            coil_context.get_mutable_continuous_state_vector().SetZero()


def build_suspended_coupled_diagram(cfg: Config, v: float, mmf_kat: float, dof: int = 3,
                                    motional=None, damping: float = 0.0, n_coils=None, *,
                                    wheels: bool = False, coil_offsets=None,
                                    scm_current_source=None, profile=None, duration=None,
                                    x_first=None):
    """The coupled diagram of the suspended vehicle (module docstring); return ``(diagram,
    SuspendedCoupledHandles)``. Arguments as :func:`builders.build_coupled_diagram`'s (the
    wheels always as their own system, exporting ``wheel_loads``); 3-DOF body, no skyhook
    dampers (the suspension's dampers are the plant's joint damping). The Floquet route
    (:mod:`maglev_drake.studies.suspension_checks`) takes the defaults: no wheels, no drive."""
    if dof != 3 or damping:
        raise ValueError("the suspended coupled diagram is 3-DOF without skyhook dampers")
    from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem

    kin = SuspendedKinematics(cfg)
    coils = CoilCurrentSystem(cfg, mmf_kat, 3, motional, coil_offsets=coil_offsets,
                              n_coils=n_coils, x_first=x_first, kinematics=kin)
    source = (ConstantVectorSource(coils.model.scm_inputs) if scm_current_source is None
              else scm_current_source)
    source.set_name("scm_currents")
    extra, wheel_system, propulsion = [], None, None
    if wheels:
        wheel_system = BogieWheelSystem(cfg)
        extra.append((wheel_system, "landing_wheels", {"wheel_loads": "wheel_loads"}))
    if profile is not None:
        propulsion = padded_propulsion(cfg, profile, duration, kin.n_v)
        extra.append((propulsion, "propulsion", {}))
        v = profile.v[0]
    diagram, plant, vehicle = _vehicle_with_force(
        cfg, 3, coils, "coil_currents",
        ["scm_forces", "drag", "joule_power", "magnetic_energy", "scm_power"],
        diagram_name="coupled_suspended", extra=extra, inputs={"scm_currents": source},
        add_plant=_plant_adder(kin, *((wheel_system.kin,) if wheel_system else ())))
    return diagram, SuspendedCoupledHandles(
        dof=3, v=float(v), plant=plant, vehicle=vehicle, coils=coils, scm_source=source,
        wheels=wheel_system, propulsion=propulsion, kinematics=kin)


def build_suspended_mean_diagram(cfg: Config, curves):
    """The suspended plant with the mean-force springs on its bogies
    (:class:`~maglev_drake.dynamics.systems.mean_force_system.SuspendedMeanForceSystem`);
    return ``(diagram, MeanForceHandles)`` (``vehicle``: the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`, ``force.kin`` the bound
    kinematics). 3-DOF body."""
    kin = SuspendedKinematics(cfg)
    force = SuspendedMeanForceSystem(kin, curves)
    diagram, plant, vehicle = _vehicle_with_force(cfg, 3, force, "mean_force", ["scm_forces"],
                                                  diagram_name="mean_suspended",
                                                  add_plant=_plant_adder(kin))
    return diagram, MeanForceHandles(dof=3, plant=plant, vehicle=vehicle, force=force)
