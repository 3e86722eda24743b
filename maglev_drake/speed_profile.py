"""A prescribed speed profile v(t) of the whole run on the test line (DESIGN §9).

Breakpoints (t_i, v_i), t_0 = 0 < t_1 < ..., v_i >= 0, joined linearly: v(t) is piecewise
linear, its acceleration piecewise constant (0 after the last breakpoint, where v holds its
last value). The model follows it with each jump of the acceleration spread over a linear ramp
of :data:`maglev_drake.config.PROFILE_RAMP_S` centred on its breakpoint (a jerk-limited
corner): a fixed-step integrator whose step ends at a breakpoint would otherwise see the jump at
a float-rounded time on the wrong side and lose b_1 h Delta a of speed (9e-4 m/s at 5 ms and
2 m/s^2, measured). Outside the ramps the speed is exactly the piecewise-linear v; inside, it
rounds the corner by at most Delta a PROFILE_RAMP_S / 8 (2.5 mm/s at 1 m/s^2).
:meth:`SpeedProfile.acceleration` and :meth:`SpeedProfile.speed` are this smoothed profile; the
distance s(t) = int_0^t v is that of the piecewise-linear one (they differ by
Delta a PROFILE_RAMP_S^2 / 24 per corner, micrometres).
The CLI form is ``T:V,T:V,...`` (s and m/s), e.g. ``0:0,6:14,14:14,20:0``; the config form
``profile.points = [[0, 0], [6, 14], ...]``. Both are checked by
:func:`maglev_drake.config.check_profile_points` (config validates ``profile.points`` on load
and never imports this module): among its rules, every segment's acceleration
|dv/dt| <= :data:`maglev_drake.config.PROFILE_ACCEL_MAX_G` x ``vehicle.gravity`` (1 g: the
feed-forward force m a below pitches the body about its C.G.).

How the coupled model follows it (:mod:`maglev_drake.dynamics.builders`): a feed-forward
longitudinal force m a(t) on the body's x joint. The body's x momentum obeys m x_cg'' = F_x
exactly (gravity, the vertical magnet and wheel forces have no x component), so the C.G. moves
at exactly v(t) from x_cg'(0) = v(0): x is prescribed, not tracked. The propulsion force of the
record is that net force plus what it balances, F_p = m a(t) - F_drag - F_roll (the magnetic
drag and the wheels' rolling resistance, both < 0 moving forward), as in the constant-speed
model where propulsion balances drag and x is free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maglev_drake.config import PROFILE_RAMP_S, Config, ConfigError, check_profile_points


@dataclass(frozen=True)
class SpeedProfile:
    """Piecewise-linear v(t) through ``t`` (s, strictly increasing from 0) and ``v`` (m/s)."""

    t: tuple[float, ...]
    v: tuple[float, ...]

    @classmethod
    def from_points(cls, key: str, points, cfg: Config) -> "SpeedProfile":
        """Checked breakpoints ``[(t, v), ...]``; :class:`ConfigError` naming ``key``."""
        return cls(*check_profile_points(key, points, cfg))

    @classmethod
    def parse(cls, key: str, text: str, cfg: Config) -> "SpeedProfile":
        """The CLI form ``T:V,T:V,...``."""
        try:
            pts = [tuple(float(x) for x in item.split(":")) for item in str(text).split(",")]
        except ValueError:
            raise ConfigError(key, text, "must be T:V,T:V,... (s and m/s), e.g. "
                                         "0:0,6:14,14:14,20:0") from None
        if any(len(p) != 2 for p in pts):
            raise ConfigError(key, text, "must be T:V,T:V,... (s and m/s), e.g. 0:0,6:14,14:14,20:0")
        return cls.from_points(key, pts, cfg)

    @classmethod
    def constant(cls, v: float, duration: float) -> "SpeedProfile":
        return cls((0.0, float(duration)), (float(v), float(v)))

    @property
    def v_max(self) -> float:
        return max(self.v)

    def _slopes(self):
        tt, vv = np.asarray(self.t), np.asarray(self.v)
        return tt, np.append(np.diff(vv) / np.diff(tt), 0.0)

    def _corners(self):
        """Breakpoints after t = 0 and the acceleration's jump at each."""
        tt, slope = self._slopes()
        return tt[1:], np.diff(slope)

    def speed(self, t):
        """v(t) (m/s) of the smoothed profile: the piecewise-linear v plus, at each corner
        t_b, Delta a ((tau + w/2)^2 / 2w - max(tau, 0)) for |tau| = |t - t_b| < w/2."""
        t = np.asarray(t, float)
        v = np.interp(t, self.t, self.v)
        w = PROFILE_RAMP_S
        for tb, da in zip(*self._corners()):
            tau = t - tb
            inside = np.abs(tau) < 0.5 * w
            v = v + np.where(inside, da * ((tau + 0.5 * w) ** 2 / (2 * w) - np.maximum(tau, 0.0)),
                             0.0)
        return v

    def acceleration(self, t):
        """a(t) (m/s^2) of the smoothed profile: each jump a linear ramp over PROFILE_RAMP_S."""
        t = np.asarray(t, float)
        tt, slope = self._slopes()
        a = np.full(t.shape, slope[0])
        for tb, da in zip(*self._corners()):
            a = a + da * np.clip((t - tb) / PROFILE_RAMP_S + 0.5, 0.0, 1.0)
        return a

    def distance(self, t):
        """s(t) = int_0^t v (m) of the piecewise-linear profile."""
        tt, vv = np.asarray(self.t), np.asarray(self.v)
        _, slope = self._slopes()
        seg = np.concatenate([[0.0], np.cumsum(0.5 * (vv[1:] + vv[:-1]) * np.diff(tt))])
        t = np.asarray(t, float)
        i = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 1)
        dt = t - tt[i]
        return seg[i] + vv[i] * dt + 0.5 * slope[i] * dt * dt

    def force_knots(self, mass: float, duration: float):
        """(times, forces) of the feed-forward force m a(t) on [0, duration], exact under a
        first-order hold: the ends of every ramp, and the interval's ends."""
        tb, _ = self._corners()
        half = 0.5 * PROFILE_RAMP_S
        knots = np.concatenate([[0.0], tb - half, tb + half, [duration]])
        knots = np.unique(np.clip(knots, 0.0, duration))
        return knots, mass * self.acceleration(knots)
