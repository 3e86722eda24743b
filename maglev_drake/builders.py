"""Diagram builders: each wires a force system to the car body of :mod:`maglev_drake.vehicle`."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder

from .config import Config
from .mean_force import MeanForceCurves
from .systems.mean_force import MeanForceSystem
from .vehicle import VehicleHandles, add_vehicle


@dataclass(frozen=True)
class MeanForceHandles:
    """Subsystems of the mean-force diagram. The diagram exports the outputs
    ``vehicle_state`` (plant state) and ``scm_forces`` (8 values, paper sign)."""

    dof: int
    plant: object
    vehicle: VehicleHandles
    force: object


def build_mean_force_diagram(cfg: Config, curves: MeanForceCurves, dof: int = 3):
    """Car body + :class:`MeanForceSystem` springs; return ``(diagram, MeanForceHandles)``."""
    builder = DiagramBuilder()
    plant, vehicle = add_vehicle(builder, cfg, dof)
    force = builder.AddSystem(MeanForceSystem(cfg.vehicle, curves, dof))
    force.set_name("mean_force")
    builder.Connect(plant.get_state_output_port(), force.GetInputPort("vehicle_state"))
    builder.Connect(force.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    builder.ExportOutput(plant.get_state_output_port(), "vehicle_state")
    builder.ExportOutput(force.GetOutputPort("scm_forces"), "scm_forces")
    diagram = builder.Build()
    diagram.set_name(f"mean_force_{dof}dof")
    return diagram, MeanForceHandles(dof=dof, plant=plant, vehicle=vehicle, force=force)
