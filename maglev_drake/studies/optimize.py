"""The design optimiser: the most damped design inside bounds, under the design constraints.

Objective (minimised): -min zeta, the smallest damping ratio of every mode at every levitating
speed of the map's speeds (so the optimiser maximises the worst mode's damping; the default
target is every zeta >= 1 %, so that speeds between the grid points are covered too), plus
penalties for the constraints of :class:`maglev_drake.studies.design.Constraints`, each scaled
so that a violation outweighs any damping gain: height at 14 m/s outside the window (0.1 per
mm), drag over the limit (1 per limit), static spring deflection over the stroke (1 per
stroke), SCM windings outside the car or an invalid config (overlapping SCMs: 10), no
levitation at 14 m/s (10), no levitating speed at all (20).

Why scipy's ``differential_evolution`` (and not SLSQP, optuna or pymoo): the objective is a
minimum over speeds and modes (non-smooth where the worst mode or speed changes), the SCM
positions and coupling geometries are rounded to grids (piecewise constant), and some designs
do not levitate (no value at all): a gradient method's finite differences break on all
three. Differential evolution needs only values, handles bounds natively, evaluates a whole
generation at once (``vectorized=True``: the population goes to the worker processes or the
Dask cluster of the design maps in one batch) and is deterministic for a seed; it is in scipy
(no new dependency), where pymoo or optuna would add a dependency for the same derivative-free
search. ``polish`` is off (its L-BFGS-B would difference the rounded variables).

Default variables (:data:`DEFAULT_BOUNDS`; the suspension variables turn the secondary
suspension on): ``bogie_spacing`` 0.36-1.14 m, ``ground.time_constant`` 10-50 ms,
``suspension.k_z`` 100-1000 kN/m and ``suspension.c_z`` 0-30 kN s/m per bogie and side (the
other ``[suspension]`` keys as configured). Any other named variable can be given with
``--vary NAME=LO:HI`` (``ground.lateral_gap`` is rounded to 1 mm and ``scm_length`` to 5 mm
there: each coupling geometry is a table of ~22 MB in the cache). Points are cached in
``DIR/points`` like a map, so a rerun with the same settings resumes.

Verification (:func:`verify`): the best design's free vibration in the coupled time-domain
Drake diagram (:func:`maglev_drake.studies.free_vibration.free_vibration`) at the speed of its
worst growth rate, the fitted sigma of the two least damped modes against the moving-frame
prediction (10 %, or 0.01 1/s where |sigma| is small); a suspended design runs in the
suspended diagram (:mod:`maglev_drake.studies.suspension_checks`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from maglev_drake.config import Config, ConfigError
from maglev_drake.studies import design as de

DEFAULT_BOUNDS = {"bogie_spacing": (0.36, 1.14), "ground.time_constant": (0.010, 0.050),
                  "suspension.k_z": (1e5, 1e6), "suspension.c_z": (0.0, 3e4)}
# rounding of variables the optimiser proposes (m): coupling geometries limited to a few
ROUND = {"ground.lateral_gap": 1e-3, "scm_length": 5e-3}


def parse_bounds(texts) -> dict:
    """``--vary NAME=LO:HI`` (``:N`` ignored) -> {name: (lo, hi)} with LO < HI."""
    out = {}
    for text in texts:
        name, lo, hi, _ = de.parse_vary(text, need_n=False)
        if not lo < hi:
            raise ConfigError("--vary", text, "with --optimize must be NAME=LO:HI, LO < HI")
        if name == "mmf_kat":
            raise ConfigError("--vary", text, "mmf_kat is an operating point, not a design "
                                              "variable of the optimiser: use --mmf")
        if name in out:
            raise ConfigError("--vary", text, f"{name} is given twice")
        out[name] = (lo, hi)
    return out


def check_settings(maxiter, popsize, seed, zeta_target, verify_duration) -> dict:
    """The optimiser's settings, checked (ConfigError naming the option)."""
    from maglev_drake.inputs import check_count

    check_count("--maxiter", maxiter, 1, 1000)
    check_count("--popsize", popsize, 2, 100)
    check_count("--seed", seed, 0, 2**31 - 1)
    if not (math.isfinite(zeta_target) and 0 <= zeta_target < 1):
        raise ConfigError("--zeta-target", zeta_target, "must be a damping ratio in [0, 1)")
    if not (math.isfinite(verify_duration) and (verify_duration == 0 or
                                                4.0 <= verify_duration <= 600)):
        raise ConfigError("--verify-duration", verify_duration,
                          "must be 0 (no check) or a time in [4, 600] s")
    return {"maxiter": maxiter, "popsize": popsize, "seed": seed, "zeta_target": zeta_target,
            "verify_duration": verify_duration}


def evaluations(n_vars: int, settings: dict) -> int:
    """Design points :func:`optimize` evaluates at most: scipy's differential evolution with
    ``popsize`` x ``n_vars`` members, its initial population and ``maxiter`` generations, then
    the best design once more."""
    return (settings["maxiter"] + 1) * settings["popsize"] * n_vars + 1


def check_cost(cfg: Config, bounds: dict, speeds, settings: dict, workers: int,
               scheduler=None) -> None:
    """Refuse (exit 2, naming ``--maxiter``) an optimisation whose estimate (its
    :func:`evaluations` x speeds at the design map's rate, :func:`design.check_cost`, and the
    free-vibration check of the best design, :func:`run_cost`) is over the wall-time budget
    (``MAGLEV_DRAKE_MAX_WALL_S``)."""
    from maglev_drake.studies.run_settings import run_cost

    n = evaluations(len(bounds), settings)
    verify_s = (run_cost(cfg, "coupled", settings["verify_duration"], 3, float(max(speeds)))[1]
                if settings["verify_duration"] > 0 else 0.0)
    de.check_cost(cfg, list(bounds), n, len(speeds), workers, scheduler, "--maxiter",
                  settings["maxiter"], f"an optimisation (--popsize {settings['popsize']} x "
                  f"{len(bounds)} variables, {settings['maxiter']} generations)", verify_s)


def penalty(rec: dict, con: de.Constraints) -> float:
    """Constraint penalty of a point record (module docstring); 0 when every one is met."""
    if not rec["valid"]:
        return 30.0
    if not rec["levitates"]:
        return 20.0
    p = 0.0
    z, drag = rec.get("z_14_mm"), rec.get("drag_14_n")
    if z is None:
        p += 10.0
    else:
        p += 0.1 * (max(con.z_min_mm - z, 0.0) + max(z - con.z_max_mm, 0.0))
        p += max(drag / con.drag_max_n - 1.0, 0.0)
    if rec["scm_extent_m"] > 0.5 * con.car_length_m:
        p += 10.0
    if rec.get("stroke_m") is not None and rec.get("deflection_14_mm") is not None:
        p += max(rec["deflection_14_mm"] / (1e3 * rec["stroke_m"]) - 1.0, 0.0)
    return p


def objective(rec: dict, con: de.Constraints) -> float:
    """-min zeta + penalty (module docstring)."""
    z = rec.get("min_zeta")
    return (0.0 if z is None else -z) + penalty(rec, con)


def _values(names, x) -> dict:
    out = {}
    for n, v in zip(names, x):
        step = ROUND.get(n)
        out[n] = float(np.round(v / step) * step) if step else float(v)
    return out


def optimize(cfg: Config, bounds: dict, speeds, mmf: float, con: de.Constraints,
             settings: dict, out_dir, workers: int = 1, scheduler: str | None = None,
             progress: bool = False) -> dict:
    """Differential evolution over ``bounds`` ({name: (lo, hi)}); the best design's record,
    its overlay, the generations' history and the verification (JSON-able)."""
    import scipy.optimize

    names = list(bounds)
    cache = Path(out_dir) / "points"
    history = []

    def fun(xs):
        pts = [_values(names, x) for x in np.atleast_2d(xs.T)]
        recs = de.evaluate_many(cfg, pts, speeds, mmf, workers, scheduler, cache)
        vals = [objective(r, con) for r in recs]
        history.append({"evaluations": len(pts), "best_objective": float(min(vals))})
        if progress:
            import sys
            print(f"optimize: generation {len(history)}, best -min zeta + penalty "
                  f"{min(vals):+.5f}", file=sys.stderr, flush=True)
        return np.asarray(vals)

    res = scipy.optimize.differential_evolution(
        fun, [bounds[n] for n in names], maxiter=settings["maxiter"],
        popsize=settings["popsize"], seed=settings["seed"], polish=False, vectorized=True,
        updating="deferred", tol=1e-6)
    best_values = _values(names, res.x)
    rec = de.evaluate_many(cfg, [best_values], speeds, mmf, 1, None, cache)[0]
    rec["constraints"] = de.check_constraints(rec, con)
    design_cfg, _ = de.design_config(cfg, best_values)
    ov, _ = de.overlay(cfg, best_values)
    stable = rec["max_sigma_per_s"] is not None and rec["max_sigma_per_s"] < 0
    out = {"variables": [{"name": n, "unit": de.VARIABLES[n].unit, "lo": bounds[n][0],
                          "hi": bounds[n][1]} for n in names],
           "speeds_mps": [float(v) for v in speeds], "mmf_kat": float(mmf),
           "constraints": vars(con), "settings": settings,
           "best": rec, "overlay": ov, "objective": float(res.fun),
           "stable": bool(stable),
           "meets_zeta_target": bool(rec["min_zeta"] is not None
                                     and rec["min_zeta"] >= settings["zeta_target"]),
           "evaluations": int(sum(h["evaluations"] for h in history)),
           "generations": history}
    out["diagnosis"] = diagnose(design_cfg, rec, mmf, con) if not stable else None
    if settings["verify_duration"] > 0 and rec["max_sigma_per_s"] is not None:
        out["verification"] = verify(design_cfg, rec, mmf, settings["verify_duration"])
    else:
        out["verification"] = {"done": False, "reason": "skipped (--verify-duration 0)"
                               if settings["verify_duration"] == 0 else "no levitating speed"}
    return out


def diagnose(cfg: Config, rec: dict, mmf: float, con: de.Constraints) -> dict:
    """Evidence when the best design is not stable: the margin, the binding constraint and
    the skyhook damping that design still needs (against the rigid reference's 529 N s/m)."""
    from maglev_drake.studies.stability import min_damping

    cons = rec["constraints"]
    binding = [k for k, ok in cons.items() if k != "ok" and not ok]
    out = {"best_max_sigma_per_s": rec["max_sigma_per_s"], "best_min_zeta": rec["min_zeta"],
           "violated_constraints": binding, "skyhook_c_for_zeta0_ns_per_m": None,
           "skyhook_at_v_mps": None, "rigid_reference_skyhook_ns_per_m": 529.0}
    if rec["levitating_speeds_mps"]:
        try:
            need = min_damping(cfg, rec["levitating_speeds_mps"], [mmf], zeta_min=0.0)
        except ValueError as e:  # more than the search's c_max
            out["skyhook_note"] = str(e)
        else:
            out.update(skyhook_c_for_zeta0_ns_per_m=need["c_ns_per_m"],
                       skyhook_at_v_mps=need["v_mps"])
    return out


def verify(cfg: Config, rec: dict, mmf: float, duration: float) -> dict:
    """Free vibration of the design in the coupled Drake diagram at its worst speed: the
    fitted sigma of the two least damped modes against the moving-frame prediction (10 %, or
    0.01 1/s where |sigma| is small). A decaying design is run for at most skip + 5 / |sigma|
    (it has decayed by e^-5 there, still far above the periodic orbit's shooting residual)."""
    from maglev_drake.studies.free_vibration import free_vibration
    from maglev_drake.studies.stability import harmonic_modes

    v = rec["v_max_sigma_mps"]
    pred = harmonic_modes(cfg, v, mmf)
    least = sorted(sorted(pred, key=lambda m: -m["sigma_per_s"])[:2], key=lambda m: m["f_hz"])
    skip = 2.0 if cfg.suspension.enabled else 0.5
    slowest = max(m["sigma_per_s"] for m in least)
    if slowest < 0:
        duration = min(duration, skip + max(4.0, 5.0 / abs(slowest)))
    if cfg.suspension.enabled:
        from maglev_drake.studies.suspension_checks import suspended_free_vibration

        fv = suspended_free_vibration(cfg, v, mmf, duration=duration, skip=skip)
    else:
        fv = free_vibration(cfg, v, mmf, duration=duration, skip=skip)
    rows = []
    for p, f in zip(least, fv.modes):
        err = abs(f["sigma_per_s"] - p["sigma_per_s"])
        rows.append({"mode": p["mode"], "f_hz_predicted": p["f_hz"], "f_hz_fitted": f["f_hz"],
                     "sigma_predicted": p["sigma_per_s"], "sigma_fitted": f["sigma_per_s"],
                     "within_10pct": bool(err <= max(0.1 * abs(p["sigma_per_s"]), 0.01))})
    return {"done": True, "v_mps": v, "duration_s": duration, "modes": rows,
            "agrees": bool(len(rows) == 2 and all(r["within_10pct"] for r in rows)),
            "fit_end_s": fv.fit_end_s}


def write_design(cfg: Config, res: dict, out_dir) -> list[Path]:
    """DIR/design.toml (the overlay, loadable with --config) and DIR/design.json."""
    from maglev_drake.inputs import to_json
    from maglev_drake.studies.sweep import _write_atomic

    out = Path(out_dir)
    b = res["best"]
    note = (f"maglev-drake design --optimize: best design {b['values']}\n"
            f"max sigma {b['max_sigma_per_s']} 1/s, min zeta {b['min_zeta']} over "
            f"{res['speeds_mps'][0]:g}-{res['speeds_mps'][-1]:g} m/s at {res['mmf_kat']:g} kAt")
    _write_atomic(out / "design.toml", de.toml_text(res["overlay"], note))
    _write_atomic(out / "design.json", to_json(res, indent=1))
    return [out / "design.toml", out / "design.json"]
