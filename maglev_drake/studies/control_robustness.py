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
  the force noise c sqrt(P_vv) grows three-fold (reported beside them);
* ``5 ms delay``: ``control.delay`` = 5 ms (the loop's phase lag at 2 Hz grows from 0.03 to
  0.07 rad);
* ``saturation``: a linear mode does not see the force limit; the whole run of the test line
  (profile ``0:0,6:14,14:14,20:0``) with the limit cut to ``SATURATION_LIMIT_N`` shows what it
  does: touchdowns while levitated and the peak force (``saturation_run``).

For each: the worst (smallest) zeta and the largest sigma over the levitating speeds and every
mode, for each vehicle that the configuration's controller serves (the rigid one with SCM
actuators; the suspended one, ``c_z = 0``, with bogie actuators).
"""

from __future__ import annotations

import math

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.control_law import ControlLaw

SATURATION_LIMIT_N = 300.0
PROFILE = "0:0,6:14,14:14,20:0"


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


def robustness_table(cfg: Config, speeds, mmf_kat: float = 310.0) -> list[dict]:
    """One row per variant and vehicle (module docstring): label, vehicle, worst zeta, largest
    sigma, the speed of the worst zeta and the force noise (N rms per actuator)."""
    rows = []
    for label, changes, factor in variants(cfg):
        for name, base in vehicles(cfg).items():
            vcfg = base.replace(**changes) if changes else base
            law = ControlLaw(vcfg)
            rows.append({"variant": label, "vehicle": name, "site": law.site,
                         **worst_modes(vcfg, speeds, factor * mmf_kat),
                         "force_noise_rms_n": law.noise_gain * math.sqrt(law.kalman()[2])})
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
