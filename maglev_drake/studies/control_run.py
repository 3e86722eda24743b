"""The controller of ``[control]`` in a coupled run's record and report (the run loop's record
and judge steps; the system: :mod:`maglev_drake.dynamics.systems.control_system`).

Record, all samples at once from the step log (the actuator forces f_k are diagram states:
cubic Hermite with their exact rates, as the run loop's other non-plant states): their
generalized force joins the magnets' in the exact accelerations (rigid vehicle,
:func:`control_recorder`; the suspended vehicle's actuators u_b between bogie and body,
:func:`bogie_control_dataset`, P = -2 sum_b u_b s_b_dot), and

* ``control_power`` (W): P = sum_sides sum_k f_k z_dot_k, the power the actuators feed into the
  vehicle (< 0: they absorb; paper axes, f_k and z_dot_k positive down);
* ``control_force_max`` (N): max_k of the applied |clip(f_k, -F, F)| per sample
  (F = ``control.force_limit``: the actuator's output saturates).

Report (``control`` of the run's JSON): ``peak_force_n`` (max of ``control_force_max``),
``force_limit_n``, ``mean_power_w`` (time mean of P), ``mean_abs_power_w`` (time mean of |P|:
what an amplifier without regeneration must supply, a lower bound of the electrical power),
``energy_j`` (int P dt) and ``force_noise_rms_n`` = c sqrt(P_vv), the force noise the sensors'
noise would add through the Kalman filter (:meth:`ControlLaw.kalman`, c =
:attr:`ControlLaw.noise_gain`; the run itself is noise-free). The energy balance
(:func:`maglev_drake.studies.whole_run.energy_balance`) books -int P dt as
``control_absorbed_j``.
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw

UNITS = {"control_power": "W", "control_force_max": "N"}


def control_states(t, t_log, x_log, xd_log, cols):
    """The actuator forces (N, (len(t), n)) at times ``t`` from the step log's columns
    ``cols`` (cubic Hermite; a log of one step holds its value)."""
    from scipy.interpolate import CubicHermiteSpline

    if len(t_log) < 2:
        return np.broadcast_to(x_log[-1, cols], (len(t), len(cols))).copy()
    return CubicHermiteSpline(t_log, x_log[:, cols], xd_log[:, cols])(t)


def control_recorder(record, cfg: Config, col0: int):
    """Wrap a coupled recorder ``record(t, ps, t_log, x_log, xd_log) -> (f, tau, extra)``: add
    the controller's generalized force and the module docstring's record; ``col0`` the
    controller's first column in the diagram state."""
    # imported here: defining the system's AutoDiff template costs ~1 s (builders.py)
    from maglev_drake.dynamics.systems.control_system import control_outputs

    cols = col0 + np.arange(len(cfg.vehicle.scm_x))
    limit = cfg.control.force_limit

    def wrapped(t, ps, t_log, x_log, xd_log):
        f, tau, extra = record(t, ps, t_log, x_log, xd_log)
        force = control_states(t, t_log, x_log, xd_log, cols)
        tau_c, f2, power = control_outputs(force, ps, cfg.vehicle, limit)
        extra.update(control_power=power, control_force_max=np.abs(f2).max(axis=1))
        return f, tau + tau_c, extra

    return wrapped


def bogie_control_dataset(dataset, cfg: Config, diagram):
    """Wrap the suspended run's ``dataset(t, ps, steps) -> Dataset``
    (:class:`maglev_drake.studies.suspended_run.SuspendedRecorder`: its accelerations already
    hold the actuators' force, the diagram's own) with the module docstring's record of the
    bogie actuators (:func:`~maglev_drake.dynamics.systems.control_system.bogie_outputs`:
    P = -2 sum_b u_b s_b_dot, max_b |clip(u_b)|) from their states in the step log."""
    from maglev_drake.dynamics.systems.control_system import bogie_outputs
    from maglev_drake.studies.suspended_run import state_index

    system = diagram.GetSubsystemByName("control")
    cols, kin, limit = state_index(diagram, system), system.kin, cfg.control.force_limit

    def wrapped(t, ps, steps):
        ds = dataset(t, ps, steps)
        force = control_states(t, *steps, cols)
        out = [bogie_outputs(f, p, kin, limit) for f, p in zip(force, ps)]
        ds["control_power"] = ("time", np.array([o[2] for o in out]), {"units": "W"})
        ds["control_force_max"] = ("time", np.array([np.abs(o[1]).max() for o in out]),
                                   {"units": "N"})
        return ds

    return wrapped


def control_summary(ds, cfg: Config) -> dict:
    """The run's ``control`` report (module docstring)."""
    t, p = ds.time.values, ds["control_power"].values
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    energy = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t))) if t.size > 1 else 0.0
    absolute = float(np.sum(0.5 * np.abs(p[1:] + p[:-1]) * np.diff(t))) if t.size > 1 else 0.0
    law = ControlLaw(cfg)
    return {"kind": cfg.control.kind, "where": law.site,
            "peak_force_n": float(ds["control_force_max"].max()),
            "force_limit_n": float(cfg.control.force_limit),
            "mean_power_w": energy / span if span else 0.0,
            "mean_abs_power_w": absolute / span if span else 0.0, "energy_j": energy,
            "force_noise_rms_n": law.noise_gain * math.sqrt(law.kalman()[2])}
