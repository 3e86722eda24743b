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

Verification (:func:`verify`): the best design's free vibration in the coupled time domain
(:func:`maglev_drake.studies.free_vibration.free_vibration`) at the speed of its worst growth
rate, from the periodic orbit (Newton shooting) and integrated on the compiled engine
(default) or in the Drake diagram (``engine``; the same equations and steps: the orbits agree
to ~1e-9 of the shooting's steps, the fits to ~1e-11), the fitted sigma of the two least
damped modes against the moving-frame prediction (10 %, or 0.01 1/s where |sigma| is small);
a suspended design runs on the suspended vehicle (:mod:`maglev_drake.studies.suspension_checks`),
a controlled one (``[control]``, skyhook or LQG) with its actuators' states in the shot state
on either engine.
The design map verifies its best point the same way on request (:func:`verify_best`, ``design
--vary ... --verify``).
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
               scheduler=None, engine: str = "compiled") -> None:
    """Refuse (exit 2, naming ``--maxiter``) an optimisation whose estimate (its
    :func:`evaluations` x speeds at the design map's rate, :func:`design.check_cost`, and the
    free-vibration check of the best design, :func:`verify_seconds`) is over the wall-time budget
    (``MAGLEV_DRAKE_MAX_WALL_S``)."""
    n = evaluations(len(bounds), settings)
    de.check_cost(cfg, list(bounds), n, len(speeds), workers, scheduler, "--maxiter",
                  settings["maxiter"], f"an optimisation (--popsize {settings['popsize']} x "
                  f"{len(bounds)} variables, {settings['maxiter']} generations)",
                  verify_seconds(cfg, settings["verify_duration"], speeds, engine))


def verify_seconds(cfg: Config, duration: float, speeds, engine: str = "compiled") -> float:
    """Wall-time estimate (s) of :func:`verify` for ``duration`` s at the fastest of ``speeds``
    on ``engine``: a coupled run's (:func:`~maglev_drake.studies.run_settings.run_cost`; the
    shooting, ~100 runs of one coil period, is of the same order); 0 for no check."""
    from maglev_drake.studies.run_settings import run_cost

    if duration <= 0:
        return 0.0
    return run_cost(cfg, "coupled", duration, 3, float(max(speeds)), engine)[1]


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
             progress: bool = False, engine: str = "compiled") -> dict:
    """Differential evolution over ``bounds`` ({name: (lo, hi)}); the best design's record,
    its overlay, the generations' history and the verification (JSON-able; its free
    vibration on ``engine``)."""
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
        out["verification"] = verify(design_cfg, rec, mmf, settings["verify_duration"], engine)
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


def verify(cfg: Config, rec: dict, mmf: float, duration: float,
           engine: str = "compiled") -> dict:
    """Free vibration of the design at its worst speed from its periodic orbit, shot and
    integrated by ``engine`` (compiled, the default, or drake: the same equations and steps,
    the ``[control]`` controller's actuator states in the shot state on both,
    :func:`~maglev_drake.studies.free_vibration.free_vibration`): the fitted sigma
    of the two least damped modes against the moving-frame prediction (10 %, or 0.01 1/s where
    |sigma| is small). A decaying design is run for at most skip + 5 / |sigma| (it has decayed
    by e^-5 there, still far above the periodic orbit's shooting residual)."""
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

        fv = suspended_free_vibration(cfg, v, mmf, duration=duration, skip=skip, engine=engine)
    else:
        fv = free_vibration(cfg, v, mmf, duration=duration, skip=skip, engine=engine)
    rows = []
    for p, f in zip(least, fv.modes):
        err = abs(f["sigma_per_s"] - p["sigma_per_s"])
        rows.append({"mode": p["mode"], "f_hz_predicted": p["f_hz"], "f_hz_fitted": f["f_hz"],
                     "sigma_predicted": p["sigma_per_s"], "sigma_fitted": f["sigma_per_s"],
                     "within_10pct": bool(err <= max(0.1 * abs(p["sigma_per_s"]), 0.01))})
    return {"done": True, "engine": engine, "v_mps": v, "duration_s": duration, "modes": rows,
            "agrees": bool(len(rows) == 2 and all(r["within_10pct"] for r in rows)),
            "fit_end_s": fv.fit_end_s, "wall_time_s": fv.wall_time_s}


def verify_best(cfg: Config, summary: dict, duration: float, engine: str = "compiled") -> dict:
    """:func:`verify` of a design map's best point (``summary`` of
    :func:`maglev_drake.studies.design.design_map`: the point meeting every constraint with the
    smallest max sigma), its design config from the point's realised values; ``done`` False
    with the reason where there is no such point or it levitates nowhere."""
    best = summary["best"]
    if best is None or best["max_sigma_per_s"] is None:
        return {"done": False, "engine": engine,
                "reason": "no point meets every constraint" if best is None
                else "the best point levitates at no speed"}
    design_cfg, _ = de.design_config(cfg, best["values"])
    out = verify(design_cfg, best, best["mmf_kat"], duration, engine)
    return {**out, "values": best["values"]}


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


# ----------------------------------------------------------------------------- --dof 6
# the dampers' upper bounds keep the bogies' own modes below critical damping (bogie roll on
# the magnets ~2.8e6 N m/rad with J_b = 60 kg m^2: c_roll 1.2e4 gives zeta ~0.5; bogie sway
# likewise): an overdamped bogie decays faster than the moving-frame route resolves
LATERAL_BOUNDS = {"suspension.k_y": (2e4, 2e6), "suspension.c_y": (0.0, 2e4),
                  "suspension.k_roll": (2e4, 5e6), "suspension.c_roll": (0.0, 1.2e4)}
LOG_VARIABLES = ("suspension.k_y", "suspension.k_roll")    # searched in log10
VARIANTS = {"guided": {"guide_wheels": {"enabled": True}, "ground": {"cross_connected": False}},
            "cross": {"guide_wheels": {"enabled": False}, "ground": {"cross_connected": True}}}
GRID = (2 * math.pi * 80.0, 161)     # GridResponse: Omega up to 80 Hz, every 0.5 Hz


def lateral_cases(cfg: Config, speeds, mmf: float) -> list[dict]:
    """Per speed of ``cfg`` (suspension on): the trim, the named vertical modes (the lateral keys
    do not move them), the lateral block's :class:`GridResponse` and, for the locked bogies,
    the least eigenvalue of M^-1 K(0) (< 0: statically unstable whatever the springs, see
    :func:`optimize_lateral`); ``levitates`` False where there is no trim."""
    from maglev_drake.studies import lateral_stability as ls
    from maglev_drake.studies.stability import coupled_trim, modes_at

    cases = []
    for v in speeds:
        trim = coupled_trim(cfg, v, mmf)
        if not trim["levitates"]:
            cases.append({"v_mps": float(v), "levitates": False})
            continue
        op = ls.LateralOperating(cfg, v, mmf, trim["z_scm_m"])
        grid = ls.GridResponse(op, *GRID)
        rigid = ls.lateral_stiffness(cfg, op, 0.0).real
        lam = np.linalg.eigvals(np.linalg.solve(ls.lateral_mass(cfg), rigid)).real
        cases.append({"v_mps": float(v), "levitates": True, "grid": grid,
                      "block": ls.SuspendedLateral(cfg),
                      "vertical": ls._vertical_named(cfg, modes_at(cfg, trim)),
                      "locked_lambda_min": float(lam.min())})
    return cases


def _lateral_zeta(cfg: Config, case: dict) -> tuple[float, float]:
    """(min zeta, max sigma) of the lateral modes of design ``cfg`` at ``case`` (surrogate
    response); where M^-1 K(0) has an eigenvalue lambda <= 0 (statically unstable) a penalty
    zeta -1 - min(1, -lambda / 1000 1/s^2), -1 where a root is not resolved
    (:func:`lateral_stability.resolved_modes`); sigma nan."""
    from maglev_drake.studies import lateral_stability as ls

    Kfun, M, _ = ls.suspended_lateral(cfg, case["grid"], case["block"].spring_matrices(cfg))
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M, Kfun(0.0).real)).real)
    if lam[0] <= 0:
        return -1.0 - min(1.0, -lam[0] / 1e3), math.nan
    found = ls.resolved_modes(Kfun, M)
    if any(r is None for r in found):
        return -1.0, math.nan
    zeta = [w.imag / abs(w) for w, _ in found]
    return float(min(zeta)), float(max(-w.imag for w, _ in found))


def _design(base: Config, names, x) -> Config:
    values = {n: float(10 ** xi if n in LOG_VARIABLES else xi) for n, xi in zip(names, x)}
    return base.replace(suspension={k.split(".", 1)[1]: v for k, v in values.items()})


def optimize_lateral(base: Config, speeds, mmf: float, settings: dict, bounds=None,
                     progress: bool = False) -> dict:
    """The lateral keys that maximise the least zeta of every mode over ``speeds``, one design
    per :data:`VARIANTS` entry. The vertical modes are fixed by the vertical keys (mirror
    symmetry: the lateral keys do not enter them), so the search maximises the least zeta of
    the lateral modes (-min zeta, the surrogate
    :class:`~maglev_drake.studies.lateral_stability.GridResponse` of each speed's trim) by
    differential evolution as :func:`optimize`; the design's least zeta over every mode is
    the smaller of that and the vertical modes'. Speeds where the locked
    bogies are statically unstable are left out of the search and reported: there no lateral
    spring helps (a motion with every bogie at rest relative to the body sees the rigid
    vehicle's K(0), the springs add nothing to it). Each best design is then judged by the
    exact route (:func:`lateral_stability.six_dof_map`)."""
    bounds = dict(LATERAL_BOUNDS if bounds is None else bounds)
    names = list(bounds)
    out = {"speeds_mps": [float(v) for v in speeds], "mmf_kat": float(mmf),
           "settings": settings, "variables": [{"name": n, "lo": bounds[n][0],
                                                "hi": bounds[n][1]} for n in names],
           "designs": {}}
    for key, changes in VARIANTS.items():
        cfg = base.replace(suspension={"enabled": True}, **changes)
        out["designs"][key] = _optimize_variant(cfg, names, bounds, speeds, mmf, settings,
                                                progress, key)
    return out


def _optimize_variant(cfg: Config, names, bounds, speeds, mmf, settings, progress, key):
    """One variant of :func:`optimize_lateral`: search, then the exact judgement."""
    import scipy.optimize

    cases = [c for c in lateral_cases(cfg, speeds, mmf) if c["levitates"]]
    static_bad = [c["v_mps"] for c in cases if c["locked_lambda_min"] <= 0]
    search = [c for c in cases if c["locked_lambda_min"] > 0]
    vertical = min((m["zeta"] for c in cases for m in c["vertical"]), default=math.inf)
    space = [(math.log10(lo), math.log10(hi)) if n in LOG_VARIABLES else (lo, hi)
             for n, (lo, hi) in bounds.items()]
    history = []

    def fun(x):
        return -min(_lateral_zeta(_design(cfg, names, x), c)[0] for c in search)

    def report(xk, convergence=None):
        history.append(float(fun(xk)))
        if progress:
            import sys
            print(f"optimize --dof 6 ({key}): generation {len(history)}, -min zeta "
                  f"{history[-1]:+.5f}", file=sys.stderr, flush=True)

    if search:
        res = scipy.optimize.differential_evolution(
            fun, space, maxiter=settings["maxiter"], popsize=settings["popsize"],
            seed=settings["seed"], polish=False, tol=1e-6, callback=report)
        x, surrogate = res.x, min(-float(res.fun), vertical)
    else:
        x, surrogate = np.array([np.mean(s) for s in space]), None
    design = _design(cfg, names, x)
    return {"changes": VARIANTS[key], "overlay": design_overlay(design),
            "values": {n: float(getattr(design.suspension, n.split(".", 1)[1])) for n in names},
            "surrogate_min_zeta": surrogate, "generations": history,
            "statically_unstable_mps": static_bad,
            "wheel_stiffness_needed": wheel_stiffness_needed(cfg, cases) if static_bad else None,
            "exact": judge_lateral(design, speeds, mmf, settings["zeta_target"])}


def judge_lateral(cfg: Config, speeds, mmf: float, zeta_target: float) -> dict:
    """The exact 6-DOF modes of design ``cfg`` (:func:`lateral_stability.six_dof_map`):
    ``worst_sigma_per_s``, ``min_zeta``, per mode name its least zeta and largest sigma,
    ``no_mode`` rows, ``all_decay`` and ``meets_zeta_target`` (every mode at every levitating
    speed)."""
    from maglev_drake.studies.lateral_stability import six_dof_map

    m = six_dof_map(cfg, speeds, [mmf])
    by = {}
    for r in m["modes"]:
        d = by.setdefault(r["name"], {"min_zeta": math.inf, "max_sigma_per_s": -math.inf})
        if r["sigma_per_s"] is not None:
            d["min_zeta"] = min(d["min_zeta"], r["zeta"])
            d["max_sigma_per_s"] = max(d["max_sigma_per_s"], r["sigma_per_s"])
    zetas = [r["zeta"] for r in m["modes"] if r["zeta"] is not None]
    no_mode = [{k: r[k] for k in ("v_mps", "name", "reason")} for r in m["modes"]
               if r["sigma_per_s"] is None]
    ok = bool(zetas) and not no_mode
    return {"worst_sigma_per_s": m["worst_sigma_per_s"], "min_zeta": min(zetas, default=None),
            "modes": by, "no_mode": no_mode, "all_decay": ok and m["worst_sigma_per_s"] < 0,
            "meets_zeta_target": ok and min(zetas) >= zeta_target,
            "levitating_speeds_mps": sorted({t["v_mps"] for t in m["trim"]
                                             if t["z_mm"] is not None}),
            "rows": m["modes"]}


def wheel_stiffness_needed(cfg: Config, cases) -> dict:
    """Where the locked bogies are statically unstable: the least lateral stiffness per guide
    wheel (at the reference wheels' places, ``guide_wheels.x, z``) that gives the rigid
    vehicle's M^-1 K(0) positive eigenvalues at every such speed (bisection to 1 %; None if
    1e12 N/m does not), N/m, with the reference wheels' ``guide_wheels.lateral_stiffness``."""
    from maglev_drake.config import reference_dict
    from maglev_drake.studies import lateral_stability as ls

    Kw, _ = ls.wheel_matrices(cfg.replace(guide_wheels={"enabled": True,
                                                        "lateral_stiffness": 1.0}))
    M = ls.lateral_mass(cfg)
    need = 0.0
    for c in (c for c in cases if c["locked_lambda_min"] <= 0):
        K = ls.lateral_stiffness(cfg, c["grid"], 0.0).real

        def stable(k):
            return np.linalg.eigvals(np.linalg.solve(M, K + k * Kw)).real.min() > 0
        lo, hi = 0.0, 1e3
        while not stable(hi):
            if hi >= 1e12:
                return {"per_wheel_n_per_m": None, "wheels": len(cfg.guide_wheels.x)}
            lo, hi = hi, 10 * hi
        while hi - lo > 0.01 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if stable(mid) else (mid, hi)
        need = max(need, hi)
    return {"per_wheel_n_per_m": need, "wheels": len(cfg.guide_wheels.x),
            "reference_n_per_m": float(reference_dict()["guide_wheels"]["lateral_stiffness"])}


def design_overlay(cfg: Config) -> dict:
    """The sections and keys of ``cfg`` that differ from the shipped reference (and
    ``suspension.enabled``): the TOML that gives back ``cfg`` with ``--config``."""
    from maglev_drake.config import reference_dict

    ref, mine = reference_dict(), cfg.to_dict()
    ov = {s: {k: v for k, v in keys.items() if ref[s].get(k) != v and
              not (isinstance(v, (list, tuple)) and list(map(_plain, v)) == ref[s].get(k))}
          for s, keys in mine.items()}
    ov["suspension"]["enabled"] = cfg.suspension.enabled
    return {s: keys for s, keys in ov.items() if keys}


def _plain(x):
    return list(x) if isinstance(x, (list, tuple)) else x


def write_lateral_designs(res: dict, out_dir, command: str) -> list[Path]:
    """Per variant DIR/design_<variant>.toml (loadable with --config) and
    DIR/lateral_design_<variant>.json (its results, the settings and ``command``)."""
    from maglev_drake.inputs import to_json
    from maglev_drake.studies.sweep import _write_atomic

    out = Path(out_dir)
    paths = []
    common = {k: v for k, v in res.items() if k != "designs"}
    for key, d in res["designs"].items():
        ex = d["exact"]
        note = (f"maglev-drake design --optimize --dof 6 ({key}): {d['values']}\n"
                f"worst sigma {ex['worst_sigma_per_s']} 1/s, min zeta {ex['min_zeta']} over "
                f"{res['speeds_mps'][0]:g}-{res['speeds_mps'][-1]:g} m/s at "
                f"{res['mmf_kat']:g} kAt")
        paths.append(out / f"design_{key}.toml")
        _write_atomic(paths[-1], de.toml_text(d["overlay"], note))
        paths.append(out / f"lateral_design_{key}.json")
        _write_atomic(paths[-1], to_json({"command": command, "variant": key, **common, **d},
                                         indent=1))
    return paths
