"""The LQG controller's gain schedule over the measured speed (issue 26, DESIGN.md §13), numpy.

The LQR of :meth:`maglev_drake.dynamics.control_law.ControlLaw.lqr_gains` is designed at the
speeds v_1 < ... < v_m of a grid (:data:`SPEEDS`: 10-30 m/s every 2 m/s), each at its own
trim q0_j (the moving-frame coupled trim at the run's MMF; a grid speed where the vehicle does
not levitate is left out). At a measured speed v the law is

    u = -P(v) (q - q0(v)) - D(v) q_dot,

with P(v), D(v), q0(v) interpolated linearly between the two grid speeds around v,

    w = (v - v_j) / (v_(j+1) - v_j),   P(v) = (1 - w) P_j + w P_(j+1)   (D, q0 alike),

and clamped at the grid's ends: below v_1 (lift-off, the wheels) the slowest design, above v_m
the fastest. q are the route's generalized coordinates in paper axes (z DOWN, pitch nose up:
rigid (z, gamma); suspended those of :class:`~maglev_drake.dynamics.suspension.SuspendedVehicle`),
u the actuator forces of :mod:`maglev_drake.dynamics.control_law` (paper sign, per side).
At a grid speed the schedule is that speed's design; the reference q0(v) makes u = 0 at each
design's trim, so there the controller does not move the trim (the moving-frame route
linearises about the trim and sees only P and D). Between grid speeds the interpolated q0(v)
differs from the trim at v by O(dv^2 q0''), and the controller holds a small static force
there, which the moving-frame route does not see. The weights are taken from the measured speed's value:
the gains' own dependence on v (dP/dv (q - q0)) is not part of a linearisation.

The design itself needs the moving-frame model of the studies layer: the route makes the
schedule (:func:`maglev_drake.studies.stability.lqg_schedule`) and hands it to this object.
"""

from __future__ import annotations

import numpy as np

SPEEDS = np.arange(10.0, 30.0 + 1e-9, 2.0)


class GainSchedule:
    """LQR designs on a speed grid, interpolated in the measured speed (module docstring).

    Parameters
    ----------
    speeds : (m,) array
        Grid speeds (m/s), strictly increasing, m >= 1.
    P, D : (m, n_act, n) arrays
        Position and velocity gains (N/m or N/rad; N s/m or N s/rad) of each design.
    q0 : (m, n) array
        Each design's trim coordinates.
    mmf_kat : float
        The MMF (kAt) the trims are at.
    noise : (m, n_act) array, optional
        Each design's rms actuator force noise from the sensors (N,
        :meth:`~maglev_drake.dynamics.control_law.ControlLaw.lqg_noise`); default zeros.
    """

    def __init__(self, speeds, P, D, q0, mmf_kat: float, noise=None):
        self.speeds = np.asarray(speeds, float)
        self.P, self.D, self.q0 = (np.asarray(a, float) for a in (P, D, q0))
        self.mmf_kat = float(mmf_kat)
        self.noise = (np.zeros(self.P.shape[:2]) if noise is None
                      else np.asarray(noise, float))
        if self.speeds.size < 1 or np.any(np.diff(self.speeds) <= 0):
            raise ValueError(f"grid speeds must be strictly increasing, got {self.speeds}")
        m = self.speeds.size
        if not (len(self.P) == len(self.D) == len(self.q0) == m):
            raise ValueError(f"one design per grid speed ({m}) expected")

    def weights(self, v: float) -> tuple[int, int, float]:
        """(j, j + 1, w) of the module docstring at speed ``v`` (clamped: w in [0, 1])."""
        s = self.speeds
        if s.size == 1 or v <= s[0]:
            return 0, 0, 0.0
        if v >= s[-1]:
            return s.size - 1, s.size - 1, 0.0
        j = int(np.searchsorted(s, v, side="right")) - 1
        return j, j + 1, float((v - s[j]) / (s[j + 1] - s[j]))

    def gains(self, v: float):
        """(P(v), D(v), q0(v)) at measured speed ``v`` (m/s)."""
        j, k, w = self.weights(float(v))
        return tuple((1.0 - w) * a[j] + w * a[k] for a in (self.P, self.D, self.q0))

    def command(self, v: float, q, q_dot) -> np.ndarray:
        """u = -P(v) (q - q0(v)) - D(v) q_dot (n_act) at speed ``v``, coordinates ``q``."""
        P, D, q0 = self.gains(v)
        return -P @ (np.asarray(q, float) - q0) - D @ np.asarray(q_dot, float)

    def to_dict(self) -> dict:
        """The schedule as reported in JSON (``control.schedule``)."""
        return {"speeds_mps": self.speeds.tolist(), "mmf_kat": self.mmf_kat,
                "interpolation": "linear in the measured speed, clamped at the grid's ends",
                "design": "LQR at each grid speed's moving-frame trim",
                "force_noise_rms_n_max": float(self.noise.max())}
