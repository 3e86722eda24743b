"""Active damping as a linear control law: actuator rows, velocity rows and the loop's
frequency response, in numpy (no Drake), for every route (DESIGN.md §13).

Paper axes (z DOWN, pitch nose-up positive); forces per side, positive down; the planar model
doubles them (both sides alike). Generalized coordinates q are the route's (rigid: (z, gamma);
suspended: :class:`maglev_drake.dynamics.suspension.SuspendedVehicle`'s).

Actuators (``control.where``; ``auto`` = ``bogie`` on the suspended vehicle, else ``scm``):

* ``scm``: a damper-coil force f_k on SCM k (world vertical, on whatever carries the SCM):
  action rows A = B_z (generalized force Q = 2 A^T f), law f_k = -c_s z_dot_k (skyhook on the
  SCM's absolute velocity), velocity rows S = c_s B_z.
* ``bogie``: a force u_b between bogie b and the body, +u_b on the bogie and -u_b on the body
  at the bogie's attachment point (equal and opposite): A = g_b = d d_b / dq, the suspension's
  spring row (d_b = z_b - z_att,b); law u_b = c_s z_dot_att,b - c_g z_dot_b (skyhook on the
  body, "groundhook" on the bogie), S = c_g e_b - c_s a_b with e_b, a_b the rows of z_b and
  z_att,b. Equal gains c_s = c_g = c give u_b = -c d_dot_b: the passive damper c_z.

The loop from the true velocity to the actuator force, per actuator:

    u(Omega) = -G(Omega) (S q_dot),   G(Omega) = E(Omega) exp(-i Omega tau) / (1 + i Omega / w_a)

with w_a = 2 pi ``bandwidth_hz`` (first-order actuator), tau = ``delay`` + 1 / (2
``sample_rate``) (transport delay plus the zero-order hold's half sample) and E the estimator.
Estimator: per actuator a steady-state Kalman filter of the double integrator p'' = a from
the accelerometer (input, white noise of density q = sigma_a^2 / f_s) and the gap (measurement,
density r = sigma_z^2 / f_s): gains l1 = sqrt(2) w_o, l2 = w_o^2, w_o = (q / r)^(1/4). Its error
e = (p_hat - p, v_hat - v) obeys e' = [[-l1, 1], [-l2, 0]] e + noise, independent of the motion,
so E = 1: the sensors' noise adds a force noise (at most c sqrt(P_vv), P the filter's steady
covariance; through the state estimate's R^+ and the lag less:
:mod:`maglev_drake.dynamics.estimator_noise`) but does not move the modes. In time, with
``sensors = "simulated"``, sensors and filters are Drake systems
(:mod:`maglev_drake.dynamics.systems.sensor_system`, ``estimator_system``). The closed loop adds to the route's dynamic stiffness
(K = -dQ/dq convention, motion ~ exp(i Omega t))

    K_c(Omega) = 2 i Omega G(Omega) A^T S,

which for ``scm`` with G = 1 is the ideal skyhook's i Omega c on H's diagonal. In time
(:mod:`maglev_drake.dynamics.systems.control_system`) the coupled run's fixed 5 ms step can
resolve neither tau (2.5 ms) nor a Pade pole 2 / tau, so the actuator lag and the delay are one
first-order lag of time constant T = 1 / w_a + tau (:meth:`ControlLaw.lumped_response`, their
first-order Taylor expansion; at the reference values its phase is within 2e-4 rad and its gain
within 0.3 % of G's at 2 Hz, 5.5e-3 rad and 2.2 % at 6 Hz), and the command is clipped to +-``force_limit`` before the
lag, so the actuator force never exceeds it. Force limit, noise and saturation are outside
the linear modes.

``kind = "lqg"``: an LQR designed at each speed's trim on the
LTI plant M q'' + C_0 q' + K_0 q = 2 A^T u (the magnets' K(Omega) frozen at the slowest
quasi-static mode Omega_r: K_0 = Re K(Omega_r), C_0 = Im K(Omega_r) / Omega_r), cost
int (S q_dot)^T (S q_dot) + u^T u (the skyhook's velocities with its gains as weights), gain
[P, D] = B^T X of the continuous Riccati solution X; gain scheduling by the measured speed:
the designs on a speed grid, interpolated linearly in v, in both routes
(:mod:`maglev_drake.dynamics.gain_schedule`; in time
:mod:`maglev_drake.dynamics.systems.lqg_system`, with the same lag and clip). Estimator: the state from the sensed
points' positions and velocities (rows R: ``scm`` the SCMs, ``bogie`` each bogie centre and
its attachment point; rank n, else refused), each from the Kalman filter above, so again E = 1
(separation: the estimator's error does not move the modes) and u = -(P R^+) y - (D R^+) y_dot.
The loop adds

    K_c(Omega) = 2 G(Omega) A^T (P + i Omega D),

evaluated with the full K(Omega) of the route: the design's LTI model is checked on the model
it simplifies.
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config, ConfigError


def actuator_site(cfg: Config) -> str:
    """``scm`` or ``bogie``: where the actuators act (``control.where``, ``auto`` resolved)."""
    where = cfg.control.where
    if where == "auto":
        return "bogie" if cfg.suspension.enabled else "scm"
    return where


class ControlLaw:
    """The linear loop of ``cfg.control`` (module docstring)."""

    def __init__(self, cfg: Config):
        c = cfg.control
        self.site, self.kind = actuator_site(cfg), c.kind
        self.sky, self.ground = c.sky_gain, c.ground_gain
        self.limit = c.force_limit
        self.w_a = 2 * math.pi * c.bandwidth_hz
        self.tau = c.delay + 0.5 / c.sample_rate
        self.hold = 0.5 / c.sample_rate if c.sensors == "simulated" else 0.0
        self.q, self.r = c.accel_noise ** 2 / c.sample_rate, c.gap_noise ** 2 / c.sample_rate

    def response(self, omega: complex) -> complex:
        """G(Omega): actuator lag and exact delay (the estimator's E = 1)."""
        return np.exp(-1j * omega * self.tau) / (1 + 1j * omega / self.w_a)

    @property
    def lag(self) -> float:
        """T = 1 / w_a + tau (s): the Drake system's one lag (module docstring); with
        ``control.sensors = "simulated"`` the diagram holds the samples itself, so T leaves
        out the hold's half sample."""
        return 1.0 / self.w_a + self.tau - self.hold

    def lumped_response(self, omega: complex) -> complex:
        """1 / (1 + i Omega T): the loop of the Drake system (module docstring)."""
        return 1.0 / (1 + 1j * omega * self.lag)

    def kalman(self):
        """(l1, l2, P_vv): the steady Kalman gains and velocity-error variance (m^2/s^2) of the
        module docstring's filter, P_vv = sqrt(2) q^(3/4) r^(1/4)."""
        w_o = (self.q / self.r) ** 0.25
        return math.sqrt(2) * w_o, w_o ** 2, math.sqrt(2) * self.q ** 0.75 * self.r ** 0.25

    def covariance(self) -> np.ndarray:
        """The filter's steady error covariance [[P_pp, P_pv], [P_pv, P_vv]] (m^2, m^2/s,
        m^2/s^2): P_pp = sqrt(2) q^(1/4) r^(3/4), P_pv = sqrt(q r) (l1 = P_pp / r, l2 = P_pv / r)
        and :meth:`kalman`'s P_vv."""
        p_pp, p_pv = math.sqrt(2) * self.q ** 0.25 * self.r ** 0.75, math.sqrt(self.q * self.r)
        return np.array([[p_pp, p_pv], [p_pv, self.kalman()[2]]])

    def lqg_noise(self, P: np.ndarray, D: np.ndarray, R: np.ndarray) -> np.ndarray:
        """rms force noise (N) per actuator of the LQG's u = -(P R^+) y_hat - (D R^+) y_dot_hat:
        every sensed point's filter error independent, of :meth:`covariance` C, so var u_i =
        sum_j (a_ij^2 C_pp + 2 a_ij b_ij C_pv + b_ij^2 C_vv), a = P R^+, b = D R^+."""
        Rp = np.linalg.pinv(R)
        a, b, C = P @ Rp, D @ Rp, self.covariance()
        return np.sqrt((a * a * C[0, 0] + 2 * a * b * C[0, 1] + b * b * C[1, 1]).sum(axis=1))

    def rows(self, Bz: np.ndarray, sv=None, q=None):
        """(A, S), (n_act, n) each: the action and velocity rows over the route's coordinates.
        ``Bz`` the SCM heave rows; ``sv``, ``q`` the suspended vehicle and its trim (bogie)."""
        if self.site == "scm":
            return Bz, self.sky * Bz
        R = self.sensor_rows(Bz, sv, q)
        E, att = R[:sv.n_bogie], R[sv.n_bogie:]
        return E - att, self.ground * E - self.sky * att

    def stiffness(self, A: np.ndarray, S: np.ndarray, omega: complex) -> np.ndarray:
        """K_c(Omega) = 2 i Omega G(Omega) A^T S (n, n), both sides."""
        return 2j * omega * self.response(omega) * (A.T @ S)

    def sensor_rows(self, Bz: np.ndarray, sv=None, q=None) -> np.ndarray:
        """R (n_sensor, n): the sensed points' heights per unit q (``scm``: the SCMs; ``bogie``:
        each bogie centre and its attachment point on the body)."""
        if self.site == "scm":
            return Bz
        G, _ = sv._spring_rows(q)
        E = np.zeros_like(G)
        E[np.arange(sv.n_bogie), sv.iz] = 1.0
        return np.vstack([E, E - G])

    def lqr_gains(self, Kfun, M: np.ndarray, A: np.ndarray, S: np.ndarray, R: np.ndarray):
        """(P, D), (n_act, n) each: the LQR u = -P q - D q_dot of the LTI plant of the module
        docstring's ``lqg`` (K(Omega) frozen at the slowest quasi-static mode Omega_r:
        K_0 = Re K(Omega_r), C_0 = Im K(Omega_r) / Omega_r), cost the skyhook's velocities
        (S q_dot)^T (S q_dot) + u^T u. ``R``: the sensor rows, of rank n (else ConfigError)."""
        n = M.shape[0]
        rank = np.linalg.matrix_rank(R)
        if rank < n:
            raise ConfigError("control.kind", "lqg",
                              f"its estimator needs sensors observing all {n} coordinates (the "
                              f"actuators' observe {rank}); use control.kind = \"skyhook\"")
        lam = np.linalg.eigvals(np.linalg.solve(M, Kfun(0.0).real)).real
        w_r = math.sqrt(lam[lam > 0].min())
        K = Kfun(w_r)
        Minv = np.linalg.inv(M)
        Ass = np.block([[np.zeros((n, n)), np.eye(n)],
                        [-Minv @ K.real, -Minv @ K.imag / w_r]])
        B = np.vstack([np.zeros((n, len(A))), 2 * Minv @ A.T])
        import scipy.linalg   # the LQR design only (~0.1 s to import)

        Q = scipy.linalg.block_diag(np.zeros((n, n)), S.T @ S)
        X = scipy.linalg.solve_continuous_are(Ass, B, Q, np.eye(len(A)))
        gain = B.T @ X
        return gain[:, :n], gain[:, n:]

    def lqr_stiffness(self, A: np.ndarray, P: np.ndarray, D: np.ndarray,
                      omega: complex) -> np.ndarray:
        """K_c(Omega) = 2 G(Omega) A^T (P + i Omega D) (n, n) of the LQG loop, both sides."""
        return 2 * self.response(omega) * (A.T @ (P + 1j * omega * D))
