"""Simulated sensors in the loop: gap sensors and accelerometers at the sensed points, sampled
with a zero-order hold and white noise (``control.sensors = "simulated"``, issue 26 item 2).

Sensed points (:meth:`ControlLaw.sensor_rows`' rows R, in that order): ``scm`` each SCM centre
of the rigid body (:class:`ScmPoints`); ``bogie`` each bogie centre, then each bogie's
attachment point on the car body (:class:`BogiePoints`). One gap sensor and one accelerometer
per point (the planar model's two sides share them, as they share the actuator command).

Readings, paper axes (z DOWN), at the sample instants t_k = k T, T = 1 / ``control.sample_rate``:

    y_k = h(t_k) + sigma_z n_k,      a_k = h''(t_k) + sigma_a m_k,

h the point's height (a gap sensor reads its height above the guideway; the constant between
both is left out), sigma_z = ``control.gap_noise`` (m), sigma_a = ``control.accel_noise``
(m/s^2) per sample, n_k, m_k independent standard normals. The readings are held until the
next sample (zero-order hold: a Drake periodic discrete update of period T, offset 0, and
the same sample k = 0 at the Simulator's initialization, so that the held value is defined
before the first step; the output is the discrete state, so it has no feed-through and closes
no algebraic loop).

Heights and rates (exact, Drake axes, theta the body's pitch, z up; paper = -Drake):
rigid, SCM at body X_k: z_k = z - X_k sin(theta) (:func:`~maglev_drake.dynamics.frames.scm_heights`),
z_k'' = z'' - X_k (cos(theta) theta'' - sin(theta) theta'^2); suspended, attachment point
(X_b, 0) of bogie b: z_a = z - X_b sin(theta), z_a'' as the SCM's; its bogie centre on the
slider s_b (along the body's z): z_b = z_a + s_b cos(theta),

    z_b'' = z_a'' + s_b'' cos(theta) - 2 s_b' sin(theta) theta' - s_b (cos(theta) theta'^2
            + sin(theta) theta'').

The accelerations come from the plant's ``generalized_acceleration`` output port (v' of the
plant's forward dynamics with every applied force, evaluated at the sample instant; for these
joint chains q' = v), not from differentiating the state: exact, no differentiation step, at
the cost of one evaluation of the forces per sample.

Noise stream (reproducible): sample k's 2 m normals (gap noises, then accelerations) are row
k mod B of the block b = k // B (B = 1024) drawn by numpy's PCG64 from
``SeedSequence([control.seed, b])`` (:class:`NoiseStream`): a function of (seed, k) alone,
whatever the number or order of the update's evaluations. Same seed, same run bit for bit.

The inverse, estimated point heights and rates -> a plant state (:meth:`ScmPoints.state`,
:meth:`BogiePoints.state`): least squares over the rows (R^+): rigid (z, sin(theta)) and
(z', cos(theta) theta') from rows [1, -X_k]; suspended the body's from the attachment points,
then s_b = (z_b - z_a) / cos(theta), s_b' = (z_b' - z_a' + s_b sin(theta) theta') / cos(theta);
a bogie's own pitch is not sensed (the minimum-norm R^+: 0). x and x' are passed through
from the plant (the line's speed measurement is not modelled). Exact heights give back the
plant state to round-off.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem_

from maglev_drake.config import Config, ConfigError
from maglev_drake.dynamics.control_law import actuator_site
from maglev_drake.dynamics.frames import z_paper
from maglev_drake.dynamics.vehicle import paper_state

BLOCK = 1024


class NoiseStream:
    """Standard normals of sample k, (width,), a function of (seed, k) (module docstring)."""

    def __init__(self, seed: int, width: int):
        self.seed, self.width, self._block, self._rows = int(seed), int(width), None, None

    def __call__(self, k: int) -> np.ndarray:
        b = k // BLOCK
        if b != self._block:
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([self.seed, b])))
            self._block, self._rows = b, rng.standard_normal((BLOCK, self.width))
        return self._rows[k % BLOCK]


def _fit(X: np.ndarray):
    """Pseudo-inverse of the rows [1, -X] (2, len(X)): heights -> (z, sin(theta))."""
    return np.linalg.pinv(np.column_stack([np.ones(len(X)), -X]))


class ScmPoints:
    """The SCMs of the rigid 3-DOF body as sensed points (module docstring)."""

    def __init__(self, scm_x):
        self.X = np.asarray(scm_x, float)
        self.n = len(self.X)
        self._pinv = _fit(self.X)

    def motion(self, state, vdot):
        """(h, h', h'') paper (down +) of each point at plant state ``state``, v' ``vdot``."""
        th, thd = state[2], state[5]
        c, s = np.cos(th), np.sin(th)
        h = z_paper(state[1] - self.X * s)
        hd = z_paper(state[4] - self.X * c * thd)
        hdd = z_paper(vdot[1] - self.X * (c * vdot[2] - s * thd * thd))
        return h, hd, hdd

    def state(self, h, hd, plant_state) -> np.ndarray:
        """The plant state of the points' heights ``h`` and rates ``hd`` (paper), x and x' of
        ``plant_state``."""
        z, sp = self._pinv @ np.asarray(h)
        zd, cpd = self._pinv @ np.asarray(hd)
        pitch = np.arcsin(sp)
        return paper_state(3, z, pitch, plant_state[0], plant_state[3], zd, cpd / np.cos(pitch))


class BogiePoints:
    """The suspended vehicle's bogie centres, then their attachment points on the body, as
    sensed points (module docstring). ``kin``: the bound
    :class:`~maglev_drake.dynamics.suspended_plant.SuspendedKinematics` of the bogie centres
    (its ``xb``, ``iz``, ``nq``)."""

    def __init__(self, kin):
        self.X, self.iz, self.nq = np.asarray(kin.xb, float), list(kin.iz), kin.nq
        if len(self.X) < 2:
            raise ConfigError("control.sensors", "simulated",
                              "sensing the body's pitch needs at least 2 bogies")
        self.n = 2 * len(self.X)
        self._pinv = _fit(self.X)

    def motion(self, state, vdot):
        """(h, h', h'') paper (down +): bogie centres, then attachment points."""
        q, v = np.asarray(state[:self.nq]), np.asarray(state[self.nq:])
        th, thd, thdd = q[2], v[2], vdot[2]
        c, s = np.cos(th), np.sin(th)
        sb, sbd, sbdd = q[self.iz], v[self.iz], np.asarray(vdot)[self.iz]
        za = q[1] - self.X * s
        zad = v[1] - self.X * c * thd
        zadd = vdot[1] - self.X * (c * thdd - s * thd * thd)
        zb, zbd = za + sb * c, zad + sbd * c - sb * s * thd
        zbdd = zadd + sbdd * c - 2 * sbd * s * thd - sb * (c * thd * thd + s * thdd)
        return tuple(z_paper(np.concatenate(p)) for p in ((zb, za), (zbd, zad), (zbdd, zadd)))

    def state(self, h, hd, plant_state) -> np.ndarray:
        """The plant state of the points' heights ``h`` and rates ``hd`` (paper); x, x' of
        ``plant_state``, the bogies' own pitch 0 (not sensed)."""
        nb = len(self.X)
        zb, za = z_paper(np.asarray(h[:nb])), z_paper(np.asarray(h[nb:]))
        zbd, zad = z_paper(np.asarray(hd[:nb])), z_paper(np.asarray(hd[nb:]))
        z, s = self._pinv @ za
        zd, cthd = self._pinv @ zad
        th = np.arcsin(s)
        c, thd = np.cos(th), cthd / np.cos(th)
        out = np.zeros(2 * self.nq)
        out[[0, 1, 2]] = plant_state[0], z, th
        out[[self.nq, self.nq + 1, self.nq + 2]] = plant_state[self.nq], zd, thd
        sb = (zb - za) / c
        out[self.iz] = sb
        out[[self.nq + i for i in self.iz]] = (zbd - zad + sb * s * thd) / c
        return out


def sensed_points(cfg: Config, controller):
    """The sensed points of the actuators' site: :class:`ScmPoints` (``scm``, the rigid body)
    or :class:`BogiePoints` (``bogie``, on ``controller``'s bound ``kin``)."""
    if actuator_site(cfg) == "bogie":
        return BogiePoints(controller.kin)
    return ScmPoints(cfg.vehicle.scm_x)


class SensorSystem(LeafSystem_[float]):
    """Sampled, noisy gap and acceleration readings of the sensed points (module docstring).

    Inputs ``vehicle_state`` (the plant's state) and ``generalized_acceleration`` (its v');
    output ``samples`` (2 m: the m held gap readings, m, then the m accelerations, m/s^2,
    paper axes). Scalar type float.

    Parameters
    ----------
    cfg : Config
        ``control.sample_rate``, ``gap_noise``, ``accel_noise``, ``seed``.
    points : ScmPoints or BogiePoints
    n_state : int
        Size of the plant's state (its v' has n_state / 2 entries).
    """

    def __init__(self, cfg: Config, points, n_state: int):
        super().__init__()
        c, m = cfg.control, points.n
        self.points, self.period = points, 1.0 / c.sample_rate
        self.sigma = np.concatenate([np.full(m, c.gap_noise), np.full(m, c.accel_noise)])
        self.noise = NoiseStream(c.seed, 2 * m)
        self.DeclareVectorInputPort("vehicle_state", n_state)
        self.DeclareVectorInputPort("generalized_acceleration", n_state // 2)
        held = self.DeclareDiscreteState(2 * m)
        self.DeclareStateOutputPort("samples", held)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._sample)
        self.DeclareInitializationDiscreteUpdateEvent(self._sample)

    def truth(self, context) -> np.ndarray:
        """The noise-free readings (h, h'') of the plant at ``context``'s time."""
        h, _, hdd = self.points.motion(self.get_input_port(0).Eval(context),
                                       self.get_input_port(1).Eval(context))
        return np.concatenate([h, hdd])

    def _sample(self, context, discrete_state):
        k = int(round(context.get_time() / self.period))
        discrete_state.get_mutable_vector().SetFromVector(
            self.truth(context) + self.sigma * self.noise(k))
