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
  on the body's x joint), :func:`builders.propulsion_source` padded to the plant's velocities;
* with ``[control]`` the actuators between each bogie and the body
  (:class:`~maglev_drake.dynamics.systems.control_system.BogieControlSystem`: skyhook on the
  body, groundhook on the bogie, lag and force limit; ``kind = "lqg"`` the gain-scheduled
  :class:`~maglev_drake.dynamics.systems.lqg_system.LqgSystem`), their generalized force on
  the sliders.

Start (:meth:`SuspendedCoupledHandles.initialize`): the body at (z0, pitch0), every slider at
s_b = 0 and psi_b = 0, i.e. each spring at its static deflection d0_b = P_b / k (it carries its
share P_b of the body weight, :meth:`SuspendedVehicle.static_loads`) and every SCM where the
rigid body at that pose puts it, so that the rigid vehicle's periodic steady currents at the
pose are the steady currents of this one (v > 0; idle coils at rest). Assumption: at the rigid
trim this is the suspended trim up to the body's own statics (exact for the level body).
No bump stops: the springs' travel is not limited (``suspension.stroke`` is a design
constraint of :mod:`maglev_drake.studies.design`, not a contact).

6 DOF with both walls (:func:`build_suspended_two_wall_diagram`): the plant of
:mod:`maglev_drake.dynamics.suspended_plant_6dof`, the two-wall coil system
(:class:`TwoSideCoilCurrentSystem` with the bogies' ``kinematics``: the SCMs at their bogie
poses, J^T F on the bogie frames), coil offsets (vertical, lateral) and the cut line, and the guide
wheels (``guide_wheels.enabled``) as the rigid two-wall model has them: a
:class:`~maglev_drake.dynamics.systems.guide_wheel_system.GuideWheelSystem` on the car body's 12
states, its generalized force padded with zeros for the bogies' joints (exact: the wheels load
the body only). As the rigid two-wall model: no landing wheels, no drive, no quench. Start: the
body at (z0, pitch0) with the lateral offsets (y0, roll0, yaw0), sliders at s_b = 0, the
centred rigid vehicle's steady mesh currents at (z0, pitch0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from maglev_drake.config import Config
from maglev_drake.dynamics.builders import (CoupledHandles, MeanForceHandles, _vehicle_with_force,
                                           controller, propulsion_source)
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics, add_suspended_vehicle
from maglev_drake.dynamics.suspended_plant_6dof import (SuspendedKinematics6,
                                                        add_suspended_vehicle_6dof)
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.dynamics.systems.bogie_wheel_system import BogieWheelSystem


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
                                    x_first=None, schedule=None):
    """The coupled diagram of the suspended vehicle (module docstring); return ``(diagram,
    SuspendedCoupledHandles)``. Arguments as :func:`builders.build_coupled_diagram`'s (the
    wheels always as their own system, exporting ``wheel_loads``); 3-DOF body, no skyhook
    dampers (the suspension's dampers are the plant's joint damping); with ``[control]`` the
    bogie actuators (:func:`bogie_control`). The Floquet route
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
    control = bogie_control(cfg, extra, schedule)
    diagram, plant, vehicle = _vehicle_with_force(
        cfg, 3, coils, "coil_currents",
        ["scm_forces", "drag", "joule_power", "magnetic_energy", "scm_power"],
        diagram_name="coupled_suspended", extra=extra, inputs={"scm_currents": source},
        add_plant=_plant_adder(kin, *((wheel_system.kin,) if wheel_system else ()),
                               *((control.kin,) if control else ())))
    return diagram, SuspendedCoupledHandles(
        dof=3, v=float(v), plant=plant, vehicle=vehicle, coils=coils, scm_source=source,
        wheels=wheel_system, propulsion=propulsion, kinematics=kin)


def bogie_control(cfg: Config, extra: list, schedule=None):
    """With ``[control]``: the bogie actuators
    (:class:`~maglev_drake.dynamics.systems.control_system.BogieControlSystem`, or the LQG's on
    ``schedule``: :func:`builders.controller`; on the kinematics of the bogie centres) appended to ``extra`` as ``control``, exporting ``actuator_forces``
    and ``actuator_power``; returned (None without ``[control]``)."""
    if not cfg.control.enabled:
        return None
    sv = SuspendedVehicle(cfg)
    system = controller(cfg, schedule, SuspendedKinematics(cfg, points=(sv.xb,
                                                                        np.arange(sv.n_bogie))))
    extra.append((system, "control", {"actuator_power": "actuator_power",
                                      "actuator_forces": "actuator_forces"}))
    return system


def build_suspended_mean_diagram(cfg: Config, curves):
    """The suspended plant with the mean-force springs on its bogies
    (:class:`~maglev_drake.dynamics.systems.mean_force_system.SuspendedMeanForceSystem`);
    return ``(diagram, MeanForceHandles)`` (``vehicle``: the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`, ``force.kin`` the bound
    kinematics). 3-DOF body."""
    from maglev_drake.dynamics.systems.mean_force_system import SuspendedMeanForceSystem

    kin = SuspendedKinematics(cfg)
    force = SuspendedMeanForceSystem(kin, curves)
    diagram, plant, vehicle = _vehicle_with_force(cfg, 3, force, "mean_force", ["scm_forces"],
                                                  diagram_name="mean_suspended",
                                                  add_plant=_plant_adder(kin))
    return diagram, MeanForceHandles(dof=3, plant=plant, vehicle=vehicle, force=force)


@dataclass(frozen=True)
class SuspendedTwoWallHandles:
    """Subsystems of :func:`build_suspended_two_wall_diagram`: ``vehicle`` the
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedHandles`, ``kinematics`` the
    bound :class:`SuspendedKinematics6`, ``wheels`` the guide wheels' subsystem or None."""

    v: float
    plant: object
    vehicle: object
    coils: object
    kinematics: SuspendedKinematics6
    wheels: object = None
    dof: int = 6

    def initialize(self, diagram_context, z0, pitch0=0.0, y0=0.0, roll0=0.0, yaw0=0.0,
                   start="steady"):
        """Body at (z0, pitch0) and (y0 m, roll0, yaw0 rad, paper axes) moving at ``v``,
        sliders at the springs' static deflection; mesh currents ``"steady"`` (the centred
        rigid vehicle's at (z0, pitch0)) or ``"zero"``."""
        if start not in ("steady", "zero"):
            raise ValueError(f"start must be 'steady' or 'zero', got {start!r}")
        state = self.kinematics.plant_state(z0, pitch0, (y0, roll0, yaw0), x_dot=self.v)
        self.plant.SetPositionsAndVelocities(
            self.plant.GetMyMutableContextFromRoot(diagram_context), state)
        ctx = self.coils.GetMyMutableContextFromRoot(diagram_context)
        if start == "steady":
            self.coils.set_steady_currents(ctx, z0, self.v, pitch0)
        else:
            ctx.get_mutable_continuous_state_vector().SetZero()


def body_guide_wheels(cfg: Config, kin: SuspendedKinematics6):
    """The guide wheels on the car body of the suspended plant (module docstring), as one
    subsystem: input ``vehicle_state`` (n_state), outputs ``generalized_force`` (n_v) and
    ``wheel_loads``."""
    from maglev_drake.dynamics.systems.guide_wheel_system import GuideWheelSystem

    builder = DiagramBuilder()
    select = builder.AddSystem(MatrixGain(kin.selector()))
    wheels = builder.AddSystem(GuideWheelSystem(cfg))
    pad = builder.AddSystem(MatrixGain(np.eye(kin.n_v, 6)))
    builder.Connect(select.get_output_port(0), wheels.GetInputPort("vehicle_state"))
    builder.Connect(wheels.GetOutputPort("generalized_force"), pad.get_input_port(0))
    builder.ExportInput(select.get_input_port(0), "vehicle_state")
    builder.ExportOutput(pad.get_output_port(0), "generalized_force")
    builder.ExportOutput(wheels.GetOutputPort("wheel_loads"), "wheel_loads")
    return builder.Build()


def build_suspended_two_wall_diagram(cfg: Config, v: float, mmf_kat: float, motional=None,
                                     coil_offsets=None, lateral_offsets=None, n_coils=None):
    """The 6-DOF suspended vehicle between both walls (module docstring); return ``(diagram,
    SuspendedTwoWallHandles)``; exported outputs those of
    :func:`maglev_drake.dynamics.two_side_builder.build_two_side_diagram`."""
    from maglev_drake.dynamics.systems.two_side_coil_current_system import TwoSideCoilCurrentSystem
    from maglev_drake.dynamics.two_side_builder import OUTPUTS

    kin = SuspendedKinematics6(cfg)
    coils = TwoSideCoilCurrentSystem(cfg, mmf_kat, motional, coil_offsets=coil_offsets,
                                     lateral_offsets=lateral_offsets, n_coils=n_coils,
                                     kinematics=kin)
    wheels, extra = None, ()
    if cfg.guide_wheels.enabled:
        wheels = body_guide_wheels(cfg, kin)
        extra = ((wheels, "guide_wheels", {"wheel_loads": "wheel_loads"}),)

    def add_plant(builder, cfg_, dof_):
        plant, handles = add_suspended_vehicle_6dof(builder, cfg_)
        kin.bind(plant, handles)
        return plant, handles

    diagram, plant, vehicle = _vehicle_with_force(
        cfg, 6, coils, "two_side_coils", OUTPUTS, diagram_name="coupled_suspended_two_side",
        extra=extra, add_plant=add_plant)
    return diagram, SuspendedTwoWallHandles(v=float(v), plant=plant, vehicle=vehicle,
                                            coils=coils, kinematics=kin, wheels=wheels)
