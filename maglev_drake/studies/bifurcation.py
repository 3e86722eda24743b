"""What the growing beat becomes: a bounded limit cycle or a landing, the bifurcation diagram
over speed, and the character of the Hopf bifurcation at the onset (DESIGN §9).

Above its onset speed the coupled vehicle's heave-pitch oscillation grows (negative magnetic
damping, :mod:`maglev_drake.studies.stability`). Near a Hopf bifurcation the oscillation's
amplitude A obeys the Landau (normal-form) equation

    dA/dt = sigma_0 A + l_1 A^3,

sigma_0 the linear growth rate (> 0 above the onset) and l_1 the first Lyapunov coefficient:
l_1 < 0 is a supercritical bifurcation (a stable limit cycle grows from zero amplitude,
A* = sqrt(-sigma_0 / l_1), so A*^2 is proportional to v - v_onset near it), l_1 > 0 a
subcritical one (no small cycle: the amplitude jumps, and the large state persists when the
speed goes back below the onset: hysteresis).

Measured here on the nonlinear coupled model (Drake, every coil of a line long enough for the
run, the landing wheels as a contact):

* :func:`beat_run`: the vehicle at constant speed from its coupled trim plus a kick, run until
  the end is clear: ``"landing"`` (a wheel touches; then it bounces or rests on the wheels),
  ``"limit_cycle"`` (the amplitude converged: the r.m.s. pitch over the last two windows agree
  within ``tol``), ``"decays"`` or ``"growing"`` (undecided in the run's time). The amplitude
  is the r.m.s. of pitch and heave about their means over a sliding window of
  :data:`WINDOW_S` (about one beat period of the two modes, 1 / (f_2 - f_1) = 3.7 s at 14 m/s:
  it smooths the beat); :func:`landau_fit` fits sigma_0 and l_1 to d ln A / dt = sigma_0 + l_1
  A^2 over the levitated part of the run.
* :func:`onset_speed`: the time-domain onset, where the free vibration's growth rate of the
  first mode to go unstable (matrix-pencil fit of a kicked run,
  :func:`maglev_drake.studies.free_vibration.free_vibration`) changes sign, linearly
  interpolated between two speeds around the stability map's onset.
* :func:`ramp_run_up_down`: up and down in speed (a slow speed profile), the amplitude along
  v(t): hysteresis shows as different amplitudes at the same speed on the two legs.
* :func:`bifurcation_diagram`: :func:`beat_run` over speeds and MMFs (``analyses/bifurcation.py``
  runs the long version).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from maglev_drake.config import Config

WINDOW_S = 4.0           # r.m.s. window of the amplitude (s), ~ one beat period
LANDING_FLOOR_N = 0.0    # a wheel load above this after the start is a landing


def window_rms(t, y, window: float = WINDOW_S, step: float = 0.5):
    """(t_mid, r.m.s. about the window mean) of ``y`` over sliding windows of ``window`` s."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    starts = np.arange(t[0], t[-1] - window + 1e-9, step)
    mids, amps = [], []
    for a in starts:
        m = (t >= a) & (t < a + window)
        if m.sum() < 3:
            continue
        mids.append(a + 0.5 * window)
        amps.append(float(np.sqrt(np.mean((y[m] - y[m].mean()) ** 2))))
    return np.array(mids), np.array(amps)


def landau_fit(t_mid, amp):
    """(sigma_0 1/s, l_1 1/(s unit^2)) of d ln A / dt = sigma_0 + l_1 A^2 by least squares on
    central differences of ln A (A > 0); None when fewer than 4 windows."""
    t_mid, amp = np.asarray(t_mid, float), np.asarray(amp, float)
    keep = amp > 0
    t_mid, amp = t_mid[keep], amp[keep]
    if len(amp) < 4:
        return None
    rate = np.gradient(np.log(amp), t_mid)
    A = np.column_stack([np.ones_like(amp), amp ** 2])
    (s0, l1), *_ = np.linalg.lstsq(A, rate, rcond=None)
    return float(s0), float(l1)


def classify(t, pitch, wheel_force, window: float = WINDOW_S, tol: float = 0.02) -> dict:
    """Outcome of a run (module docstring): ``outcome``, ``t_landing_s`` (None), the pitch
    r.m.s. of the last two windows and ``converged`` (their ratio within 1 +- tol)."""
    t = np.asarray(t, float)
    on = np.asarray(wheel_force) > LANDING_FLOOR_N
    after = on & (t > t[0])
    if after.any():
        return {"outcome": "landing", "t_landing_s": float(t[np.argmax(after)]),
                "amp_last": None, "amp_before": None, "converged": False}
    a1 = _rms(pitch, (t >= t[-1] - window))
    a0 = _rms(pitch, (t >= t[-1] - 2 * window) & (t < t[-1] - window))
    ratio = a1 / a0 if a0 > 0 else np.inf
    converged = abs(ratio - 1.0) <= tol
    outcome = "limit_cycle" if converged else ("decays" if ratio < 1 else "growing")
    return {"outcome": outcome, "t_landing_s": None, "amp_last": a1, "amp_before": a0,
            "converged": bool(converged)}


def _rms(y, mask):
    y = np.asarray(y)[mask]
    return float(np.sqrt(np.mean((y - y.mean()) ** 2))) if y.size else 0.0


def long_line(cfg: Config, distance: float) -> Config:
    """``cfg`` with the line lengthened so a run of ``distance`` m stays on it (a virtual line:
    the coils keep their positions, more of them lie ahead)."""
    need = float(np.ceil(distance + 20.0))
    return cfg if need <= cfg.ground.track_length else cfg.replace(ground={"track_length": need})


def beat_run(cfg: Config, v: float, mmf_kat: float, duration: float = 30.0,
             kick_mm: float = 0.5, kick_mrad: float = 0.0, tol: float = 0.02) -> dict:
    """The beat at constant speed ``v`` from the coupled trim plus a kick (see the module
    docstring): outcome, landing time, the amplitudes (r.m.s. pitch rad, heave m) over the last
    window or at landing (the window before it), the Landau fit of the levitated part and the
    pitch r.m.s. series it is fitted to."""
    from maglev_drake.studies.simulate import simulate
    from maglev_drake.studies.stability import coupled_trim

    trim = coupled_trim(cfg, v, mmf_kat)
    if not trim["levitates"]:
        return {"v_mps": float(v), "mmf_kat": float(mmf_kat), "outcome": "no_trim"}
    run_cfg = long_line(cfg, v * duration)
    r = simulate(run_cfg, "coupled", v, mmf_kat, 1e3 * trim["z_m"] + kick_mm, duration,
                 pitch0_mrad=1e3 * trim["pitch_rad"] + kick_mrad)
    ds = r.dataset
    t, pitch, z = ds.time.values, ds.pitch.values, ds.z.values
    out = {"v_mps": float(v), "mmf_kat": float(mmf_kat), "status": r.status,
           **classify(t, pitch, ds.wheel_force.values, tol=tol)}
    end = out["t_landing_s"] if out["t_landing_s"] is not None else t[-1]
    lev = t <= end
    tm, ap = window_rms(t[lev], pitch[lev])
    _, az = window_rms(t[lev], z[lev])
    fit = landau_fit(tm, ap)
    out.update(pitch_rms_rad=float(ap[-1]) if ap.size else None,
               z_rms_m=float(az[-1]) if az.size else None,
               landau_sigma0_per_s=None if fit is None else fit[0],
               landau_l1=None if fit is None else fit[1],
               wheels=r.report.get("wheels", {}).get("touchdowns"), wall_time_s=r.wall_time,
               t_window_s=tm.tolist(), pitch_rms_series_rad=ap.tolist())
    return out


def onset_speed(cfg: Config, mmf_kat: float, v_lo: float, v_hi: float,
                duration: float = 8.0, refine: int = 1) -> dict:
    """Time-domain onset: free-vibration growth rates at ``v_lo`` and ``v_hi`` (m/s, around the
    map's onset); the speed where the growing mode's sigma crosses zero, by linear
    interpolation and ``refine`` regula-falsi steps (a run at each estimate, the bracket kept).
    The mode followed is the one with the larger sigma at ``v_hi``."""
    from maglev_drake.studies.free_vibration import free_vibration

    def sigmas(v):
        fit = free_vibration(long_line(cfg, v * (duration + 2)), v, mmf_kat, duration=duration)
        return [m["sigma_per_s"] for m in fit.modes]

    hi = sigmas(v_hi)
    k = int(np.argmax(hi))
    lo, hi = (v_lo, sigmas(v_lo)[k]), (v_hi, hi[k])
    first = (lo[1], hi[1])
    v_on = None
    for step in range(refine + 1):
        if hi[1] == lo[1]:
            break
        v_on = lo[0] + (hi[0] - lo[0]) * (-lo[1]) / (hi[1] - lo[1])
        if step == refine:
            break
        s_on = sigmas(v_on)[k]
        lo, hi = ((v_on, s_on), hi) if s_on < 0 else (lo, (v_on, s_on))
    return {"mmf_kat": float(mmf_kat), "mode": k + 1, "v_lo": v_lo, "v_hi": v_hi,
            "sigma_lo": first[0], "sigma_hi": first[1], "bracket": [lo[0], hi[0]],
            "v_onset_mps": v_on}


def ramp_run_up_down(cfg: Config, mmf_kat: float, v_low: float, v_high: float,
                     leg_s: float, kick_mm: float = 0.5) -> dict:
    """Up and down in speed: one speed profile v_low -> v_high over ``leg_s`` s and back to
    v_low over ``leg_s`` s (the down leg continues from the up leg's state), from the coupled
    trim at v_low plus a kick (at rest on the wheels where v_low is too slow to levitate). Per
    leg the pitch r.m.s. of 2 s windows against the window's mean speed; the first landing and
    the last lift-off; ``summary``: on the speeds both legs cover
    in bins of 1 m/s, the largest ratio of the down leg's amplitude to the up leg's (> 1:
    hysteresis, the large state persists on the way down) and the speed of the first landing
    on the way up and of the last contact on the way down."""
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import simulate
    from maglev_drake.studies.stability import coupled_trim
    from maglev_drake.studies.whole_run import contact_intervals

    run_cfg = long_line(cfg, 0.5 * (v_low + v_high) * 2 * leg_s + 10.0)
    prof = SpeedProfile.from_points("profile", [(0.0, v_low), (leg_s, v_high),
                                                (2 * leg_s, v_low)], run_cfg)
    trim = coupled_trim(cfg, v_low, mmf_kat)
    if trim["levitates"]:
        z0, p0 = 1e3 * trim["z_m"] + kick_mm, 1e3 * trim["pitch_rad"]
    else:                               # too slow to levitate: start on the wheels
        z0, p0 = None, 0.0
    r = simulate(run_cfg, "coupled", v_low, mmf_kat, z0, 2 * leg_s, pitch0_mrad=p0,
                 profile=prof)
    ds = r.dataset
    t = ds.time.values
    tm, ap = window_rms(t, ds.pitch.values, window=2.0)
    vm = prof.speed(tm)
    up, down = tm <= leg_s, tm > leg_s
    iv = contact_intervals(t, ds.wheel_force.values)
    touch = [a for a, _ in iv if a > t[0]]
    bins = np.arange(np.floor(v_low), np.ceil(v_high) + 1.0)
    ratios = []
    for lo in bins[:-1]:
        u = ap[up & (vm >= lo) & (vm < lo + 1)]
        d = ap[down & (vm >= lo) & (vm < lo + 1)]
        if u.size and d.size and u.mean() > 0:
            ratios.append((float(lo + 0.5), float(d.mean() / u.mean())))
    summary = {"max_down_over_up": max((q for _, q in ratios), default=None),
               "v_max_ratio_mps": max(ratios, key=lambda x: x[1])[0] if ratios else None,
               "first_touchdown_up_mps": float(prof.speed(touch[0])) if touch and
               touch[0] <= leg_s else None,
               "last_contact_down_mps": float(prof.speed(iv[-1][1])) if iv and
               iv[-1][1] > leg_s else None}
    return {"mmf_kat": float(mmf_kat), "v_low": v_low, "v_high": v_high, "leg_s": leg_s,
            "v_mps": vm.tolist(), "pitch_rms_rad": ap.tolist(), "leg": np.where(up, "up",
                                                                                "down").tolist(),
            "bins": ratios, "summary": summary, "touchdowns": r.report["wheels"]["touchdowns"],
            "wall_time_s": r.wall_time}


def bifurcation_diagram(cfg: Config, speeds, mmfs, duration: float = 30.0,
                        progress: bool = False) -> xr.Dataset:
    """:func:`beat_run` over ``speeds`` x ``mmfs``: outcome, landing time, amplitudes and the
    Landau fit per point (dims mmf, v)."""
    from tqdm.auto import tqdm

    keys = ("pitch_rms_rad", "z_rms_m", "t_landing_s", "landau_sigma0_per_s", "landau_l1")
    shape = (len(mmfs), len(speeds))
    data = {k: np.full(shape, np.nan) for k in keys}
    outcome = np.full(shape, "", dtype=object)
    bar = tqdm(total=shape[0] * shape[1], desc="bifurcation", disable=not progress)
    for i, m in enumerate(mmfs):
        for j, v in enumerate(speeds):
            r = beat_run(cfg, float(v), float(m), duration)
            outcome[i, j] = r["outcome"]
            for k in keys:
                if r.get(k) is not None:
                    data[k][i, j] = r[k]
            bar.update()
    bar.close()
    units = {"pitch_rms_rad": "rad", "z_rms_m": "m", "t_landing_s": "s",
             "landau_sigma0_per_s": "1/s", "landau_l1": "1/(s rad^2)"}
    return xr.Dataset({**{k: (("mmf", "v"), data[k], {"units": units[k]}) for k in keys},
                       "outcome": (("mmf", "v"), outcome.astype(str))},
                      coords={"mmf": ("mmf", list(map(float, mmfs)), {"units": "kAt"}),
                              "v": ("v", list(map(float, speeds)), {"units": "m/s"})},
                      attrs={"duration_s": float(duration), "window_s": WINDOW_S})
