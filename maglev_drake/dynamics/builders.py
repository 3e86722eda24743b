"""Diagram builders: each wires a force system to the car body of :mod:`maglev_drake.dynamics.vehicle`.

Examples
--------
The coupled model's diagram (coil currents as state) at 14 m/s, 310 kAt, and its outputs:

>>> from maglev_drake.config import load_config
>>> diagram, h = build_coupled_diagram(load_config(), 14.0, 310.0)
>>> [diagram.get_output_port(i).get_name() for i in range(3)]
['vehicle_state', 'scm_forces', 'drag']
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder

from maglev_drake.config import Config
from maglev_drake.dynamics.mean_levitation import MeanForceCurves
from maglev_drake.dynamics.vehicle import N_V, VehicleHandles, add_vehicle


def _vehicle_with_force(cfg: Config, dof: int, force, name: str, outputs, diagram_name=None,
                        extra=(), inputs=None, add_plant=add_vehicle):
    """Close the loop plant state -> force system -> plant generalized force; export outputs.

    ``extra``: further ``(system, name, {port: exported name})`` force systems on the same
    plant state, their ``generalized_force`` summed with ``force``'s by an Adder. ``inputs``
    maps further input ports of ``force`` to source systems feeding them. ``add_plant(builder,
    cfg, dof)`` adds the plant (default the car body; the suspended vehicle:
    :mod:`maglev_drake.dynamics.suspended_plant`)."""
    builder = DiagramBuilder()
    plant, vehicle = add_plant(builder, cfg, dof)
    systems = [(force, name, {port: port for port in outputs}), *extra]
    for system, system_name, _ in systems:
        builder.AddSystem(system)
        system.set_name(system_name)
        if system.HasInputPort("vehicle_state"):   # a source (the propulsion) has none
            state = (controller_state(builder, plant, cfg, system) if system_name == "control"
                     else plant.get_state_output_port())
            builder.Connect(state, system.GetInputPort("vehicle_state"))
    for port, source in (inputs or {}).items():
        builder.AddSystem(source)
        builder.Connect(source.get_output_port(0), force.GetInputPort(port))
    if len(systems) == 1:
        builder.Connect(force.GetOutputPort("generalized_force"),
                        plant.get_applied_generalized_force_input_port())
    else:
        adder = builder.AddSystem(Adder(len(systems), plant.num_velocities()))
        adder.set_name("generalized_force_sum")
        for k, (system, _, _) in enumerate(systems):
            port = (system.GetOutputPort("generalized_force")
                    if system.HasOutputPort("generalized_force") else system.get_output_port(0))
            builder.Connect(port, adder.get_input_port(k))
        builder.Connect(adder.get_output_port(), plant.get_applied_generalized_force_input_port())
    builder.ExportOutput(plant.get_state_output_port(), "vehicle_state")
    for system, _, exported in systems:
        for port, export_name in exported.items():
            builder.ExportOutput(system.GetOutputPort(port), export_name)
    diagram = builder.Build()
    diagram.set_name(f"{diagram_name or name}_{dof}dof")
    return diagram, plant, vehicle


def controller_state(builder, plant, cfg: Config, controller):
    """The state port the ``[control]`` controller reads: the plant's (``control.sensors =
    "ideal"``), or the estimate of the simulated sensors: plant state and accelerations ->
    :class:`~maglev_drake.dynamics.systems.sensor_system.SensorSystem` (``sensors``) ->
    :class:`~maglev_drake.dynamics.systems.estimator_system.EstimatorSystem` (``estimator``),
    inserted between plant and controller."""
    if cfg.control.sensors == "ideal":
        return plant.get_state_output_port()
    from maglev_drake.dynamics.systems.estimator_system import EstimatorSystem
    from maglev_drake.dynamics.systems.sensor_system import SensorSystem, sensed_points

    points, n = sensed_points(cfg, controller), plant.num_multibody_states()
    sensors = builder.AddNamedSystem("sensors", SensorSystem(cfg, points, n))
    estimator = builder.AddNamedSystem("estimator", EstimatorSystem(cfg, points, n))
    builder.Connect(plant.get_state_output_port(), sensors.GetInputPort("vehicle_state"))
    builder.Connect(plant.get_generalized_acceleration_output_port(),
                    sensors.GetInputPort("generalized_acceleration"))
    builder.Connect(sensors.GetOutputPort("samples"), estimator.GetInputPort("samples"))
    builder.Connect(plant.get_state_output_port(), estimator.GetInputPort("plant_state"))
    return estimator.GetOutputPort("vehicle_state")


@dataclass(frozen=True)
class MeanForceHandles:
    """Subsystems of the mean-force diagram. The diagram exports the outputs
    ``vehicle_state`` (plant state) and ``scm_forces`` (8 values, paper sign)."""

    dof: int
    plant: object
    vehicle: VehicleHandles
    force: object


def build_mean_force_diagram(cfg: Config, curves: MeanForceCurves, dof: int = 3):
    """Car body + :class:`MeanForceSystem` springs (the paper's quasi-static model).

    Parameters
    ----------
    cfg : Config
    curves : MeanForceCurves
        Mean force per SCM against height
        (:func:`maglev_drake.dynamics.mean_levitation.curves_for`).
    dof : {3, 6}, optional

    Returns
    -------
    diagram : pydrake.systems.framework.Diagram
        Exports ``vehicle_state`` and ``scm_forces``.
    handles : MeanForceHandles

    Examples
    --------
    >>> from maglev_drake.config import load_config
    >>> from maglev_drake.dynamics.mean_levitation import curves_for
    >>> cfg = load_config()
    >>> diagram, h = build_mean_force_diagram(cfg, curves_for(cfg, 14.0, 310.0))
    >>> [diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())]
    ['vehicle_state', 'scm_forces']
    """
    # imported here: defining its AutoDiff template walks the import stack (~1 s from deep)
    from maglev_drake.dynamics.systems.mean_force_system import MeanForceSystem

    force = MeanForceSystem(cfg.vehicle, curves, dof)
    diagram, plant, vehicle = _vehicle_with_force(cfg, dof, force, "mean_force", ["scm_forces"])
    return diagram, MeanForceHandles(dof=dof, plant=plant, vehicle=vehicle, force=force)


@dataclass(frozen=True)
class TableHandles:
    """Subsystems of the force-table diagram. The diagram exports the outputs
    ``vehicle_state`` (plant state), ``scm_forces`` (8 values, paper sign) and
    ``range_margin`` (8 values, m; negative = outside the table's z range)."""

    dof: int
    plant: object
    vehicle: VehicleHandles
    force: object


def build_table_diagram(cfg: Config, v: float, mmf_kat: float, dof: int = 3, tables=None,
                        coil_offsets=None, lateral=None):
    """Car body + :class:`TableForceSystem` (paper §4 (1)); return ``(diagram, TableHandles)``.

    Parameters
    ----------
    cfg : Config
    v, mmf_kat, dof : float, float, {3, 6}
        The tables' speed (m/s) and MMF (kAt); the body's degrees of freedom.
    tables, coil_offsets, lateral : optional
        Below.

    Returns
    -------
    diagram : pydrake.systems.framework.Diagram
        No input ports; exports ``vehicle_state``, ``scm_forces``, ``range_margin``.
    handles : TableHandles

    Examples
    --------
    >>> from maglev_drake.config import load_config
    >>> diagram, h = build_table_diagram(load_config(), 14.0, 310.0)
    >>> diagram.num_input_ports(), h.dof
    (0, 3)

    Notes
    -----
    ``tables`` (an xarray Dataset like :func:`maglev_drake.em.force_tables.table_for`'s, with
    ``fz`` on dims scm, z, x and attribute ``pitch``) replaces the tables of ``cfg`` at (v, MMF).
    ``coil_offsets`` (one per coil of the coupled model's line, m, paper z down) shift each
    SCM's table height by the offset under it (:class:`maglev_drake.em.coil_offsets.OffsetProfile`).
    ``lateral`` (dof=6): the two walls' lateral spring
    (:class:`maglev_drake.dynamics.mean_levitation.LateralSpring`) added to the tables' forces.
    """
    from maglev_drake.em.force_tables import table_for
    from maglev_drake.dynamics.systems.table_force_system import TableForceSystem
    from maglev_drake.dynamics.table_levitation import ForceTable

    ds = table_for(cfg, v, mmf_kat) if tables is None else tables
    profile = None
    if coil_offsets is not None:
        from maglev_drake.em.coupled_model import coupled_model
        from maglev_drake.em.coil_offsets import OffsetProfile

        line = coupled_model(cfg, mmf_kat).line
        profile = OffsetProfile(coil_offsets, line.x_first, line.pitch)
    force = TableForceSystem(cfg.vehicle, ForceTable.from_dataset(ds), dof, profile, lateral)
    diagram, plant, vehicle = _vehicle_with_force(cfg, dof, force, "table_force",
                                                  ["scm_forces", "range_margin"])
    return diagram, TableHandles(dof=dof, plant=plant, vehicle=vehicle, force=force)


@dataclass(frozen=True)
class CoupledHandles:
    """Subsystems of the coupled diagram. The diagram exports the outputs ``vehicle_state``
    (plant state), ``scm_forces`` (8 values, paper sign), ``drag`` (N), ``joule_power`` (W),
    ``magnetic_energy`` (J) and ``scm_power`` (W), both sides; with skyhook dampers (``damper``
    not None) also ``damper_power`` (W, absorbed) and ``damper_forces`` (8 values, paper sign).
    ``scm_source`` feeds the coils' ``scm_currents`` input. With landing wheels (``wheels``)
    also ``wheel_loads`` (2 n_w upward wheel forces, N); with a speed profile (``propulsion``,
    the feed-forward force source) ``v`` is the profile's v(0)."""

    dof: int
    v: float
    plant: object
    vehicle: VehicleHandles
    coils: object
    damper: object = None
    scm_source: object = None
    wheels: object = None
    propulsion: object = None

    def initialize(self, diagram_context, z0, pitch0=0.0, start="steady"):
        """Set, in a root context, the body at (z0, pitch0) moving at ``v`` and the coil
        currents: ``"steady"`` (the periodic steady state at that pose, the default: no start
        transient, for the comparison with the table model) or ``"zero"`` (idle coils, a start
        transient)."""
        from maglev_drake.dynamics.vehicle import set_initial_state

        set_initial_state(self.plant, self.plant.GetMyMutableContextFromRoot(diagram_context),
                          self.dof, z0, pitch0, self.v)
        coil_context = self.coils.GetMyMutableContextFromRoot(diagram_context)
        if start == "steady" and self.v > 0:
            self.coils.set_steady_currents(coil_context, z0, self.v, pitch0)
        elif start in ("zero", "steady"):   # at rest (v = 0) the steady currents are zero
            coil_context.get_mutable_continuous_state_vector().SetZero()
        else:
            raise ValueError(f"start must be 'steady' or 'zero', got {start!r}")


def build_coupled_diagram(cfg: Config, v: float, mmf_kat: float, dof: int = 3, motional=None,
                          damping: float = 0.0, coil_offsets=None, scm_current_source=None,
                          n_coils=None, wheels: bool | str = True, profile=None,
                          duration=None, x_first=None, schedule=None):
    """Car body + :class:`CoilCurrentSystem` (coil currents as state, paper §2 in full);
    return ``(diagram, CoupledHandles)`` (the module's Examples). Initialise a context with
    :meth:`CoupledHandles.initialize`.

    Parameters
    ----------
    cfg, v, mmf_kat, dof : the vehicle, speed m/s (not with a ``profile``), MMF kAt, 3 or 6
    motional : None takes ``cfg.numerics.motional_emf``
    damping : > 0 adds a :class:`SkyhookDamperSystem` (c in N s/m per SCM position and side)
        whose generalized force is summed with the coils'; 0 builds the diagram without it
    coil_offsets : (n_coils,) vertical offsets of the coils of the line (m, paper z down);
        None = zeros
    scm_current_source : a Drake system whose output port 0 gives the 2n values of the coils'
        ``scm_currents`` input (currents of one side's SCMs in kAt, then their rates in kAt/s,
        e.g. ``TrajectorySource(traj, output_derivative_order=1)``); default a
        ``ConstantVectorSource`` of [polarity * MMF, 0]
    n_coils : keep the first ``n_coils`` coils of the line only (default all; a run's own
        reach: ``coupled_model.coils_reached``)
    wheels : add the landing wheels (a unilateral contact at ``vehicle.touchdown_z``): True
        fuses their force into the coil system's ``generalized_force`` (its compiled path,
        the fast one); ``"system"`` adds them as their own :class:`LandingWheelSystem` (the
        same force; the diagram then exports ``wheel_loads``); False builds the magnets alone
    profile : a :class:`maglev_drake.speed_profile.SpeedProfile`: add the feed-forward force
        m a(t) on x (a first-order-hold ``TrajectorySource`` up to ``duration`` s), so that the
        C.G. moves at v(t) (``v`` is then ignored: the start is at v(0)); None = x free at ``v``
    x_first : position of coil 0 (``coupled_model.coupled_model``; default: the wake of
        a steady start behind the rear SCM)
    schedule : the LQG's gain schedule (``control.kind = "lqg"``, :func:`controller`)
    """
    from pydrake.systems.primitives import ConstantVectorSource

    from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem

    if not (np.isfinite(damping) and damping >= 0):
        raise ValueError(f"damping must be a finite c >= 0 N s/m, got {damping!r}")
    from maglev_drake.dynamics.landing_wheels import wheel_parameters

    if wheels not in (True, False, "system"):
        raise ValueError(f"wheels must be True, False or 'system', got {wheels!r}")
    coils = CoilCurrentSystem(cfg, mmf_kat, dof, motional, coil_offsets=coil_offsets,
                              n_coils=n_coils, x_first=x_first,
                              wheels=wheel_parameters(cfg) if wheels is True else None)
    if scm_current_source is None:
        scm_current_source = ConstantVectorSource(coils.model.scm_inputs)
    scm_current_source.set_name("scm_currents")
    extra, (damper, wheel_system, propulsion) = _coupled_extras(cfg, dof, damping, wheels,
                                                                profile, duration, schedule)
    if profile is not None:
        v = profile.v[0]
    diagram, plant, vehicle = _vehicle_with_force(
        cfg, dof, coils, "coil_currents",
        ["scm_forces", "drag", "joule_power", "magnetic_energy", "scm_power"],
        diagram_name="coupled", extra=extra, inputs={"scm_currents": scm_current_source})
    return diagram, CoupledHandles(dof=dof, v=float(v), plant=plant, vehicle=vehicle, coils=coils,
                                   damper=damper, scm_source=scm_current_source,
                                   wheels=wheel_system, propulsion=propulsion)


def controller(cfg: Config, schedule=None, kin=None):
    """The ``[control]`` system: :class:`ControlSystem` (skyhook) or, ``kind = "lqg"``,
    :class:`~maglev_drake.dynamics.systems.lqg_system.LqgSystem` on ``schedule`` (its
    :class:`~maglev_drake.dynamics.gain_schedule.GainSchedule`); ``kin`` the suspended
    vehicle's bogie kinematics (the bogie actuators), None the rigid body's SCMs."""
    if cfg.control.kind == "lqg":
        from maglev_drake.dynamics.systems.lqg_system import LqgSystem

        if schedule is None:
            raise ValueError("the LQG controller needs its gain schedule (stability.lqg_schedule)")
        return LqgSystem(cfg, schedule, kin)
    from maglev_drake.dynamics.systems.control_system import BogieControlSystem, ControlSystem

    return ControlSystem(cfg) if kin is None else BogieControlSystem(cfg, kin)


def _coupled_extras(cfg: Config, dof: int, damping: float, wheels, profile, duration,
                    schedule=None):
    """The force systems beside the coils of :func:`build_coupled_diagram`, as its ``extra``
    list (skyhook dampers, the ``[control]`` controller (:func:`controller`), the landing
    wheels as their own system, the propulsion source),
    and (damper, wheel system, propulsion), each None when absent."""
    extra, damper, wheel_system, propulsion = [], None, None, None
    if damping > 0:
        from maglev_drake.dynamics.systems.skyhook_damper_system import SkyhookDamperSystem

        damper = SkyhookDamperSystem(cfg.vehicle, damping, dof)
        extra.append((damper, "skyhook_damper",
                      {"damper_power": "damper_power", "scm_forces": "damper_forces"}))
    if cfg.control.enabled:
        extra.append((controller(cfg, schedule), "control", {"actuator_power": "actuator_power",
                                                             "actuator_forces": "actuator_forces"}))
    if wheels == "system":
        from maglev_drake.dynamics.systems.landing_wheel_system import LandingWheelSystem

        wheel_system = LandingWheelSystem(cfg, dof)
        extra.append((wheel_system, "landing_wheels", {"wheel_loads": "wheel_loads"}))
    if profile is not None:
        propulsion = propulsion_source(cfg, profile, dof, duration)
        extra.append((propulsion, "propulsion", {}))
    return extra, (damper, wheel_system, propulsion)


def propulsion_source(cfg: Config, profile, dof: int, duration: float):
    """``TrajectorySource`` of the feed-forward generalized force m a(t) on the body's x
    (first-order hold of the profile's acceleration, piecewise linear with its ramps, on
    [0, duration]), its output port 0 summed with the force systems' ``generalized_force``."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    t, f = profile.force_knots(cfg.vehicle.mass, duration)
    values = np.zeros((N_V[dof], len(t)))
    values[0 if dof == 3 else 3] = f            # dof=6: v = [w_W, v_WBo], x translation at 3
    return TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, values))
