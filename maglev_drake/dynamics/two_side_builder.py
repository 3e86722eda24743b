"""The 6-DOF coupled diagram with both walls: car body (guide wheels per ``guide_wheels.enabled``)
+ :class:`~maglev_drake.dynamics.systems.two_side_coil_current_system.TwoSideCoilCurrentSystem`.

Wiring as ``builders.build_coupled_diagram`` (plant state -> coil system -> plant generalized
force); exported outputs ``vehicle_state``, ``scm_forces`` (2n F_z), ``scm_forces_xyz`` (6n),
``drag``, ``joule_power``, ``magnetic_energy``, ``scm_power``. Guide-wheel loads (:func:`wheel_loads`)
are those of ``vehicle.py``'s bushings: a lateral spring k and damper c per wheel on the sideways
displacement of its contact point (paper y), F_i = -k dy_i - c dy_i' (force on the body).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.builders import _vehicle_with_force
from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.dynamics.systems.two_side_coil_current_system import (TwoSideCoilCurrentSystem,
                                                                         paper_pose_twist)
from maglev_drake.dynamics.vehicle import VehicleHandles, paper_state
from maglev_drake.em.two_side_circuit import rotation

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
    coils = TwoSideCoilCurrentSystem(cfg, mmf_kat, motional, coil_offsets=coil_offsets,
                                     lateral_offsets=lateral_offsets, n_coils=n_coils)
    diagram, plant, vehicle = _vehicle_with_force(cfg, 6, coils, "two_side_coils", OUTPUTS,
                                                  diagram_name="coupled_two_side")
    return diagram, TwoSideHandles(v=float(v), plant=plant, vehicle=vehicle, coils=coils)


def wheel_loads(cfg: Config, plant_states) -> np.ndarray:
    """Lateral guide-wheel forces on the body (N, paper y), (N, n_wheels); (N, 0) without
    wheels. Plant states (N, 12), dof=6."""
    w = cfg.guide_wheels
    ps = np.atleast_2d(np.asarray(plant_states, float))
    if not w.enabled:
        return np.zeros((len(ps), 0))
    pts = np.column_stack([w.x, w.y, w.z])
    out = np.empty((len(ps), len(pts)))
    for i, s in enumerate(ps):
        pose, twist = paper_pose_twist(s)
        rr = pts @ rotation(*pose[3:]).T
        dy = pose[1] + rr[:, 1] - pts[:, 1]
        dyd = twist[1] + np.cross(twist[3:], rr)[:, 1]
        out[i] = -w.lateral_stiffness * dy - w.lateral_damping * dyd
    return out
