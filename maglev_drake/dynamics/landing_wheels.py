"""Landing wheels: a unilateral compliant contact at ``vehicle.touchdown_z`` (DESIGN §9).

One wheel per body abscissa X_w (``landing_wheels.x``) and side (left = right). Paper axes (z
down, pitch nose up): the wheel point's height is z_w = z - X_w sin(pitch), its deflection
d = z_w - touchdown_z (> 0: pressed into the track) and rate d' = z_dot - X_w cos(pitch)
pitch_dot. The wheel force, upward, is

    N = max(0, k d + c min(1, d / D_RAMP) d')  for d > 0,    N = 0  for d <= 0

(no pull: the damping term only while pressing and never below zero). The damping grows from
zero over the first :data:`D_RAMP` = 1 mm of deflection (the static deflection is 7 mm): the
force is then continuous at contact, where k d + c d' would jump by c d' (19 kN landing at
0.3 m/s on four wheels), which a fixed-step integrator straddles with an O(h) error and which
made the recorded acceleration jump between samples. On the body it is a
vertical force -N (paper sign) at body point X_w, so the generalized force of both sides in the
3-DOF plant's coordinates ``[x, z_d, theta_d]`` (Drake: z up, theta_d = -pitch) is

    tau = [0, 2 sum_w N_w, -2 cos(pitch) sum_w X_w N_w]

Rolling resistance F_roll = -c_rr (2 sum_w N_w) tanh(x_dot / V_ROLL) acts along x; the feed-
forward propulsion (:mod:`maglev_drake.speed_profile`) balances it, so it enters only the
propulsion force and its work (the wheels' loss). Power the wheels take from the body:
P = 2 sum_w N_w d' (the spring's stored rate plus the damper's loss) plus the rolling loss.

:func:`wheel_loads` is the numpy reference (arrays over samples); :func:`wheel_tau3` the compiled
(numba) 3-DOF path the Drake system calls, tested equal to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from maglev_drake.config import Config

# speed (m/s) over which the rolling resistance's sign turns smoothly (tanh) at rest
V_ROLL = 0.01
# deflection (m) over which the tyre damping grows from zero (a continuous contact force)
D_RAMP = 1e-3


@dataclass(frozen=True)
class WheelParameters:
    """Constants of the landing wheels of one side."""

    x: np.ndarray          # (n_w,) body abscissas (m)
    touchdown_z: float     # height of contact (m, paper z down)
    k: float               # N/m per wheel
    c: float               # N s/m per wheel
    c_rr: float            # rolling-resistance coefficient

    def packed(self) -> np.ndarray:
        """[touchdown_z, k, c, X_1 .. X_n] for :func:`wheel_tau3`."""
        return np.concatenate([[self.touchdown_z, self.k, self.c], self.x])


def wheel_parameters(cfg: Config) -> WheelParameters:
    lw = cfg.landing_wheels
    return WheelParameters(np.asarray(lw.x, float), float(cfg.vehicle.touchdown_z),
                           float(lw.stiffness), float(lw.damping), float(lw.rolling_resistance))


def wheel_loads(p: WheelParameters, z, pitch, z_dot, pitch_dot):
    """Per-wheel upward force N (..., n_w), N >= 0, of one side; arguments broadcast."""
    z, pitch, z_dot, pitch_dot = (np.asarray(a, float)[..., None] for a in
                                  (z, pitch, z_dot, pitch_dot))
    return point_loads(p, z - p.x * np.sin(pitch) - p.touchdown_z,
                       z_dot - p.x * np.cos(pitch) * pitch_dot)


def point_loads(p: WheelParameters, d, d_dot):
    """Upward wheel force N >= 0 of the contact law (module docstring) at deflections ``d``
    (m, > 0 pressed) and their rates ``d_dot`` (m/s), any shape: the law of a wheel point
    whatever carries it (the body, or a bogie: :mod:`maglev_drake.dynamics.suspended_builder`)."""
    d, d_dot = np.asarray(d, float), np.asarray(d_dot, float)
    c = p.c * np.minimum(1.0, d / D_RAMP)
    return np.where(d > 0, np.maximum(p.k * d + c * d_dot, 0.0), 0.0)


def wheel_generalized_force3(p: WheelParameters, loads, pitch):
    """3-DOF generalized force (..., 3) of both sides from :func:`wheel_loads`."""
    loads = np.asarray(loads, float)
    out = np.zeros(loads.shape[:-1] + (3,))
    out[..., 1] = 2.0 * loads.sum(axis=-1)
    out[..., 2] = -2.0 * np.cos(pitch) * (loads @ p.x)
    return out


def rolling_force(p: WheelParameters, loads, x_dot):
    """Rolling resistance along x (N, both sides), < 0 moving forward, 0 at rest."""
    return -p.c_rr * 2.0 * np.asarray(loads).sum(axis=-1) * np.tanh(np.asarray(x_dot) / V_ROLL)


def wheel_power(loads, d_dot):
    """Power the wheels of both sides take from the body's heave and pitch (W)."""
    return 2.0 * np.sum(np.asarray(loads) * np.asarray(d_dot), axis=-1)


def wheel_rates(p: WheelParameters, z_dot, pitch, pitch_dot):
    """Deflection rates d' (..., n_w) of the wheel points."""
    z_dot, pitch, pitch_dot = (np.asarray(a, float)[..., None] for a in (z_dot, pitch, pitch_dot))
    return z_dot - p.x * np.cos(pitch) * pitch_dot


@njit(cache=True)
def wheel_tau3(packed, plant_state, tau):
    """Generalized force of the wheels (both sides) from a 3-DOF plant state ``[x, z_d,
    theta_d, x_dot, z_dot_d, theta_dot_d]`` into ``tau`` (3); returns the total upward load."""
    td, k, c = packed[0], packed[1], packed[2]
    z, pitch = -plant_state[1], -plant_state[2]
    z_dot, pitch_dot = -plant_state[4], -plant_state[5]
    s, co = math.sin(pitch), math.cos(pitch)
    total = 0.0
    mom = 0.0
    for w in range(3, packed.size):
        X = packed[w]
        d = z - X * s - td
        if d > 0.0:
            n = k * d + c * min(1.0, d / D_RAMP) * (z_dot - X * co * pitch_dot)
            if n > 0.0:
                total += n
                mom += X * n
    tau[0] = 0.0
    tau[1] = 2.0 * total
    tau[2] = -2.0 * co * mom
    return 2.0 * total


def rest_pose(cfg: Config):
    """Static pose (z, pitch) (m, rad, paper) of the body resting on its wheels at v = 0, each
    wheel pressed (d > 0), no damping: 2 sum_w N_w = m g and, about the body origin,
    2 cos(pitch) sum_w X_w N_w = m g cg_z sin(pitch) (gravity at the C.G., body (0, 0, cg_z):
    the statics of :func:`maglev_drake.dynamics.planar_body.planar_accelerations`); Newton on the
    linear springs."""
    p = wheel_parameters(cfg)
    veh = cfg.vehicle
    mg = veh.mass * veh.gravity
    z, th = p.touchdown_z + mg / (2 * p.k * len(p.x)), 0.0
    for _ in range(50):
        c, s = math.cos(th), math.sin(th)
        n = p.k * (z - p.x * s - p.touchdown_z)
        r = np.array([2 * n.sum() - mg, 2 * c * (p.x @ n) - mg * veh.cg_z * s])
        dn = -p.k * p.x * c                                  # dN/dpitch
        J = np.array([[2 * p.k * len(p.x), 2 * dn.sum()],
                      [2 * c * p.k * p.x.sum(),
                       -2 * s * (p.x @ n) + 2 * c * (p.x @ dn) - mg * veh.cg_z * c]])
        step = np.linalg.solve(J, r)
        z, th = z - step[0], th - step[1]
        if np.abs(step).max() < 1e-15:
            break
    return float(z), float(th)
