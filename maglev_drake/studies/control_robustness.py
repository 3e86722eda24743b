"""Robustness of the ``[control]`` controller: designed on the nominal vehicle, solved on
perturbed plants (moving-frame route, :mod:`maglev_drake.studies.stability`), one time run for
saturation.

The controller's gains, lag and delay stay those of the configuration (the design); each
variant changes the plant or the hardware it meets:

* ``tau -20 %`` / ``tau +20 %``: the ground coils' L/R (``ground.time_constant``), the wake's
  memory, which sets the negative magnetic damping;
* ``MMF -10 %`` / ``MMF +10 %``: the SCM ampere-turns (trim height and magnetic stiffness);
* ``sensor noise x3``: both sensors' rms noise tripled; the Kalman filter's error dynamics do
  not depend on the motion (:mod:`maglev_drake.dynamics.control_law`), so the modes stay and
  the force noise grows three-fold (reported beside them, and measured in time: below);
* ``5 ms delay``: ``control.delay`` = 5 ms (the loop's phase lag at 2 Hz grows from 0.03 to
  0.07 rad);
* ``saturation``: a linear mode does not see the force limit; the whole run of the test line
  (profile ``0:0,6:14,14:14,20:0``) with the limit cut to ``SATURATION_LIMIT_N`` shows what it
  does: touchdowns while levitated and the peak force (``saturation_run``).

For each: the worst (smallest) zeta and the largest sigma over the levitating speeds and every
mode, for each vehicle that the configuration's controller serves (the rigid one with SCM
actuators; the suspended one, ``c_z = 0``, with bogie actuators), with the configuration's law
and with the LQG controller whose gain schedule is designed on the nominal vehicle at the
nominal MMF (``lqg``).

Force noise per actuator: :func:`maglev_drake.dynamics.estimator_noise.force_noise` (the
sensors' noise through the estimator's R^+ and the actuator's lag). ``measured_force_noise``:
the same in time, the rigid vehicle's actuator forces of a coupled run with ``control.sensors =
"simulated"`` minus those of the same run with the noise scaled by 1e-9 (the same gains),
from the coupled trim, rms over the run after ``skip``, standard error from batch means.
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw, actuator_site
from maglev_drake.dynamics.estimator_noise import force_noise, noise_gains

SATURATION_LIMIT_N = 300.0
PROFILE = "0:0,6:14,14:14,20:0"
QUIET = 1e-9          # the noise-free twin run's noise scale (its gains are the noisy run's)
NOISE_RUN = {"v": 14.0, "duration": 3.0, "skip": 0.5, "batches": 10}


def variants(cfg: Config) -> list[tuple[str, dict, float]]:
    """(label, config sections to change, MMF factor) of the module docstring's plants."""
    c, tau = cfg.control, cfg.ground.time_constant
    return [("nominal", {}, 1.0),
            ("tau -20 %", {"ground": {"time_constant": 0.8 * tau}}, 1.0),
            ("tau +20 %", {"ground": {"time_constant": 1.2 * tau}}, 1.0),
            ("MMF -10 %", {}, 0.9), ("MMF +10 %", {}, 1.1),
            ("sensor noise x3", {"control": {"gap_noise": 3 * c.gap_noise,
                                             "accel_noise": 3 * c.accel_noise}}, 1.0),
            ("5 ms delay", {"control": {"delay": 0.005}}, 1.0)]


def vehicles(cfg: Config) -> dict:
    """The closed-loop vehicles: ``rigid`` and ``suspended`` (c_z = 0), controller on."""
    on = cfg.replace(control={"enabled": True, "where": "auto"})
    return {"rigid": on.replace(suspension={"enabled": False}),
            "suspended": on.replace(suspension={"enabled": True, "c_z": 0.0})}


def measured_force_noise(cfg: Config, mmf_kat: float = 310.0, v: float = NOISE_RUN["v"],
                         duration: float = NOISE_RUN["duration"], skip: float = NOISE_RUN["skip"],
                         batches: int = NOISE_RUN["batches"]) -> dict:
    """The rigid vehicle's force noise in time (module docstring), N rms over its actuators
    and the run (per actuator the noise differs by ~10 % at random in a 3 s run): measured,
    its standard error and the analytic :func:`force_noise`; and the noise the estimator
    alone puts into the command, c_s (H w_hat - z_dot)_k (the controller's velocity of SCM k
    less the true one) of the noisy run less that of the quiet one (which holds the
    sampling's own error), against its analytic ||(S R^+)_k|| sqrt(P_vv)."""
    noisy = vehicles(cfg)["rigid"].replace(control={"sensors": "simulated"})
    c = noisy.control
    quiet = noisy.replace(control={"gap_noise": QUIET * c.gap_noise,
                                   "accel_noise": QUIET * c.accel_noise})
    (f1, e1), (f0, e0) = (_noise_run(x, mmf_kat, v, duration, skip) for x in (noisy, quiet))
    force, force_se = _batch_rms(f1 - f0, batches)
    command, command_se = _batch_rms(e1 - e0, batches)
    pvv = ControlLaw(noisy).kalman()[2]
    return {"measured_rms_n": force, "standard_error_n": force_se,
            "analytic_rms_n": _rms(force_noise(noisy)),
            "estimator_rms_n": command, "estimator_se_n": command_se,
            "estimator_analytic_n": _rms(noise_gains(noisy) * math.sqrt(pvv)),
            "v_mps": v, "duration_s": duration}


def _rms(y) -> float:
    return float(np.sqrt(np.mean(np.square(y))))


def _noise_run(cfg: Config, mmf_kat: float, v: float, duration: float, skip: float):
    """One coupled run of the rigid vehicle from its coupled trim: the actuator forces (K, n)
    and the estimator's share of the command (K, n) at the steps after ``skip``."""
    from maglev_drake.dynamics.systems.skyhook_damper_system import scm_vertical_velocities
    from maglev_drake.dynamics.vehicle import paper_kinematics
    from maglev_drake.studies import run_loop
    from maglev_drake.studies.run_settings import integrator_for
    from maglev_drake.studies.stability import coupled_trim
    from maglev_drake.vehicle_model import describe

    trim, n = coupled_trim(cfg, v, mmf_kat), len(cfg.vehicle.scm_x)
    m = run_loop.build(describe(cfg, v=v), mmf_kat, duration)
    ran = run_loop.run(m, integrator_for(cfg, "coupled", v), duration,
                       run_loop.start_at(m, 3, 1e3 * trim["z_m"], 1e3 * trim["pitch_rad"], v),
                       lambda ctx, x, k: False)
    col = {name: run_loop.state_start(m.diagram, m.diagram.GetSubsystemByName(name))
           for name in ("control", "estimator")}
    x = ran.x_log[ran.t_log >= skip]
    X = np.asarray(cfg.vehicle.scm_x, float)
    R = np.column_stack([np.ones(n), -X])
    seen = x[:, col["estimator"] + n:col["estimator"] + 2 * n] @ (R @ np.linalg.pinv(R)).T
    true = scm_vertical_velocities(paper_kinematics(x[:, :6], 3), X, cfg.vehicle.scm_y)[:, :n]
    return x[:, col["control"]:col["control"] + n], cfg.control.sky_gain * (seen - true)


def _batch_rms(y: np.ndarray, batches: int) -> tuple[float, float]:
    """rms of ``y`` (K, n) over time and columns, and its standard error from ``batches``
    batch means of the columns' mean square."""
    sq = (y ** 2).mean(axis=1)
    means = sq[: len(sq) // batches * batches].reshape(batches, -1).mean(axis=1)
    rms = math.sqrt(sq.mean())
    return rms, float(means.std(ddof=1) / math.sqrt(batches) / (2 * rms))


def sampling_effect(cfg: Config, v: float, mmf_kat: float = 310.0, scales=(QUIET,)) -> dict:
    """The sampling's effect on the rigid vehicle's modes in time: its free vibration at ``v``
    (:func:`maglev_drake.studies.free_vibration.free_vibration`, kicked 2 mm and 0.5 mrad off
    the Floquet orbit, fitted from 0.3 s to 3.4 s) with the ideal loop (the hold's half sample
    in the lumped lag) and with simulated sensors, their noise scaled by each of ``scales``
    (:data:`QUIET`: noise-free, the real hold). Returns the Floquet modes and per run
    (``ideal``, ``simulated`` noise-free, ``simulated x<scale>``) the fitted modes (f_hz,
    zeta) and their smallest zeta."""
    from maglev_drake.studies.floquet import floquet_modes
    from maglev_drake.studies.free_vibration import free_vibration

    rigid = vehicles(cfg)["rigid"]
    c, fl = rigid.control, floquet_modes(rigid, v, mmf_kat)
    runs = {"ideal": rigid}
    runs.update({"simulated" if k == QUIET else f"simulated x{k:g}": rigid.replace(control={
        "sensors": "simulated", "gap_noise": k * c.gap_noise, "accel_noise": k * c.accel_noise})
        for k in scales})
    out = {"v_mps": float(v), "floquet": _modes(fl.modes)}
    for name, run_cfg in runs.items():
        fv = free_vibration(run_cfg, v, mmf_kat, duration=3.4, kick_z=2e-3, kick_pitch=5e-4,
                            skip=0.3, linear_limit=3e-3, floquet=fl)
        out[name] = _modes(fv.modes)
    return out


def _modes(modes) -> dict:
    """(f_hz, zeta) of each mode and the smallest zeta."""
    pairs = [{"f_hz": float(m["f_hz"]), "zeta": float(m["zeta"])} for m in modes]
    return {"modes": pairs, "min_zeta": min(m["zeta"] for m in pairs)}


def worst_modes(cfg: Config, speeds, mmf_kat: float) -> dict:
    """Smallest zeta and largest sigma over ``speeds`` and every mode (levitating points)."""
    from maglev_drake.studies.stability import stability_map

    ds = stability_map(cfg, list(speeds), [mmf_kat])
    lev = ds.levitates.isel(mmf=0).values
    zeta = ds.zeta.isel(mmf=0).min("mode").values[lev]
    sigma = ds.sigma_per_s.isel(mmf=0).max("mode").values[lev]
    if not lev.any():
        return {"min_zeta": None, "max_sigma_per_s": None, "at_mps": None}
    k = int(np.argmin(zeta))
    return {"min_zeta": float(zeta[k]), "max_sigma_per_s": float(sigma.max()),
            "at_mps": float(ds.v.values[lev][k])}


def lqg_worst_modes(nominal: Config, plant: Config, speeds, mmf_kat: float,
                    factor: float = 1.0) -> dict:
    """:func:`worst_modes` of the LQG controller designed on ``nominal`` at ``mmf_kat``
    (:func:`~maglev_drake.studies.stability.lqg_designed_on`) on ``plant`` at ``factor`` x
    ``mmf_kat``."""
    from maglev_drake.studies.stability import lqg_designed_on

    lqg = {"control": {"kind": "lqg"}}
    with lqg_designed_on(nominal.replace(**lqg), mmf_kat):
        return worst_modes(plant.replace(**lqg), speeds, factor * mmf_kat)


MEASURED = ("nominal", "sensor noise x3")   # the rows whose force noise is measured in time


def robustness_table(cfg: Config, speeds, mmf_kat: float = 310.0,
                     measure: bool = False) -> list[dict]:
    """One row per variant and vehicle (module docstring): label, vehicle, worst zeta, largest
    sigma, the speed of the worst zeta and the force noise (N rms over the actuators:
    :func:`force_noise`); ``measure``: for the rigid vehicle's :data:`MEASURED` rows also
    ``force_noise_measured_n`` (:func:`measured_force_noise`, its analytic value for the
    simulated sensors' lag) and its standard error."""
    rows = []
    for label, changes, factor in variants(cfg):
        for name, base in vehicles(cfg).items():
            vcfg = base.replace(**changes) if changes else base
            row = {"variant": label, "vehicle": name, "site": actuator_site(vcfg),
                   **worst_modes(vcfg, speeds, factor * mmf_kat),
                   "force_noise_rms_n": _rms(force_noise(vcfg)),
                   "lqg": lqg_worst_modes(base, vcfg, speeds, mmf_kat, factor)}
            if measure and name == "rigid" and label in MEASURED:
                got = measured_force_noise(vcfg, mmf_kat)
                row.update(force_noise_rms_n=got["analytic_rms_n"],
                           force_noise_measured_n=got["measured_rms_n"],
                           force_noise_measured_se_n=got["standard_error_n"])
            rows.append(row)
    return rows


def saturation_run(cfg: Config, limit_n: float = SATURATION_LIMIT_N, mmf_kat: float = 310.0,
                   profile: str = PROFILE) -> dict:
    """The whole run of the rigid vehicle with the controller's force limit cut to ``limit_n``:
    touchdowns while levitated (between lift-off and landing), peak force, mean power."""
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import simulate

    run_cfg = vehicles(cfg)["rigid"].replace(control={"force_limit": float(limit_n)})
    prof = SpeedProfile.parse("profile", profile, run_cfg)
    r = simulate(run_cfg, "coupled", prof.v_max, mmf_kat, None, float(prof.t[-1]), profile=prof)
    return {"force_limit_n": float(limit_n), "profile": profile, "status": r.status,
            "touchdowns_levitated": levitated_touchdowns(r.report),
            **{k: r.report["control"][k] for k in ("peak_force_n", "mean_power_w")}}


def levitated_touchdowns(report: dict) -> int | None:
    """Wheel contacts that begin after lift-off and before landing (None without lift-off)."""
    lo, la = report.get("liftoff"), report.get("landing")
    if lo is None:
        return None
    end = math.inf if la is None else la["t_s"]
    return sum(1 for a, _ in report["wheels"]["contact_intervals"] if lo["t_s"] < a < end)
