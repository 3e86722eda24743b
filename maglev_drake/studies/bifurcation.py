"""What the growing beat becomes: decay, a converged limit cycle or a landing, per speed, on
the compiled engine and the endless line (DESIGN §9; the command ``maglev-drake bifurcation``).

Above its onset speed v_on the coupled vehicle's heave-pitch oscillation grows (negative
magnetic damping, :mod:`maglev_drake.studies.stability`). Near a Hopf bifurcation the normal
form dA/dt = sigma A + l_1 A^3 (sigma ~ v - v_on) gives, when l_1 < 0 (supercritical), a stable
cycle of amplitude A*^2 = -sigma / l_1, i.e. A*^2 proportional to v - v_on from zero; when
l_1 > 0 (subcritical) no small cycle: the amplitude jumps, and a large state can coexist with the
stable trim below the onset (hysteresis, a start-dependent outcome). Which of the two holds is
read here from converged cycles only (:func:`amplitude_law`), never from a fit of a transient.

Amplitudes, defined once (JSON, NetCDF, figure and report use these):

* the coil-period average ybar(t) of the pitch and the heave (paper axes: z down, pitch nose up):
  the mean over each whole coil period T_c = p / v (ground pitch p), which removes the coil
  line's forcing at v / p and its harmonics (:func:`coil_average`);
* ``pitch_amp_mrad``, ``z_amp_mm``: half peak-to-peak of ybar over the last :data:`SPAN_S` s
  of the run (the converged cycle), or over the last :data:`WINDOW_S` s before a landing;
* ``f_hz``: the pitch's frequency over that span (upward crossings of its mean);
* ``z_shift_mm``: mean of zbar over the span minus the coupled trim height (moving-frame trim,
  :func:`maglev_drake.studies.stability.coupled_trim`; > 0: the cycle rides lower);
* ``wheel_gap_mm``: the smallest landing-wheel clearance over that span (:func:`wheel_clearance`):
  how the band of cycles ends shows in it (a grazing: it goes to zero; a fold: it does not).

Outcomes (:func:`classify`), in this order:

* ``landing``: a wheel load after the start (``t_landing_s`` its time; the amplitudes those of the
  window before it);
* ``decay``: the last :data:`SPAN_S` s of window amplitudes fall monotonically and the last is
  below :data:`DECAY_FRACTION` of the largest window amplitude of the run;
* ``limit_cycle``: converged: the half peak-to-peak pitch of consecutive :data:`WINDOW_S` s
  windows over the last :data:`SPAN_S` s stays within ``tol`` (default :data:`TOL`, 2 %) of
  their mean and its fitted rate |d ln A / dt| over them is below :data:`RATE_TOL` (2e-5 1/s,
  0.4 % in 200 s; near the onset the growth rate is ~1e-4 1/s per 0.01 m/s), and the
  run got there: some earlier window changed the amplitude by more than ``tol`` and by
  :data:`SETTLE_FACTOR` times the span's largest change (:func:`has_settled`; at the onset
  itself an amplitude that never leaves its start is not a cycle);
* ``undecided``: anything else (still growing or decaying slowly, or a run stopped by another
  limit): never reported as a cycle (``converged`` False, amplitudes those of the last span).

Assumptions: constant speed on the endless line (the compiled engine's moving coil window,
:mod:`maglev_drake.studies.engine_run`), the rigid 3-DOF body, the landing wheels a contact.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from maglev_drake.config import Config, ConfigError

OUTCOMES = ("decay", "limit_cycle", "landing", "undecided")
WINDOW_S = 20.0        # amplitude window (s): 20-40 periods of the 1-2 Hz modes
SPAN_S = 200.0         # convergence span (s): 10 windows
TOL = 0.02             # relative spread of the window amplitudes over the span
RATE_TOL = 2e-5        # largest |d ln A / dt| (1/s) fitted over the span: 0.4 % in 200 s
DECAY_FRACTION = 0.05  # a decay ends below this fraction of the largest window amplitude
SETTLE_FACTOR = 3.0    # a cycle's earlier window-to-window change / its span's largest change
NEAR_ONSET_MPS = 0.1   # the amplitude law is fitted to cycles this close above the onset
ONSET_TOL_MPS = 0.05   # the law's zero this close to the onset: the cycle grows from zero
SAMPLE_RATE = 200.0    # record rate of the runs (Hz): the dynamics do not depend on it
ENTRY = ("v_mps", "outcome", "pitch_amp_mrad", "z_amp_mm", "f_hz", "t_landing_s", "converged")


# ----------------------------------------------------------------------------- amplitudes


def coil_average(t, y, period: float):
    """(t_mid, mean) of ``y`` over consecutive whole coil periods ``period`` (s) from t[0]:
    differences of the trapezoid integral of y at the period boundaries, divided by period."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])
    edges = t[0] + period * np.arange(int((t[-1] - t[0]) / period) + 1)
    at = np.interp(edges, t, integral)
    return 0.5 * (edges[1:] + edges[:-1]), np.diff(at) / period


def window_amplitudes(t, y, window: float = WINDOW_S, end: float | None = None):
    """Half peak-to-peak amplitude of ``y`` over consecutive windows.

    Parameters
    ----------
    t, y : array_like
        Sample times (s) and signal.
    window : float, optional
        Window length, s.
    end : float, optional
        End of the last window (default t[-1]).

    Returns
    -------
    t_mid, amp : ndarray
        Window centres (s) and half peak-to-peak amplitudes, oldest first; windows with fewer
        than 3 samples are left out.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 4.0, 4001)
    >>> mid, amp = window_amplitudes(t, 2.0 * np.sin(2 * np.pi * t), window=2.0)
    >>> mid.tolist(), np.round(amp, 6).tolist()
    ([1.0, 3.0], [2.0, 2.0])
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    end = t[-1] if end is None else end
    n = int((end - t[0]) / window + 1e-9)
    mids, amps = [], []
    for k in range(n, 0, -1):
        m = (t > end - k * window) & (t <= end - (k - 1) * window)
        if m.sum() >= 3:
            mids.append(end - (k - 0.5) * window)
            amps.append(0.5 * float(np.ptp(y[m])))
    return np.array(mids), np.array(amps)


def frequency(t, y) -> float | None:
    """Frequency (Hz) of ``y`` from its upward crossings of its mean (linear interpolation);
    None with fewer than two crossings."""
    t, y = np.asarray(t, float), np.asarray(y, float) - np.mean(y)
    k = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if len(k) < 2:
        return None
    tc = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    return float((len(tc) - 1) / (tc[-1] - tc[0]))


def is_converged(amps, tol: float = TOL, window: float = WINDOW_S) -> bool:
    """True when every amplitude lies within ``tol`` of their mean (> 0) and the least-squares
    rate of ln A over them (``window`` s apart) is below :data:`RATE_TOL` in magnitude."""
    amps = np.asarray(amps, float)
    if amps.size < 3 or np.any(amps <= 0):
        return False
    rate = np.polyfit(window * np.arange(amps.size), np.log(amps), 1)[0]
    return bool(np.max(np.abs(amps - amps.mean())) <= tol * amps.mean()
                and abs(rate) <= RATE_TOL)


def has_settled(amps, n_span: int, tol: float = TOL) -> bool:
    """A cycle the run converged to, not one it never left: the last ``n_span`` window
    amplitudes converged (:func:`is_converged`) and, before them, some window changed the
    amplitude by more than ``tol`` and by :data:`SETTLE_FACTOR` times the span's largest
    change (at the onset itself growth and decay are both slower than the tolerance: an
    amplitude that stays near its start there is not a cycle)."""
    amps = np.asarray(amps, float)
    if amps.size <= n_span or not is_converged(amps[-n_span:], tol) or np.any(amps <= 0):
        return False
    step = np.abs(np.diff(np.log(amps)))
    before, span = step[:-(n_span - 1)], step[-(n_span - 1):]
    return bool(before.max() > max(tol, SETTLE_FACTOR * span.max()))


def judge(amps, n_span: int, tol: float = TOL) -> str:
    """``decay``, ``limit_cycle`` or ``undecided`` of a levitated run from its window
    amplitudes (oldest first; module docstring)."""
    amps = np.asarray(amps, float)
    last = amps[-n_span:]
    if last.size >= 2 and np.all(np.diff(last) < 0) and last[-1] < DECAY_FRACTION * amps.max():
        return "decay"
    return "limit_cycle" if has_settled(amps, n_span, tol) else "undecided"


def classify(t, pitch, z, wheel_force, period: float, tol: float = TOL) -> dict:
    """Outcome and amplitudes of one run (module docstring): ``outcome``, ``pitch_amp_mrad``,
    ``z_amp_mm``, ``f_hz``, ``z_mean_m`` (coil-averaged, over the span), ``t_landing_s``,
    ``t_last_contact_s`` (the last sample with a wheel load: at the end, the vehicle stayed
    down), ``converged`` and the pitch window amplitudes ``window_pitch_mrad`` of the run."""
    t = np.asarray(t, float)
    tm, pbar = coil_average(t, pitch, period)
    _, zbar = coil_average(t, z, period)
    touch = (np.asarray(wheel_force) > 0.0) & (t > t[0])
    t_land = float(t[np.argmax(touch)]) if touch.any() else None
    end = tm[-1] if t_land is None else t_land
    _, wa = window_amplitudes(tm, pbar, WINDOW_S, end)
    n_span = int(round(SPAN_S / WINDOW_S))
    if t_land is not None:
        outcome, sel = "landing", (tm > end - WINDOW_S) & (tm <= end)
    else:
        outcome, sel = judge(wa, n_span, tol), tm > end - SPAN_S
    return {"outcome": outcome, "converged": outcome == "limit_cycle",
            "pitch_amp_mrad": 0.5e3 * float(np.ptp(pbar[sel])) if sel.any() else None,
            "z_amp_mm": 0.5e3 * float(np.ptp(zbar[sel])) if sel.any() else None,
            "f_hz": frequency(tm[sel], pbar[sel]) if sel.sum() > 2 else None,
            "z_mean_m": float(zbar[sel].mean()) if sel.any() else None,
            "t_landing_s": t_land, "t_last_contact_s": float(t[touch][-1]) if touch.any()
            else None, "window_pitch_mrad": (1e3 * wa).tolist()}


# ----------------------------------------------------------------------------- one speed


def parse_start(text: str, key: str = "--start") -> dict:
    """``trim+Xmm`` or ``trim+Xmm+Ymrad`` (0 <= X, Y <= 50: the coupled trim plus X mm of heave
    and Y mrad of pitch, at rest) or a JSON FILE ``{"z0_mm": .., "pitch0_mrad": ..}``
    (absolute, paper axes) -> a start description."""
    m = re.fullmatch(r"trim\+([0-9.]+)mm(?:\+([0-9.]+)mrad)?", text or "")
    if m:
        try:
            dz, dp = float(m.group(1)), float(m.group(2) or 0.0)
        except ValueError:
            dz = dp = math.nan
        if not (0.0 <= dz <= 50.0 and 0.0 <= dp <= 50.0):
            raise ConfigError(key, text, "trim+Xmm[+Ymrad] needs 0 <= X, Y <= 50")
        return {"kind": "trim", "dz_mm": dz, "dpitch_mrad": dp}
    path = Path(text)
    try:
        data = json.loads(path.read_text())
        z0, p0 = float(data["z0_mm"]), float(data.get("pitch0_mrad", 0.0))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(key, text, "must be trim+Xmm[+Ymrad] or a readable JSON file with "
                          f"z0_mm (and pitch0_mrad): {type(e).__name__}") from None
    if not (math.isfinite(z0) and math.isfinite(p0)):
        raise ConfigError(key, text, "z0_mm and pitch0_mrad must be finite")
    return {"kind": "file", "z0_mm": z0, "pitch0_mrad": p0}


def run_config(cfg: Config) -> Config:
    """``cfg`` on the endless line, recorded at :data:`SAMPLE_RATE`."""
    return cfg.replace(ground={"endless": True}, numerics={"sample_rate": SAMPLE_RATE})


def speed_run(cfg: Config, v: float, mmf_kat: float, duration: float, start: dict,
              tol: float = TOL) -> dict:
    """One speed: the compiled-engine run from ``start`` (:func:`parse_start`) for ``duration``
    s at constant ``v`` and its :func:`classify` entry (plus trim, start, status, wall time)."""
    from maglev_drake.studies.simulate import RunOptions, run_vehicle
    from maglev_drake.studies.stability import coupled_trim
    from maglev_drake.vehicle_model import describe

    rc = run_config(cfg)
    trim = coupled_trim(rc, v, mmf_kat)
    base = {"v_mps": float(v), "mmf_kat": float(mmf_kat), "start": start}
    if not trim["levitates"]:
        return {**base, "outcome": "landing", "converged": False, "t_landing_s": 0.0,
                "pitch_amp_mrad": None, "z_amp_mm": None, "f_hz": None, "status": "no_trim"}
    z0, p0 = (1e3 * trim["z_m"] + start["dz_mm"],
              1e3 * trim["pitch_rad"] + start.get("dpitch_mrad", 0.0)) \
        if start["kind"] == "trim" else (start["z0_mm"], start["pitch0_mrad"])
    run = run_vehicle(describe(rc, "coupled", 3, v=v, engine="compiled"), mmf_kat, z0,
                      duration, RunOptions(pitch0_mrad=p0))
    ds = run.dataset
    out = classify(ds.time.values, ds.pitch.values, ds.z.values, ds.wheel_force.values,
                   rc.ground.pitch / v, tol)
    if run.status != "ok" and out["outcome"] != "landing":
        out.update(outcome="undecided", converged=False)
    zm, t = out.pop("z_mean_m"), ds.time.values
    end = t[-1] if out["t_landing_s"] is None else out["t_landing_s"] - 1e-9
    span = WINDOW_S if out["t_landing_s"] is not None else SPAN_S
    gap = wheel_clearance(t, ds.z.values, ds.pitch.values, rc, end - span, end)
    return {**base, **out, "z_shift_mm": None if zm is None else 1e3 * (zm - trim["z_m"]),
            "wheel_gap_mm": 1e3 * gap,
            "trim_z_mm": 1e3 * trim["z_m"], "trim_pitch_mrad": 1e3 * trim["pitch_rad"],
            "z0_mm": z0, "pitch0_mrad": p0, "status": run.status,
            "wall_time_s": run.wall_time}


def wheel_clearance(t, z, pitch, cfg: Config, t_from: float, t_to: float) -> float:
    """Smallest gap (m) between the landing wheels and the track over ``t_from`` < t <=
    ``t_to``: touchdown_z - max_w (z - X_w sin(pitch)) (paper z down, the wheel points at body
    abscissae ``landing_wheels.x``; 0 or less: touching). A band of cycles that ends in a
    grazing has this gap going to zero at its end; one that ends in a fold keeps it."""
    t, z, pitch = (np.asarray(a, float) for a in (t, z, pitch))
    m = (t > t_from) & (t <= t_to)
    xw = np.asarray(cfg.landing_wheels.x, float)[:, None]
    return float(cfg.vehicle.touchdown_z - np.max(z[m] - xw * np.sin(pitch[m])))


def entry(result: dict) -> dict:
    """The JSON contract of one speed (:data:`ENTRY`), from a :func:`speed_run` result."""
    return {k: result.get(k) for k in ENTRY}


# ----------------------------------------------------------------------------- the law


def amplitude_law(results, v_onset: float, near: float = NEAR_ONSET_MPS) -> dict:
    """The amplitude law near the onset ``v_onset`` (m/s) from converged cycles only (those of
    ``results`` with ``v_onset`` < v <= ``v_onset + near``): the least-squares line
    A^2 = a (v - v0) of the pitch amplitude A (mrad), its zero ``v0_mps``, ``residual_rms``
    (mrad^2), and the exponent ``beta`` of A^2 = c (v - v_onset)^beta (1 for the normal form's
    square-root law). ``verdict`` on the Hopf bifurcation: ``"subcritical"`` when a cycle
    converged below the onset (coexisting with the stable trim) or the line's zero lies more
    than :data:`ONSET_TOL_MPS` below the onset (a finite amplitude there); ``"supercritical"``
    when neither, with at least 3 cycles near the onset, a > 0 and |v0 - v_onset| <=
    :data:`ONSET_TOL_MPS` (the cycle grows from zero at the onset); otherwise
    ``"undetermined"``. ``coexisting_v_mps``: speeds with a cycle from one start and a landing
    or decay from another (bistability with the wheel contact or the trim: hysteresis, reported
    beside the verdict, which it does not decide: the landed state is not a cycle of the Hopf)."""
    by_v = {}
    for r in results:
        by_v.setdefault(round(r["v_mps"], 6), set()).add(r["outcome"])
    coexist = sorted(v for v, o in by_v.items() if "limit_cycle" in o and o & {"landing",
                                                                                 "decay"})
    below = sorted({r["v_mps"] for r in results
                    if r["outcome"] == "limit_cycle" and r["v_mps"] < v_onset})
    cyc = [r for r in results if r["outcome"] == "limit_cycle"
           and v_onset < r["v_mps"] <= v_onset + near]
    out = {"n": len(cyc), "near_mps": near, "coexisting_v_mps": coexist, "v_onset_mps": v_onset,
           "cycles_below_onset_v_mps": below, "slope_mrad2_per_mps": None, "v0_mps": None,
           "residual_rms": None, "beta": None}
    if len({round(r["v_mps"], 6) for r in cyc}) >= 2:
        v = np.array([r["v_mps"] for r in cyc])
        a2 = np.array([r["pitch_amp_mrad"] for r in cyc]) ** 2
        slope, icpt = np.polyfit(v, a2, 1)
        out.update(slope_mrad2_per_mps=float(slope), v0_mps=float(-icpt / slope),
                   residual_rms=float(np.sqrt(np.mean((a2 - slope * v - icpt) ** 2))),
                   beta=float(np.polyfit(np.log(v - v_onset), np.log(a2), 1)[0]))
    v0 = out["v0_mps"]
    if below or (v0 is not None and v0 < v_onset - ONSET_TOL_MPS):
        out["verdict"] = "subcritical"
    elif len(cyc) >= 3 and out["slope_mrad2_per_mps"] > 0 and abs(v0 - v_onset) <= ONSET_TOL_MPS:
        out["verdict"] = "supercritical"
    else:
        out["verdict"] = "undetermined"
    return out


# ----------------------------------------------------------------------------- records


def to_dataset(results, attrs: dict):
    """The per-speed results as an xarray Dataset on dim ``v`` (m/s): the :data:`ENTRY`
    amplitudes, ``z_shift_mm``, ``outcome`` (string) and ``converged``; ``attrs`` (the
    definitions, tolerances and inputs) as attributes."""
    import xarray as xr

    results = sorted(results, key=lambda r: r["v_mps"])
    num = {"pitch_amp_mrad": "mrad", "z_amp_mm": "mm", "f_hz": "Hz", "t_landing_s": "s",
           "z_shift_mm": "mm", "wheel_gap_mm": "mm"}

    def col(k):
        return np.array([np.nan if r.get(k) is None else r[k] for r in results], float)

    data = {k: ("v", col(k), {"units": u}) for k, u in num.items()}
    data["outcome"] = ("v", np.array([r["outcome"] for r in results], dtype=str))
    data["converged"] = ("v", np.array([bool(r["converged"]) for r in results]))
    return xr.Dataset(data, coords={"v": ("v", [r["v_mps"] for r in results],
                                          {"units": "m/s"})}, attrs=attrs)


def definitions() -> dict:
    """The amplitude definitions and tolerances, stored with every result."""
    return {"amplitude": "half peak-to-peak of the coil-period-averaged signal over the last "
                         f"{SPAN_S:g} s (converged cycle) or the {WINDOW_S:g} s before a landing",
            "window_s": WINDOW_S, "span_s": SPAN_S, "tol": TOL, "rate_tol_per_s": RATE_TOL,
            "decay_fraction": DECAY_FRACTION, "settle_factor": SETTLE_FACTOR,
            "sample_rate_hz": SAMPLE_RATE}
