"""The controller of ``[control]`` in a coupled run: its gain schedule (build), record and
report (the run loop's record and judge steps; the systems:
:mod:`maglev_drake.dynamics.systems.control_system`, ``kind = "lqg"``
:mod:`maglev_drake.dynamics.systems.lqg_system`).

Build (``kind = "lqg"``, :func:`control_schedule`): the LQR designs on the speed grid of
:mod:`maglev_drake.dynamics.gain_schedule` at the run's MMF
(:func:`maglev_drake.studies.stability.lqg_schedule`), handed to the diagram's builder; the
run's speed profile is met by the interpolation in the measured speed.

Record, all samples at once from the step log (the actuator forces f_k are diagram states:
cubic Hermite with their exact rates, as the run loop's other non-plant states): their
generalized force joins the magnets' in the exact accelerations (rigid vehicle,
:func:`control_recorder`; the suspended vehicle's actuators u_b between bogie and body,
:func:`bogie_control_dataset`, P = -2 sum_b u_b s_b_dot), and

* ``control_power`` (W): P = sum_sides sum_k f_k z_dot_k, the power the actuators feed into the
  vehicle (< 0: they absorb; paper axes, f_k and z_dot_k positive down);
* ``control_force_max`` (N): max_k of the applied |clip(f_k, -F, F)| per sample
  (F = ``control.force_limit``: the actuator's output saturates).

Report (``control`` of the run's JSON): ``kind``, ``where``, with the LQG ``schedule``
(:meth:`GainSchedule.to_dict`: grid speeds, MMF, interpolation), ``peak_force_n`` (max of ``control_force_max``),
``force_limit_n``, ``mean_power_w`` (time mean of P), ``mean_abs_power_w`` (time mean of |P|:
what an amplifier without regeneration must supply, a lower bound of the electrical power),
``energy_j`` (int P dt) and ``force_noise_rms_n``, the largest actuator's force noise that
the sensors' noise adds through the estimator and the actuator's lag (skyhook:
:func:`maglev_drake.dynamics.estimator_noise.force_noise`; LQG: the largest of its designs',
:meth:`ControlLaw.lqg_noise`; in the run itself only with ``control.sensors = "simulated"``).
The energy balance
(:func:`maglev_drake.studies.whole_run.energy_balance`) books -int P dt as
``control_absorbed_j``.
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw
from maglev_drake.dynamics.estimator_noise import force_noise
from maglev_drake.studies.step_log import cubic_hermite

UNITS = {"control_power": "W", "control_force_max": "N"}


def control_schedule(cfg: Config, mmf_kat: float):
    """The LQG's gain schedule at ``mmf_kat`` when ``[control]`` runs it, else None."""
    if not (cfg.control.enabled and cfg.control.kind == "lqg"):
        return None
    from maglev_drake.studies.stability import lqg_schedule

    return lqg_schedule(cfg, float(mmf_kat))


def control_states(t, t_log, x_log, xd_log, cols):
    """The actuator forces (N, (len(t), n)) at times ``t`` from the step log's columns
    ``cols`` (cubic Hermite; a log of one step holds its value)."""
    if len(t_log) < 2:
        return np.broadcast_to(x_log[-1, cols], (len(t), len(cols))).copy()
    return cubic_hermite(t_log, x_log[:, cols], xd_log[:, cols], np.asarray(t, float))


def control_recorder(record, cfg: Config, col0: int, outputs=None):
    """Wrap a coupled recorder ``record(t, ps, t_log, x_log, xd_log) -> (f, tau, extra)``: add
    the controller's generalized force and the module docstring's record; ``col0`` the
    controller's first column in the diagram state; ``outputs(force, ps) -> (tau, f2,
    power)`` the actuators' (default the Drake system's
    :func:`~maglev_drake.dynamics.systems.control_system.control_outputs`)."""
    cols = col0 + np.arange(len(cfg.vehicle.scm_x))
    if outputs is None:
        # imported here: defining the system's AutoDiff template costs ~1 s (builders.py)
        from maglev_drake.dynamics.systems.control_system import control_outputs

        def outputs(force, ps):
            return control_outputs(force, ps, cfg.vehicle, cfg.control.force_limit)

    def wrapped(t, ps, t_log, x_log, xd_log):
        f, tau, extra = record(t, ps, t_log, x_log, xd_log)
        force = control_states(t, t_log, x_log, xd_log, cols)
        tau_c, f2, power = outputs(force, ps)
        extra.update(control_power=power, control_force_max=np.abs(f2).max(axis=1))
        return f, tau + tau_c, extra

    return wrapped


def bogie_control_dataset(dataset, cfg: Config, diagram):
    """:func:`bogie_control_record` of the Drake diagram's ``control`` system."""
    from maglev_drake.studies.suspended_run import state_index

    system = diagram.GetSubsystemByName("control")
    return bogie_control_record(dataset, cfg, state_index(diagram, system), system.kin)


def bogie_control_record(dataset, cfg: Config, cols, kin):
    """Wrap the suspended run's ``dataset(t, ps, steps) -> Dataset``
    (:class:`maglev_drake.studies.suspended_run.SuspendedRecorder`: its accelerations already
    hold the actuators' force) with the module docstring's record of the bogie actuators
    (:func:`~maglev_drake.dynamics.systems.control_system.bogie_outputs` on ``kin``, the
    plant's n_v, nq and slider positions iz: P = -2 sum_b u_b s_b_dot, max_b |clip(u_b)|)
    from their states, the step log's columns ``cols``."""
    from maglev_drake.dynamics.systems.control_system import bogie_outputs

    limit = cfg.control.force_limit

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
    schedule = control_schedule(cfg, ds.attrs["mmf_kat"])
    return {"kind": cfg.control.kind, "where": law.site,
            **({} if schedule is None else {"schedule": schedule.to_dict()}),
            "peak_force_n": float(ds["control_force_max"].max()),
            "force_limit_n": float(cfg.control.force_limit),
            "mean_power_w": energy / span if span else 0.0,
            "mean_abs_power_w": absolute / span if span else 0.0, "energy_j": energy,
            "force_noise_rms_n": (float(force_noise(cfg).max()) if schedule is None
                                  else float(schedule.noise.max()))}


def control_label(cfg: Config) -> str:
    """What a study ran in the loop, for its metadata: ``"off"``, or the ``[control]`` kind and
    actuator site as configured (e.g. ``"skyhook, control.where = auto"``: ``auto`` is each
    vehicle's own, the bogies of a suspended one, else the SCMs)."""
    c = cfg.control
    return f"{c.kind}, control.where = {c.where}" if c.enabled else "off"
