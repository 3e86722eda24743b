"""The 6-DOF coupled diagram with both walls: car body (guide wheels per ``guide_wheels.enabled``)
+ :class:`~maglev_drake.dynamics.systems.two_side_coil_current_system.TwoSideCoilCurrentSystem`.

Wiring as ``builders.build_coupled_diagram`` (plant state -> coil system -> plant generalized
force); exported outputs ``vehicle_state``, ``scm_forces`` (2n F_z), ``scm_forces_xyz`` (6n),
``drag``, ``joule_power``, ``magnetic_energy``, ``scm_power``. The guide wheels (``guide_wheels.enabled``) are
a :class:`~maglev_drake.dynamics.systems.guide_wheel_system.GuideWheelSystem` (a lateral spring k
and damper c per wheel on the true sideways offset of its contact point), not the plant's
bushings, whose reading drifts with the travel at a yaw; exported ``wheel_loads``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.builders import _vehicle_with_force
from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.dynamics.systems.two_side_coil_current_system import TwoSideCoilCurrentSystem
from maglev_drake.dynamics.vehicle import VehicleHandles, paper_state

OUTPUTS = ["scm_forces", "scm_forces_xyz", "drag", "joule_power", "magnetic_energy", "scm_power"]


@dataclass(frozen=True)
class TwoSideHandles:
    """Subsystems of the two-side diagram."""

    v: float
    plant: object
    vehicle: VehicleHandles
    coils: TwoSideCoilCurrentSystem
    dof: int = 6

    def initialize(self, diagram_context, z0, pitch0=0.0, y0=0.0, roll0=0.0, yaw0=0.0,
                   start="steady"):
        """Body at (z0, pitch0) and the lateral offsets (y0 m, roll0, yaw0 rad, paper axes)
        moving at ``v``; mesh currents of the centred vehicle's steady state at (z0, pitch0)
        (``"steady"``: with a lateral offset a transient starts from there) or zero."""
        s = paper_state(6, z0, pitch0, x_dot=self.v)
        s[0], s[2] = paper_to_drake([roll0, 0.0, yaw0])[[0, 2]]     # roll_d, yaw_d
        s[4] = paper_to_drake([0.0, y0, 0.0])[1]                       # y_d
        self.plant.SetPositionsAndVelocities(
            self.plant.GetMyMutableContextFromRoot(diagram_context), s)
        ctx = self.coils.GetMyMutableContextFromRoot(diagram_context)
        if start == "steady":
            self.coils.set_steady_currents(ctx, z0, self.v, pitch0)
        elif start == "zero":
            ctx.get_mutable_continuous_state_vector().SetZero()
        else:
            raise ValueError(f"start must be 'steady' or 'zero', got {start!r}")


def build_two_side_diagram(cfg: Config, v: float, mmf_kat: float, motional=None,
                           coil_offsets=None, lateral_offsets=None, n_coils=None):
    """``(diagram, TwoSideHandles)``; the coil system's parameters as
    :func:`two_side_coil_current_system.two_side_model`."""
    from maglev_drake.dynamics.systems.guide_wheel_system import GuideWheelSystem

    coils = TwoSideCoilCurrentSystem(cfg, mmf_kat, motional, coil_offsets=coil_offsets,
                                     lateral_offsets=lateral_offsets, n_coils=n_coils)
    extra = ()
    if cfg.guide_wheels.enabled:   # the wheels as a force system, not the plant's bushings
        extra = ((GuideWheelSystem(cfg), "guide_wheels", {"wheel_loads": "wheel_loads"}),)
    bare = cfg.replace(guide_wheels={"enabled": False})
    diagram, plant, vehicle = _vehicle_with_force(bare, 6, coils, "two_side_coils", OUTPUTS,
                                                  diagram_name="coupled_two_side", extra=extra)
    return diagram, TwoSideHandles(v=float(v), plant=plant, vehicle=vehicle, coils=coils)


def wheel_loads(cfg: Config, plant_states) -> np.ndarray:
    """Lateral guide-wheel forces on the body (N, paper y), (N, n_wheels); (N, 0) without
    wheels (``guide_wheel_system.wheel_forces``). Plant states (N, 12), dof=6."""
    from maglev_drake.dynamics.systems.guide_wheel_system import wheel_forces

    ps = np.atleast_2d(np.asarray(plant_states, float))
    if not cfg.guide_wheels.enabled:
        return np.zeros((len(ps), 0))
    return np.array([wheel_forces(cfg, s)[0] for s in ps])
