"""The cure on the test line: the whole run of the rigid vehicle, of the reference secondary
suspension and of the optimiser's design on one speed profile, side by side (issue 24).

Vehicles (:func:`vehicles`), all from the caller's config:

* ``rigid``: ``suspension.enabled = false`` (every SCM on the car body);
* ``reference``: ``suspension.enabled = true`` with the config's ``[suspension]`` values (the
  reference: k_z = 120 kN/m, c_z = 5 kN s/m per bogie and side);
* ``optimised``: the design ``design --optimize --v 10:30:4 --mmf 310`` found
  (``bench/results/design_optimize.json``, measured 2026-12-17), as the config override
  :data:`OPTIMISED`: SCM spacing 0.583 m in each bogie (centres kept), ground-coil
  tau = 47.6 ms, k_z = 100.85 kN/m, c_z = 8.35 kN s/m (:func:`maglev_drake.studies.design.
  design_config`; the longer tau is a guideway change).

Each runs the coupled model from rest on its landing wheels through the profile
(:func:`maglev_drake.studies.simulate.simulate`, the one run loop), on the perfect line and on
an irregular one (vertical coil offsets N(0, sigma^2), sigma = 1 mm, seeded:
:func:`maglev_drake.studies.scenarios.random_offsets`, the ``--coil-offsets-mm 1:SEED`` route).

What a run gives (:func:`summarize`; paper axes, z down, pitch nose up):

* lift-off, landing and the wheel contacts between them (the whole run's
  :func:`maglev_drake.studies.whole_run.contact_summary`), those on the plateau apart;
* the plateau (the profile's constant top-speed segment, t_a..t_b): the envelope rate sigma of
  z and pitch (:func:`maglev_drake.studies.spectra.envelope_decay_rate`, envelope ~ exp(sigma
  t)) and the modes fitted to the free decay (the matrix pencil of
  :func:`maglev_drake.studies.free_vibration.fit_modes` on samples once per coil period
  T = p / v, where the forced ripple is constant; order 5: the two body pairs and the constant;
  the first :data:`SETTLE_S` dropped), against the moving-frame ``stability`` modes of the same
  vehicle at the plateau speed (:func:`maglev_drake.studies.stability.harmonic_modes`): each of
  the two least damped within :data:`RATE_TOL`. The envelope of two modes decaying at
  sigma_1 > sigma_2 is P = a_1^2 e^{2 sigma_1 t} + a_2^2 e^{2 sigma_2 t} + (beat terms): its rate
  lies between sigma_2 and sigma_1 and tends to sigma_1 as the faster mode dies out, so the
  envelope rate is judged against that interval (widened by :data:`RATE_TOL`), the modal fit
  mode by mode. ``envelope_floor_rel``: the smallest half-second mean of z's envelope over
  its first (edges trimmed as the rate's): a fast decay meets the floor of the forced motion
  (~1e-6 m: the coil ripple's slow alias, the filter's edges) within the window, and the
  rate then averages the floor in (``envelope_expected_rel``: what the least damped
  predicted mode alone leaves over the same span);
* the energy balance with the springs and the dampers' losses (the run's
  :func:`maglev_drake.studies.whole_run.energy_balance`, residual relative to the propulsion
  work);
* the suspension in motion: damper force 2 c_z s' (N, both sides; c_z per bogie and side) and
  power 2 c_z s'^2 (W), spring deflection s + d0 (m, > 0 compressed) over the run, its range
  while levitated against ``suspension.stroke``;
* comfort on the plateau (:func:`maglev_drake.studies.comfort.comfort_indices`, Sperling Wz and
  ISO 2631 a_w) at the car body's centre, front and rear stations, the same body points for
  every vehicle: X = max and min of the *caller's* ``vehicle.scm_x`` (+-1.35 m: the reference
  SCMs and landing wheels; the optimiser moves its SCMs 2 cm outward, not the seats).

Assumptions: the car body is rigid; the bogies pitch with it unless ``suspension.bogie_pitch``;
comfort from the body's vertical accelerations only (heave and pitch, a 3-DOF model).
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config
from maglev_drake.studies import spectra
from maglev_drake.studies.comfort import comfort_indices

PROFILE = "0:0,6:14,14:14,20:0"
MMF = 310.0
# bench/results/design_optimize.json "best" (2026-12-17), rounded to 4-5 significant digits
OPTIMISED = {"bogie_spacing": 0.583, "ground.time_constant": 0.04761,
             "suspension.k_z": 1.0085e5, "suspension.c_z": 8350.0}
IRREGULAR_SIGMA_MM, IRREGULAR_SEED = 1.0, 1
# the profile's corner at t_a steps the feed-forward propulsion m a(t) (and with the C.G.
# above the origin a pitch moment m a cg_z); the coil currents' transient decays like
# exp(-t / tau): 0.25 s is > 5 tau of every vehicle here
SETTLE_S = 0.25
RATE_TOL = 0.10      # the brief's: the plateau's decay within 10 % of stability's sigma
MIN_FIT_S = 3.0      # shortest plateau the modal fit is made on (fit_modes refuses less); the
                     # envelope needs 1 s more (spectra.envelope_power: 2 x 1 s trim + 2 s)


def vehicles(cfg: Config, optimised: dict | None = None) -> dict[str, Config]:
    """The three vehicles of the module docstring: name -> config (``optimised`` overrides
    :data:`OPTIMISED`, as design variables of :mod:`maglev_drake.studies.design`)."""
    from maglev_drake.studies.design import design_config

    rigid = cfg.replace(suspension={"enabled": False})
    reference = cfg.replace(suspension={"enabled": True})
    best, _ = design_config(reference, OPTIMISED if optimised is None else optimised)
    return {"rigid": rigid, "reference": reference, "optimised": best}


def plateau(profile) -> tuple[float, float, float]:
    """(t_a, t_b, v) of the profile's longest segment at constant top speed (s, s, m/s)."""
    t, v = np.asarray(profile.t, float), np.asarray(profile.v, float)
    flat = [(t[i], t[i + 1]) for i in range(len(t) - 1) if v[i] == v[i + 1] == v.max() > 0]
    if not flat:
        raise ValueError(f"the profile {list(zip(t, v))} has no constant top-speed segment")
    a, b = max(flat, key=lambda s: s[1] - s[0])
    return float(a), float(b), float(v.max())


def whole_run(cfg: Config, profile, mmf_kat: float = MMF, offsets=None):
    """The coupled whole run of ``cfg`` from rest on its wheels through ``profile``
    (``offsets``: vertical coil offsets, m): a :class:`~maglev_drake.studies.simulate.SimResult`."""
    from maglev_drake.studies.simulate import simulate

    return simulate(cfg, "coupled", profile.v_max, mmf_kat, None, float(profile.t[-1]),
                    profile=profile, coil_offsets=offsets)


def irregular_offsets(cfg: Config, sigma_mm: float = IRREGULAR_SIGMA_MM,
                      seed: int = IRREGULAR_SEED) -> np.ndarray:
    """The irregular line's vertical coil offsets (m), as ``--coil-offsets-mm SIGMA:SEED``."""
    from maglev_drake.studies.scenarios import line_coils, random_offsets

    return random_offsets(sigma_mm, seed, line_coils(cfg)[1])


# ------------------------------------------------------------------------------- judge

def events(report: dict, window) -> dict:
    """Lift-off, landing and the contacts between them (``report``: the run's judge output,
    with ``wheels``); ``window`` (t_a, t_b): the plateau."""
    w = report["wheels"]
    lo, la = report.get("liftoff"), report.get("landing")
    t_lo = lo["t_s"] if lo else np.inf
    t_la = la["t_s"] if la else np.inf
    between = [iv for iv in w["contact_intervals"] if t_lo < iv[0] < t_la]
    on_plateau = [iv for iv in between if iv[1] > window[0] and iv[0] < window[1]]
    return {"liftoff": lo, "landing": la, "touchdowns_levitated": len(between),
            "contacts_levitated": between, "touchdowns_plateau": len(on_plateau),
            "last_contact_after_liftoff_s": between[-1][1] if between else None,
            "levitated": w.get("levitated"), "peak_wheel_force_n": w["peak_wheel_force_n"]}


def _coil_samples(ds, window, v):
    """(t - t_a, z, pitch) once per coil period T = p / v over ``window``, and T."""
    period = float(ds.attrs["pitch_m"]) / v
    tk = np.arange(window[0], window[1], period)
    t = ds.time.values
    return (tk - tk[0], np.interp(tk, t, ds["z"].values), np.interp(tk, t, ds["pitch"].values),
            period)


def _fitted(ds, window, v) -> list[dict]:
    """The two least damped modes of the plateau's free decay (module docstring), by f."""
    tk, z, p, period = _coil_samples(ds, window, v)
    from maglev_drake.studies.free_vibration import fit_modes

    modes, _ = fit_modes(tk, z - z.mean(), p - p.mean(), period, skip=SETTLE_S, order=5)
    least = sorted(modes, key=lambda m: -m["sigma_per_s"])[:2]
    return sorted(least, key=lambda m: m["f_hz"])


def _envelope(ds, window, sigma_least) -> dict:
    """Envelope rates of z and pitch over the plateau after :data:`SETTLE_S`, the smallest
    half-second mean of z's envelope relative to its first, and what the least damped mode
    (``sigma_least``) alone would leave over the same span."""
    d = ds.sel(time=slice(window[0] + SETTLE_S, window[1]))
    fs = spectra.sample_rate(ds)
    _, power = spectra.envelope_power(d["z"].values, fs)
    n = int(fs / 2)
    half = np.sqrt(power[: power.size // n * n].reshape(-1, n).mean(axis=1))
    return {"envelope_rate_per_s": {k: spectra.envelope_decay_rate(d[k].values, fs)
                                    for k in ("z", "pitch")},
            "envelope_floor_rel": float(half.min() / half[0]),
            "envelope_expected_rel": float(np.exp(sigma_least * 0.5 * (half.size - 1)))}


def plateau_decay(ds, cfg: Config, window, v, mmf_kat: float, levitated: bool) -> dict:
    """Envelope rates and fitted modes of the plateau against ``stability``'s (module
    docstring); the fit and the verdicts only when the vehicle stayed off its wheels there
    (``levitated``): a contact is no free vibration."""
    from maglev_drake.studies.stability import harmonic_modes

    pred = sorted(sorted(harmonic_modes(cfg, v, mmf_kat), key=lambda m: -m["sigma_per_s"])[:2],
                  key=lambda m: m["f_hz"])
    out = {"window_s": [window[0] + SETTLE_S, window[1]],
           "stability": [{"f_hz": m["f_hz"], "sigma_per_s": m["sigma_per_s"]} for m in pred],
           "envelope_rate_per_s": None, "fitted": None, "fit_agrees": None,
           "envelope_agrees": None}
    if window[1] - window[0] - SETTLE_S < MIN_FIT_S + 1.0:   # the envelope's 2 x 1 s trim
        return out
    out.update(_envelope(ds, window, max(m["sigma_per_s"] for m in pred)))
    fit = _fitted(ds, window, v) if levitated else None
    if fit is None:
        return out
    env = out["envelope_rate_per_s"]
    out["fitted"] = [{"f_hz": f["f_hz"], "sigma_per_s": f["sigma_per_s"],
                      "rel_diff": f["sigma_per_s"] / p["sigma_per_s"] - 1}
                     for f, p in zip(fit, pred)]
    out["fit_agrees"] = all(abs(f["rel_diff"]) <= RATE_TOL for f in out["fitted"])
    lo, hi = (sorted(m["sigma_per_s"] for m in pred)[i] for i in (0, -1))
    out["envelope_agrees"] = all(lo * (1 + RATE_TOL) <= r <= hi * (1 - RATE_TOL)
                                 for r in env.values()) if hi < 0 else False
    return out


def suspension_motion(ds, cfg: Config, free) -> dict | None:
    """Damper force and power, spring deflection over the run and while levitated (``free``:
    the samples without a wheel load); None for the rigid vehicle."""
    if "damper_force" not in ds:
        return None
    fd, pw = ds["damper_force"].values, ds["suspension_damper_power"].values.sum(axis=1)
    s = ds["spring_deflection"].values
    lev = s[free] if free.any() else s
    return {"damper_force_peak_n": float(np.abs(fd).max()),
            "damper_force_peak_levitated_n": float(np.abs(fd[free]).max()) if free.any() else None,
            "damper_power_mean_w": float(pw.mean()), "damper_power_peak_w": float(pw.max()),
            "spring_static_m": [float(x) for x in s[0]],
            "spring_min_m": float(s.min()), "spring_max_m": float(s.max()),
            "spring_levitated_m": [float(lev.min()), float(lev.max())],
            "stroke_m": float(cfg.suspension.stroke)}


def plateau_comfort(ds, window, stations) -> dict:
    """Wz and a_w at the body's centre, front and rear over the plateau ``window``."""
    d = ds.sel(time=slice(*window))
    return comfort_indices(d["z_ddot"].values, d["pitch_ddot"].values, spectra.sample_rate(ds),
                           stations)


def summarize(ds, report: dict, cfg: Config, profile, mmf_kat: float, stations) -> dict:
    """Everything of the module docstring for one run's record ``ds`` and its judge
    ``report``; plain values, JSON-ready."""
    a, b, v = plateau(profile)
    ev = events(report, (a, b))
    free = ds["wheel_force"].values <= 0
    whole = spectra.run_summary(ds)
    return {"status": str(ds.attrs.get("status", "ok")), "plateau_s": [a, b], "v_plateau_mps": v,
            **ev, "envelope_rate_whole_per_s": whole["envelope_rate_per_s"],
            "plateau": plateau_decay(ds, cfg, (a, b), v, mmf_kat, ev["touchdowns_plateau"] == 0),
            "energy_balance": report.get("energy_balance"),
            "suspension": suspension_motion(ds, cfg, free),
            "comfort": plateau_comfort(ds, (a, b), stations)}


# ------------------------------------------------------------------------------- run

def run_cure(cfg: Config, profile_text: str = PROFILE, mmf_kat: float = MMF, *,
             optimised: dict | None = None, irregular: bool = True, names=None,
             records: dict | None = None) -> dict:
    """Run and summarize every vehicle of :func:`vehicles` (``names``: a subset) on the
    profile, on the perfect line and (``irregular``) the 1 mm line. ``records`` maps
    ``(name, line)`` to a record (and its judge report) already made, e.g. the whole-run
    section's rigid run, which is then not run again.

    Returns ``{"profile", "mmf_kat", "stations_m", "optimised", "runs": {name: {line:
    summary}}, "records": {(name, line): Dataset}}``."""
    from maglev_drake.speed_profile import SpeedProfile

    cars = vehicles(cfg, optimised)
    names = list(cars) if names is None else list(names)
    stations = [float(max(cfg.vehicle.scm_x)), float(min(cfg.vehicle.scm_x))]
    profile = SpeedProfile.parse("profile", profile_text, cfg)
    lines = {"perfect": None}
    if irregular:
        lines["irregular"] = irregular_offsets(cfg)
    records = dict(records or {})
    runs = {}
    for name in names:
        for line, offsets in lines.items():
            if (name, line) not in records:
                r = whole_run(cars[name], profile, mmf_kat, offsets)
                records[name, line] = (r.dataset, r.report)
            ds, report = records[name, line]
            runs.setdefault(name, {})[line] = summarize(ds, report, cars[name], profile,
                                                        mmf_kat, stations)
    return {"profile": profile_text, "mmf_kat": mmf_kat, "stations_m": stations,
            "optimised": dict(OPTIMISED if optimised is None else optimised),
            "irregular": {"sigma_mm": IRREGULAR_SIGMA_MM, "seed": IRREGULAR_SEED}
            if irregular else None, "runs": runs, "records": records}


# ------------------------------------------------------------------------------- sweep

def stable_sweep(cfg: Config, out_dir, z0_mm, speeds, mmfs, duration: float,
                 engine: str = "compiled"):
    """The paper's §5.2 sweep (:func:`maglev_drake.studies.sweep.run_sweep`, coupled model) of
    the reference suspended vehicle, case by case on ``engine`` (compiled: the same records
    as the Drake diagram's, tests/test_compiled_engine_suspended.py); resumable in
    ``out_dir``."""
    from maglev_drake.studies.sweep import run_sweep

    return run_sweep(cfg.replace(suspension={"enabled": True}), out_dir, model="coupled",
                     z0_mm=np.asarray(z0_mm, float), speeds=np.asarray(speeds, float),
                     mmfs=np.asarray(mmfs, float), duration=duration, engine=engine)
