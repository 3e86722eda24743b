"""The force noise the sensors' noise puts on the actuators through the estimator and the
actuator's lag (numpy; the loop: :mod:`maglev_drake.dynamics.control_law`, the systems in
time: :mod:`maglev_drake.dynamics.systems.estimator_system`).

Per actuator and side: the controller reads
the state R^+ p_hat of the m sensed points' estimates, so its command noise is
-(S R^+) e_w (S the law's velocity rows, e_w the m independent velocity errors), and the
actuator's lag T (:meth:`ControlLaw.lag`) filters it:

    rms_k = ||(S R^+)_k|| sqrt(Var(g)),   g' = (e_w - g) / T,

Var(g) from the Lyapunov equation of (e_p, e_w, g) driven by the white gap and acceleration
noises (densities r, q; Var(e_w) is control_law's P_vv). Rows linearised at zero pitch, paper
coordinates: rigid (z, gamma), SCM k: [1, -X_k], S = c_s R; suspended (z, gamma, d_b): bogie
centre z - X_b gamma + d_b, attachment point z - X_b gamma, S = c_g e_b - c_s a_b. With R^+
the noise is below control_law's c sqrt(P_vv) (no projection, no lag): for the SCMs
||(S R^+)_k|| = c_s sqrt(H_kk), H = R R^+ the rows' hat matrix (0.79 c_s and 0.62 c_s at
the reference's outer and inner SCMs); for two bogies R^+ is exact and the gain is
sqrt(c_s^2 + c_g^2), control_law's. The lag takes ~12 % of the variance (~6 % of the rms)
at the reference (w_o T = 0.17). Tested against the Drake systems in time
(``tests/test_control_sensors.py``).
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config, bogie_centres
from maglev_drake.dynamics.control_law import ControlLaw, actuator_site


def noise_gains(cfg: Config) -> np.ndarray:
    """||(S R^+)_k|| (N s/m) per actuator (module docstring)."""
    c = cfg.control
    if actuator_site(cfg) == "scm":
        X = np.asarray(cfg.vehicle.scm_x, float)
        R = np.column_stack([np.ones(len(X)), -X])
        S = c.sky_gain * R
    else:
        X = bogie_centres(cfg)
        att = np.column_stack([np.ones(len(X)), -X, np.zeros((len(X), len(X)))])
        centre = att + np.hstack([np.zeros((len(X), 2)), np.eye(len(X))])
        R, S = np.vstack([centre, att]), c.ground_gain * centre - c.sky_gain * att
    return np.linalg.norm(S @ np.linalg.pinv(R), axis=1)


def lagged_velocity_variance(law: ControlLaw) -> float:
    """Var(g) (m^2/s^2) of the velocity error through the actuator's lag (module docstring)."""
    from scipy.linalg import solve_continuous_lyapunov   # ~0.1 s: only for a controlled run

    l1, l2, _ = law.kalman()
    T = law.lag
    A = np.array([[-l1, 1.0, 0.0], [-l2, 0.0, 0.0], [0.0, 1.0 / T, -1.0 / T]])
    B = np.array([[l1, 0.0], [l2, 1.0], [0.0, 0.0]])
    cov = solve_continuous_lyapunov(A, -B @ np.diag([law.r, law.q]) @ B.T)
    return float(cov[2, 2])


def force_noise(cfg: Config) -> np.ndarray:
    """rms force noise (N) per actuator and side (module docstring)."""
    return noise_gains(cfg) * math.sqrt(lagged_velocity_variance(ControlLaw(cfg)))
