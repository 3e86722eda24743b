"""Guide wheels of the 6-DOF body as a force system (lateral spring-damper per wheel).

Wheel i at body point r_i (paper axes, ``guide_wheels.x, y, z``) runs on a rail fixed in the
world; its contact point p + R r_i moves sideways (paper y) by dy_i = p_y + (R r_i)_y - y_i at
rate dy_i' = y_dot + (w x R r_i)_y, and the wheel pushes the body with F_i = (0, -k dy_i - c dy_i',
0) (k, c = ``guide_wheels.lateral_stiffness``, ``lateral_damping``), applied at p + R r_i: the
generalized force [sum (R r_i) x F_i, sum F_i] in Drake axes. Unlike a LinearBushingRollPitchYaw
between a rail frame and the moving body, whose lateral reading in its half-way frame grows like
x psi / 2 with the travel x at a yaw psi, this reads the true sideways offset at any travel.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import paper_to_drake
from maglev_drake.em.two_side_circuit import rotation


def wheel_forces(cfg: Config, state):
    """(loads (n,), generalized force (6,)) of the wheels for one 6-DOF plant state."""
    w = cfg.guide_wheels
    s = np.asarray(state, float)
    pts = np.column_stack([w.x, w.y, w.z])
    rpy, pos = paper_to_drake(s[0:3]), paper_to_drake(s[3:6])
    om, vel = paper_to_drake(s[6:9]), paper_to_drake(s[9:12])
    rr = pts @ rotation(*rpy).T
    dy = pos[1] + rr[:, 1] - pts[:, 1]
    dyd = vel[1] + np.cross(om, rr)[:, 1]
    load = -w.lateral_stiffness * dy - w.lateral_damping * dyd
    F = np.zeros((len(pts), 3))
    F[:, 1] = load
    tau = np.cross(rr, F).sum(axis=0)
    return load, np.concatenate([paper_to_drake(tau), paper_to_drake(F.sum(axis=0))])


class GuideWheelSystem(LeafSystem):
    """Input ``vehicle_state`` (12); outputs ``generalized_force`` (6) and ``wheel_loads`` (n,
    N, paper y, force on the body)."""

    def __init__(self, cfg: Config):
        super().__init__()
        self.cfg = cfg
        n = len(cfg.guide_wheels.x)
        port = self.DeclareVectorInputPort("vehicle_state", 12)
        self.DeclareVectorOutputPort(
            "generalized_force", 6,
            lambda c, out: out.SetFromVector(wheel_forces(cfg, port.Eval(c))[1]))
        self.DeclareVectorOutputPort(
            "wheel_loads", n,
            lambda c, out: out.SetFromVector(wheel_forces(cfg, port.Eval(c))[0]))
