"""The whole run on the test line: the landing wheels and the speed profile in a coupled run's
record, and what the run reports (lift-off, landing, contact, excursions, energy balance).

Record (added to :func:`maglev_drake.studies.simulate.simulate`'s coupled record, all samples
at once, from the same resampled plant states):

* ``wheel_force`` (N, upward, all wheels of both sides) and ``wheel_power`` (W, what the wheels
  take from the body's heave and pitch: 2 sum_w N_w d'_w), from
  :mod:`maglev_drake.dynamics.landing_wheels`; their generalized force joins the magnets' in the
  exact accelerations;
* ``x`` (m) and ``v`` (m/s, the body's x_dot), ``z_dot`` (m/s), ``pitch_dot`` (rad/s), ``magnetic_energy``
  (J, 1/2 L sum i^2 of both sides);
* with a speed profile: ``propulsion_force`` F_p = m a(t) - F_drag - F_roll (N) and
  ``propulsion_power`` F_p x_dot (W), ``rolling_force`` F_roll (N, < 0), the feed-forward m a(t)
  entering the accelerations (:mod:`maglev_drake.speed_profile`).

Energy balance of a dof=3 run (:func:`energy_balance`), each term integrated over the record
(trapezoid at the sample rate):

    W_prop = Delta(KE + PE) + E_joule + Delta E_mag + W_wheels + W_roll + W_drag,x

with KE = 1/2 m |v_cg|^2 + 1/2 J_yy pitch_dot^2, PE = m g (height of the C.G.), E_joule = int
sum R i^2, E_mag = 1/2 L sum i^2, W_wheels = int wheel_power (the tyres' spring energy and
damping loss) and W_roll = -int F_roll x_dot. Neglected: int sum_k F_x,k (x_dot - x_dot_k),
the drag's power at the SCMs' own x velocity (x_dot_k = x_dot - X_k sin(pitch) pitch_dot) against
the body's, at which the propulsion's is taken (mrad pitch: ~1e-5 of the drag's work). The
residual relative to W_prop is reported.

The suspended vehicle (:mod:`maglev_drake.studies.suspended_run`) adds the springs' energy and
the dampers' loss, and takes KE and PE of body and bogies from its plant (its record's
``kinetic_energy``, ``potential_energy``):

    W_prop = Delta(KE + PE) + E_joule + Delta E_mag + W_wheels + W_roll + Delta E_springs
             + int sum_b c s_b'^2,

the wheels then under the bogies (W_wheels at the wheel points on the bogie frames).
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.landing_wheels import (rolling_force, wheel_generalized_force3,
                                                 wheel_loads, wheel_parameters, wheel_power,
                                                 wheel_rates)
from maglev_drake.dynamics.vehicle import paper_kinematics


def with_wheels_and_profile(record, cfg: Config, dof: int, profile=None):
    """Wrap a coupled run's recorder ``record(t, ps, t_log, x_log, xd_log) -> (f, tau,
    extra)`` so that its generalized force includes the wheels' (and the profile's
    feed-forward) and its extra variables those of the module docstring."""
    p = wheel_parameters(cfg)
    mass = cfg.vehicle.mass

    def wrapped(t, ps, *steps):
        f, tau, extra = record(t, ps, *steps)
        kin = paper_kinematics(ps, dof)
        loads = wheel_loads(p, kin.z, kin.pitch, kin.z_dot, kin.pitch_dot)
        if dof == 3:
            tau_w = wheel_generalized_force3(p, loads, np.asarray(kin.pitch))
        else:
            from maglev_drake.dynamics.systems.coil_current_system import fast_generalized_force

            tau_w = np.array([fast_generalized_force(-loads[i], p.x.tolist(), float(kin.pitch[i]),
                                                     dof, float(kin.yaw[i]))
                              for i in range(len(t))])
        tau = tau + tau_w
        x_dot = np.asarray(kin.x_dot, float)
        extra.update(x=np.asarray(kin.x, float), v=x_dot, z_dot=np.asarray(kin.z_dot, float),
                     pitch_dot=np.asarray(kin.pitch_dot, float), wheel_force=2.0 * loads.sum(axis=1), wheel_power=wheel_power(
            loads, wheel_rates(p, kin.z_dot, kin.pitch, kin.pitch_dot)))
        if profile is not None:
            f_net = mass * profile.acceleration(t)
            tau[:, 0 if dof == 3 else 3] += f_net
            roll = rolling_force(p, loads, x_dot)
            fp = f_net - extra["drag"] - roll
            extra.update(rolling_force=roll, propulsion_force=fp, propulsion_power=fp * x_dot)
        return f, tau, extra

    return wrapped


UNITS = {"x": "m", "v": "m/s", "z_dot": "m/s", "pitch_dot": "rad/s", "wheel_force": "N", "wheel_power": "W", "magnetic_energy": "J",
         "propulsion_force": "N", "propulsion_power": "W", "rolling_force": "N"}


def contact_intervals(t, wheel_force):
    """The intervals of the samples with a wheel load.

    Parameters
    ----------
    t : array_like
        Sample times, s.
    wheel_force : array_like
        Total wheel load per sample, N (> 0: in contact).

    Returns
    -------
    list of [float, float]
        ``[[t_start, t_end], ...]`` (s), first and last sample of each contact.

    Examples
    --------
    >>> contact_intervals([0.0, 0.1, 0.2, 0.3, 0.4], [5.0, 0.0, 0.0, 2.0, 3.0])
    [[0.0, 0.0], [0.3, 0.4]]
    """
    on = np.asarray(wheel_force) > 0
    if not on.any():
        return []
    edges = np.flatnonzero(np.diff(on.astype(int)))
    starts = ([0] if on[0] else []) + [e + 1 for e in edges if not on[e]]
    ends = [e for e in edges if on[e]] + ([len(on) - 1] if on[-1] else [])
    return [[float(t[a]), float(t[b])] for a, b in zip(starts, ends)]


def _event(ds, t_s):
    if t_s is None:
        return None
    i = int(np.searchsorted(ds.time.values, t_s))
    return {"t_s": float(t_s), "v_mps": float(ds["v"].values[min(i, ds.time.size - 1)])}


def contact_summary(ds) -> dict:
    """Lift-off, landing, contact intervals, peak wheel force, time on the wheels and the
    largest heave and pitch excursion while levitated, from a record with ``wheel_force``.

    Lift-off: the end of the contact that began at t = 0 (a start on the wheels), when the
    record goes on without a load; landing: the start of the contact the record ends in (the
    vehicle at rest on its wheels, or rolling on them), after the body was levitated; touchdowns
    between them (a bounce, a growing oscillation reaching the wheels) are counted, the first
    one given as ``first_touchdown``. Each event is ``{"t_s", "v_mps"}`` or None."""
    t = ds.time.values
    fw = ds["wheel_force"].values
    iv = contact_intervals(t, fw)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    started_on = bool(iv) and iv[0][0] == t[0]
    liftoff = iv[0][1] if started_on and iv[0][1] < t[-1] else None
    later = [a for a, _ in iv if a > t[0] and (liftoff is None or a > liftoff)]
    if started_on and liftoff is None:
        later = []
    landing = later[-1] if later and iv[-1][1] == t[-1] else None
    free = fw <= 0
    out = {"liftoff": _event(ds, liftoff), "landing": _event(ds, landing),
           "first_touchdown": _event(ds, later[0] if later else None),
           "contact_intervals": iv, "touchdowns": len(later),
           "peak_wheel_force_n": float(fw.max()) if fw.size else 0.0,
           "time_on_wheels_s": float(np.count_nonzero(~free) * dt),
           "levitated": None}
    if free.any():
        z, p = ds["z"].values[free], ds["pitch"].values[free]
        out["levitated"] = {"time_s": float(np.count_nonzero(free) * dt),
                            "z_min_m": float(z.min()), "z_max_m": float(z.max()),
                            "pitch_min_rad": float(p.min()), "pitch_max_rad": float(p.max())}
    return out


def _trapz(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def _mechanical_energy(ds, cfg: Config):
    """(KE, PE of gravity) (J) per sample: the record's own (the suspended vehicle's body and
    bogies, from its plant) or the rigid body's closed form of the module docstring."""
    if "kinetic_energy" in ds:
        return ds["kinetic_energy"].values, ds["potential_energy"].values
    veh = cfg.vehicle
    m, J, g = veh.mass, veh.inertia[1], veh.gravity
    z, th = ds["z"].values, ds["pitch"].values
    xd, zd, thd = ds["v"].values, ds["z_dot"].values, ds["pitch_dot"].values
    c = veh.cg_z                          # C.G. at body (0, 0, cg_z), paper axes
    # paper axes: C.G. at (x + c sin(th), z + c cos(th)) (nose-up pitch, z down)
    vx = xd + c * np.cos(th) * thd
    vz = zd - c * np.sin(th) * thd
    ke = 0.5 * m * (vx ** 2 + vz ** 2) + 0.5 * J * thd ** 2
    pe = -m * g * (z + c * np.cos(th))    # height = -(paper z of the C.G.)
    return ke, pe


def energy_balance(ds, cfg: Config) -> dict | None:
    """Terms of the energy balance (J) of a dof=3 profile run (module docstring) and its
    residual ``residual_rel`` = (W_prop - sum of the others) / |W_prop|; None without a
    propulsion record or for dof=6."""
    if "propulsion_power" not in ds or int(ds.attrs.get("dof", 3)) != 3 or ds.time.size < 2:
        return None
    t = ds.time.values
    xd = ds["v"].values
    ke, pe = _mechanical_energy(ds, cfg)
    terms = {"propulsion_work_j": _trapz(ds["propulsion_power"].values, t),
             "delta_kinetic_j": float(ke[-1] - ke[0]), "delta_potential_j": float(pe[-1] - pe[0]),
             "joule_j": _trapz(ds["joule_power"].values, t),
             "delta_magnetic_j": float(ds["magnetic_energy"].values[-1]
                                       - ds["magnetic_energy"].values[0]),
             "wheels_j": _trapz(ds["wheel_power"].values, t),
             "rolling_j": _trapz(-ds["rolling_force"].values * xd, t)}
    if "spring_energy" in ds:              # the suspended vehicle (studies/suspended_run.py)
        terms["delta_springs_j"] = float(ds["spring_energy"].values[-1]
                                         - ds["spring_energy"].values[0])
        terms["dampers_j"] = _trapz(ds["suspension_damper_power"].values.sum(axis=1), t)
    if "control_power" in ds:              # the actuators' work (studies/control_run.py)
        terms["control_absorbed_j"] = -_trapz(ds["control_power"].values, t)
    rest = sum(v for k, v in terms.items() if k != "propulsion_work_j")
    w = terms["propulsion_work_j"]
    terms["residual_rel"] = float((w - rest) / abs(w)) if w else None
    return terms
