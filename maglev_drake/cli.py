"""maglev-drake: the EDS maglev vehicle over figure-eight ground coils, on Drake.

Run 'maglev-drake COMMAND --help' for a command's options. Every command takes --config FILE
(a TOML file layered over the reference vehicle: give only the keys you change) and --debug;
every input is checked before any work. Progress goes to stderr, results to stdout (--json:
one JSON object).

Exit status: 0 success; 1 a run stopped early (vehicle out of range, touchdown, solver
failure), its data kept; 2 bad input: one line naming the option or key, its value and what
is allowed (also for inputs whose estimated memory or time is over the limit); 3 an internal
error (a bug: one line, --debug shows the traceback).

Documentation: the user guide's page of each command (make docs builds the site from docs/).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import importlib
import math
import sys
import threading
import traceback
import warnings
from pathlib import Path

import numpy as np

from maglev_drake import __version__
from maglev_drake.config import ConfigError, check_damping, load_config
from maglev_drake.inputs import (RunStopped, check_duration, check_lateral_offsets, check_mmf,
                                 check_out_dir, check_out_file, check_speed, to_json)

# Option name shown in errors, per parameter of the study functions (simulate, sweep).
OPTION_NAMES = {"v": "--v", "mmf_kat": "--mmf", "z0_mm": "--z0-mm", "duration": "--duration",
                "model": "--model", "dof": "--dof", "out_dir": "--out", "speeds": "--v",
                "mmfs": "--mmf", "workers": "--workers", "scheduler": "--scheduler",
                "damping": "--damping"}
# File types `simulate --out` can write.
RUN_SUFFIXES = (".nc", ".mat")  # .mat: studies/matlab.py


def _forces(args) -> int:
    from maglev_drake.output.report import write_forces

    cfg = args.cfg
    out = check_out_dir("--out", args.out)
    write_forces(cfg, out)
    print(f"wrote {out}/force_tables.nc, fig05_line_forces.png, fig05b_steady_forces.png, "
          "fig07_equilibrium.png, equilibrium.json")
    return 0


def _equilibrium(args) -> int:
    from maglev_drake.em.equilibrium import equilibrium_table
    from maglev_drake.em.force_tables import load_tables

    cfg = args.cfg
    tables = load_tables(cfg, progress=True)  # tqdm writes to stderr
    eq = equilibrium_table(tables, cfg.vehicle.mass, cfg.vehicle.gravity)
    if args.json:
        print(to_json(eq))
        return 0
    print(f"theory equilibrium z0 (mm), weight m g = {eq['weight_N']:.0f} N")
    print("  v (m/s) " + "".join(f"{m:>10.0f} kAt" for m in tables.mmf.values))
    for v in tables.v.values:
        row = [r for r in eq["z0_mm"] if r["v_mps"] == v]
        print(f"  {v:7.1f} " + "".join(
            f"{'none' if r['z0_mm'] is None else format(r['z0_mm'], '.2f'):>14}" for r in row))
    return 0


MEAN_MODES_LABEL = "mean-force model: the paper's quasi-static approximation (zeta = 0)"


def _modes(args) -> int:
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.lateral_stability import two_wall_curves
    from maglev_drake.studies.modes import NoTrim, hand_modes, linearize_modes

    cfg = args.cfg
    _require(cfg, "modes", args.model, args.dof, check_damping("--damping", args.damping))
    v, mmf = check_speed("--v", args.v, cfg), check_mmf("--mmf", args.mmf)
    if args.model == "coupled":
        return _modes_coupled(cfg, args)
    curves = curves_for(cfg, v, mmf)
    try:
        if cfg.suspension.enabled:
            return _modes_suspended(cfg, curves, args)
        if args.dof == 6:
            curves = two_wall_curves(cfg, v, mmf, curves)
        table = linearize_modes(cfg, curves, args.dof)
        hand = hand_modes(cfg, curves)
    except NoTrim as e:
        raise ConfigError("--mmf", mmf, f"{e}: choose another --mmf or --v (or vehicle.mass)",
                          {"--v": v}) from None
    out = {"v_mps": v, "mmf_kat": mmf, "model": MEAN_MODES_LABEL, **table.to_dict(),
           "hand_2dof_freq_hz": [float(f) for f in hand]}
    if args.json:
        print(to_json(out))
        return 0
    print(MEAN_MODES_LABEL)
    print(f"trim: z = {table.z_eq * 1e3:.3f} mm (down), pitch = {table.pitch_eq * 1e3:.4f} mrad "
          f"(v = {args.v} m/s, MMF = {args.mmf} kAt, {args.dof}-DOF)")
    print(f"  {'mode':>4} {'eigenvalue':>26} {'f (Hz)':>8} {'zeta':>9} {'heave':>7} {'pitch':>7}"
          f" {'hand f (Hz)':>11}")
    for k, (m, fh) in enumerate(zip(table.modes, out["hand_2dof_freq_hz"]), 1):
        lam = f"{m.eigenvalue.real:+.4g} {m.eigenvalue.imag:+.5g}j"
        print(f"  {k:>4} {lam:>26} {m.freq_hz:8.4f} {m.damping_ratio:9.2e} {m.heave:7.3f} "
              f"{m.pitch:7.3f} {fh:11.4f}")
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    print(f"  heave: body-origin z share; pitch: rad, scaled so heave^2 + ({lever} m pitch)^2 = 1")
    for m in out["lateral_modes"]:
        print(f"  {m['name']:>6} {m['freq_hz']:8.4f} Hz, zeta {m['damping_ratio']:9.2e} (both "
              f"walls' static stiffness{', guide wheels' if cfg.guide_wheels.enabled else ''})")
    return 0


def _modes_suspended(cfg, curves, args) -> int:
    """Mean-force modes of the suspended vehicle (body, bogies) at one point."""
    from maglev_drake.studies.modes import suspended_modes

    label = ("mean-force model (the paper's quasi-static springs) on the suspended vehicle: "
             "zeta from the suspension dampers")
    out = {"v_mps": args.v, "mmf_kat": args.mmf, "model": label,
           **suspended_modes(cfg, curves)}
    if args.json:
        print(to_json(out))
        return 0
    tr = out["trim"]
    print(label)
    print(f"trim: body z = {tr['z_m'] * 1e3:.3f} mm (down), pitch = {tr['pitch_rad'] * 1e3:.4f} "
          f"mrad, bogie sliders s_b (mm, up the body's z): " + ", ".join(f"{1e3 * d:+.3f}"
                                                    for d in tr["bogie_offsets_m"]))
    print(f"  {'mode':>14} {'f (Hz)':>8} {'zeta':>9}")
    for m in out["modes"]:
        print(f"  {m['name']:>14} {m['freq_hz']:8.4f} {m['damping_ratio']:9.2e}")
    if out["real_eigenvalues"]:
        print("  overdamped (1/s): " + ", ".join(f"{e:.4g}" for e in out["real_eigenvalues"]))
    return 0


def _modes_coupled(cfg, args) -> int:
    """Floquet modes of the coupled Drake model (coil currents as state) at one point."""
    from maglev_drake.studies.floquet import NoLevitation, floquet_modes

    if args.dof == 6:
        return _modes_two_wall(cfg, args)
    _working(f"Floquet analysis of the coupled model at {args.v:g} m/s, {args.mmf:g} kAt")
    try:
        if cfg.suspension.enabled:
            from maglev_drake.studies.suspension_checks import suspended_floquet_modes

            res = suspended_floquet_modes(cfg, args.v, args.mmf)
        else:
            res = floquet_modes(cfg, args.v, args.mmf, args.damping, args.dof)
    except NoLevitation as e:  # like `stability`: a point without a trim has null modes
        if args.json:
            print(to_json({"v_mps": args.v, "mmf_kat": args.mmf,
                              "damping_ns_per_m": args.damping, "dof": args.dof,
                              "levitates": False, "trim": None,
                              "modes": [{"mode": k, "f_hz": None, "sigma_per_s": None,
                                         "zeta": None, "shape": None} for k in (1, 2)]}))
        else:
            print(f"coupled model, v = {args.v} m/s, MMF = {args.mmf} kAt: no modes ({e})")
        return 0
    out = res.to_dict()
    if cfg.control.enabled:
        out["control"] = _control_block(cfg, [args.mmf])
    if args.json:
        print(to_json(out))
        return 0
    tr = res.trim
    print(f"coupled model (coil currents as state), Floquet analysis of the Drake diagram; "
          f"v = {args.v} m/s, MMF = {args.mmf} kAt, skyhook c = {args.damping:g} N s/m, "
          f"{args.dof}-DOF" + (", [control] on" if cfg.control.enabled else ""))
    print(f"periodic orbit (coupled trim): mean z = {tr['z_m'] * 1e3:.3f} mm (down), mean pitch = "
          f"{tr['pitch_rad'] * 1e3:.4f} mrad; period {res.period_s * 1e3:.3f} ms in "
          f"{res.steps_per_period} RK5 steps, {res.wall_time_s:.2f} s")
    print(f"  {'mode':>4} {'f (Hz)':>8} {'sigma (1/s)':>12} {'zeta':>10} {'heave':>7} {'pitch':>7}"
          f" {'|z/pitch| (mm/mrad)':>20} {'phase (deg)':>11}")
    for m in res.modes:
        sh = m["shape"]
        print(f"  {m['mode']:>4} {m['f_hz']:8.4f} {m['sigma_per_s']:+12.4f} {m['zeta']:+10.5f} "
              f"{sh['heave']:7.3f} {sh['pitch']:7.3f} {sh['heave_per_pitch_m_per_rad']:20.4f} "
              f"{sh['phase_deg']:+11.1f}")
    print("  sigma > 0: growing. heave, pitch: as the mean-force table (l = max |X_i|); "
          "phase: of heave relative to pitch")
    return 0


def _working(what: str) -> None:
    """One progress line on a terminal's stderr before a computation of a few seconds without
    a bar (not when stderr is a file or a pipe: there, an error stays the only line)."""
    if sys.stderr.isatty():
        print(f"maglev-drake: {what} ...", file=sys.stderr, flush=True)


def _control_block(cfg, mmfs) -> dict:
    """The closed loop's settings for a JSON summary (dynamics/control_law.py); the LQG
    controller's gains per MMF (dynamics/gain_schedule.py)."""
    from maglev_drake.studies.stability import lqg_schedule

    block = dataclasses.asdict(cfg.control)
    if cfg.control.kind == "lqg":
        block["schedule"] = [lqg_schedule(cfg, float(m)).to_dict() for m in mmfs]
    return block


def _modes_two_wall(cfg, args) -> int:
    """Floquet modes (heave, pitch, sway, roll, yaw) of the two-wall coupled Drake diagram."""
    from maglev_drake.studies.floquet import NoLevitation
    from maglev_drake.studies.lateral_floquet import two_wall_modes

    _working(f"Floquet analysis of the two-wall model at {args.v:g} m/s, {args.mmf:g} kAt")
    try:
        out = two_wall_modes(cfg, args.v, args.mmf)
    except NoLevitation as e:  # like `stability`: a point without a trim has null modes
        out = {"v_mps": args.v, "mmf_kat": args.mmf, "dof": 6, "levitates": False,
               "trim": None, "reason": str(e), "modes": []}
    if args.json:
        print(to_json(out))
        return 0
    if not out["levitates"]:
        print(f"coupled two-wall model, v = {args.v} m/s, MMF = {args.mmf} kAt: no modes "
              f"({out['reason']})")
        return 0
    tr = out["trim"]
    print(f"{out['model']}; v = {args.v} m/s, MMF = {args.mmf} kAt, 6-DOF, cross-connected "
          f"{'yes' if out['cross_connected'] else 'no'}, guide wheels "
          f"{'on' if out['guide_wheels'] else 'off'}")
    print(f"periodic orbit at x = {tr['at_x_m']:g} m: z = {tr['z_m'] * 1e3:.3f} mm (down), "
          f"pitch = {tr['pitch_rad'] * 1e3:.4f} mrad; period {out['period_s'] * 1e3:.3f} ms in "
          f"{out['steps_per_period']} RK5 steps, {out['wall_time_s']:.2f} s")
    print(f"  {'mode':>6} {'f (Hz)':>8} {'sigma (1/s)':>12} {'zeta':>10}")
    for m in out["modes"]:
        print(f"  {m['name']:>6} {m['f_hz']:8.4f} {m['sigma_per_s']:+12.4f} {m['zeta']:+10.5f}")
    print("  sigma > 0: growing; names by the largest share (heave, l pitch; y, b roll, l yaw)")
    return 0


def _modes_args(p):
    p.add_argument("--v", type=float, default=14.0, help="speed, m/s (default 14)")
    p.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt (default 310)")
    p.add_argument("--dof", type=int, choices=[3, 6], default=3)
    p.add_argument("--model", choices=["mean", "coupled"], default="mean",
                   help="mean: mean-force springs, Drake Linearize (the paper's quasi-static "
                        "approximation, default); coupled: Floquet modes of the coupled model")
    p.add_argument("--damping", type=float, default=0.0,
                   help="skyhook damping c per SCM position and side, N s/m (coupled only)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _simulate(args) -> int:
    cfg = args.cfg
    _unused(cfg, args)
    m = _case_model(cfg, args, "simulate")
    if args.out:
        check_out_file("--out", args.out, RUN_SUFFIXES)
    z0_mm = _run_start(cfg, args, m)   # the options checked: now the run's modules
    from maglev_drake.studies.lateral_simulate import check_lateral0
    from maglev_drake.studies.simulate import RunOptions, run_summary, run_vehicle, save_run

    lateral0 = check_lateral0(cfg, m.force, m.dof, args.y0_mm, args.roll0_mrad, args.yaw0_mrad)
    res = run_vehicle(m, args.mmf, z0_mm, args.duration,
                      RunOptions(progress=True, lateral0=lateral0))   # stderr
    if args.out:
        save_run(res, args.out)
    summary = run_summary(res, _modal_hz(cfg, args) if args.model != "coupled" else None)
    if "roll" in res.dataset:
        from maglev_drake.studies.lateral_simulate import lateral_summary

        summary["lateral"] = lateral_summary(res.dataset)
    if args.json:
        print(to_json(summary))
    else:
        _print_run(args, res, summary, z0_mm)
    if res.status != "ok":
        raise RunStopped(f"{res.status}: {res.message}" + (f" (data up to then in {args.out})"
                                                          if args.out else ""))
    return 0


# The text summary of a run: (JSON key, label, scale to the unit shown, unit)
RUN_METRICS = (("z_mean", "z mean", 1e3, "mm"), ("z_amp", "z amp", 1e3, "mm"),
               ("pitch_mean", "pitch mean", 1e3, "mrad"), ("pitch_amp", "pitch amp", 1e3, "mrad"))


def _print_run(args, res, summary, z0_mm) -> None:
    """The text summary of a simulate run: every number with its unit; a beat or modal peaks
    the record cannot resolve as a warning line."""
    start = "at rest on the wheels" if z0_mm is None else f"z(0) = {z0_mm:g} mm (down)"
    drive = f"profile {args.profile}" if args.profile else f"v = {args.v:g} m/s"
    print(f"{args.model} model, {drive}, MMF = {args.mmf:g} kAt, {start}: {res.status} "
          f"({res.wall_time:.2f} s wall)")
    for key, label, scale, unit in RUN_METRICS:
        val = summary.get(key)
        sign = "+" if key.endswith("mean") else ""
        print(f"  {label:11s} " + ("none" if val is None else f"{val * scale:{sign}.4f} {unit}"))
    if "damper_power_peak_w" in summary:
        print(f"  skyhook c = {args.damping:g} N s/m: damper power mean "
              f"{summary['damper_power_mean_w']:.1f} W, peak {summary['damper_power_peak_w']:.1f} W")
    if "beat_hz" in summary:
        _print_beat(summary)
    for loc, c in summary.get("comfort", {}).items():
        if isinstance(c, dict):
            print(f"  comfort {loc:6s} Sperling Wz {c['sperling_wz']:.2f}, ISO 2631-1 a_w "
                  f"{c['iso_aw_mps2']:.3f} m/s^2 ({c['iso_rating']})")
    if "lateral" in summary:
        lat = summary["lateral"]
        print(f"  lateral: |y| <= {lat['y_max_mm']:.4g} mm, |roll| <= "
              f"{lat['roll_max_mrad']:.4g} mrad, |yaw| <= {lat['yaw_max_mrad']:.4g} mrad; "
              "guide-wheel load peaks: "
              + (", ".join(f"{w:.4g} N" for w in lat["wheel_load_peak_n"]) or "no wheels"))
    if summary.get("wheels"):
        w = summary["wheels"]
        print(f"  wheels      {w['touchdowns']} touchdowns, {w['time_on_wheels_s']:.3f} s on "
              f"the wheels, peak load {w['peak_wheel_force_n'] / 1e3:.1f} kN")
    for key in ("liftoff", "landing"):
        if summary.get(key):
            print(f"  {key:11s} t = {summary[key]['t_s']:.3f} s at {summary[key]['v_mps']:.2f} m/s")
    if args.out:
        print(f"  wrote {args.out}")


def _print_beat(summary) -> None:
    """The beat of z and the modal peaks of z'' (Hz), or why the record cannot resolve them."""
    beat, why = summary["beat_hz"]["z"], summary.get("beat_reason", {}).get("z")
    peaks = ", ".join(f"{p['freq_hz']:.3f} Hz" for p in summary["modal_peaks"]["z_ddot"])
    print("  beat (z)    " + ("none" if beat is None else f"{beat:.3f} Hz")
          + f"; modal peaks of z'': {peaks or 'none'}")
    for text in (why, summary.get("modal_peaks_reason")):
        if text:
            print(f"  warning: {text}")


def _unused(cfg, args) -> None:
    """What a simulate or animate command line gives but its route does not use: ``--v`` and
    ``--mmf`` are checked all the same (a profile run or a replay ignores them; their defaults
    cannot tell whether they were given); ``--profile``, ``--z0-mm`` and ``--duration`` with
    ``--from`` are refused (the record holds its own run); the config's ``profile.points``
    under ``--model table`` or ``mean`` is warned about on stderr and ignored (a configuration
    serves every command; only a coupled run follows a profile)."""
    check_speed("--v", args.v, cfg)
    check_mmf("--mmf", args.mmf)
    if getattr(args, "from_", None):
        for opt, dest in (("--profile", "profile"), ("--z0-mm", "z0_mm"),
                          ("--duration", "duration")):
            if getattr(args, dest) is not None:
                raise ConfigError(opt, getattr(args, dest), "is not used with --from (the "
                                  "record holds its own run): leave it out (animate)")
    elif cfg.profile.points and args.model != "coupled" and args.profile is None:
        print(f"maglev-drake: warning: profile.points is ignored by --model {args.model} (only "
              "a coupled run follows a speed profile; this one runs at the constant --v)",
              file=sys.stderr)


def _case_model(cfg, args, route: str):
    """The :class:`~maglev_drake.vehicle_model.VehicleModel` of a simulate or animate command
    line, required on ``route`` (one line naming the option the user gave otherwise). The
    options' own values are parsed and checked first: ``--profile`` (or the config's
    ``profile.points``, a coupled run's default), ``--damping``, the coil-line scenario."""
    from maglev_drake.vehicle_model import describe

    dof = getattr(args, "dof", 3)
    damping = check_damping("--damping", getattr(args, "damping", 0.0))
    profile, names = _drive(cfg, args)
    line, line_names = _coil_line(cfg, args)
    engine = getattr(args, "engine", "drake")
    names.update(line_names, force=("--model", args.model), dof=("--dof", dof),
                 damping=("--damping", damping), engine=("--engine", engine))
    return describe(cfg, args.model, dof, v=args.v, profile=profile, damping=damping,
                    engine=engine, names=names, **line).require(route)


def _require(cfg, route: str, force: str = "coupled", dof: int = 3, damping: float = 0.0,
             engine: str = "drake"):
    """The :class:`~maglev_drake.vehicle_model.VehicleModel` of ``cfg`` and a command's
    ``--model``, ``--dof``, ``--damping`` and ``--engine``, required on ``route``."""
    from maglev_drake.vehicle_model import describe

    names = {"force": ("--model", force), "dof": ("--dof", dof), "damping": ("--damping", damping),
             "engine": ("--engine", engine)}
    return describe(cfg, force, dof, damping=damping, engine=engine, names=names).require(route)


def _drive(cfg, args):
    """(profile or None, {"drive": (option, value)}): ``--profile``, else the config's
    ``profile.points`` for a coupled run."""
    from maglev_drake.speed_profile import SpeedProfile

    if args.profile is not None:
        return (SpeedProfile.parse("--profile", args.profile, cfg),
                {"drive": ("--profile", args.profile)})
    if cfg.profile.points and args.model == "coupled":
        return (SpeedProfile.from_points("profile.points", cfg.profile.points, cfg),
                {"drive": ("profile.points", cfg.profile.points)})
    return None, {}


def _coil_line(cfg, args):
    """The coil line's scenario of ``simulate`` as :func:`describe` keywords (``quench``,
    ``offsets``, ``lateral_offsets``; values parsed and checked) and the options that gave
    them; none for ``animate``, which has no scenario options."""
    from maglev_drake.studies import scenarios
    from maglev_drake.studies.lateral_simulate import alignment_offsets

    out, names = {}, {}
    if getattr(args, "quench", None) is not None:
        out["quench"] = scenarios.parse_quench(args.quench, len(cfg.vehicle.scm_x))
        names["quench"] = ("--quench", args.quench)
    vertical = _one_of(args, "coil_offsets")
    lateral = _one_of(args, "lateral_offsets")
    if vertical or lateral:
        n = scenarios.line_coils(cfg)[1]
    if vertical:
        names["offsets"] = vertical
        out["offsets"] = (scenarios.parse_offsets(args.coil_offsets_mm, n)
                          if args.coil_offsets is None
                          else scenarios.read_offsets(args.coil_offsets, n))
    if lateral:
        names["lateral_offsets"] = lateral
        out["lateral_offsets"] = alignment_offsets(args.lateral_offsets_mm, n,
                                                   args.lateral_offsets)
        y0 = args.y0_mm if math.isfinite(args.y0_mm) else 0.0  # its own check: check_lateral0
        check_lateral_offsets(*lateral, out["lateral_offsets"], cfg, y0)
    return out, names


def _one_of(args, dest: str):
    """(option, value) of ``--NAME FILE.csv`` or ``--NAME-mm SIGMA[:SEED]`` (``dest`` NAME), the
    one given, or None; ConfigError naming ``--NAME`` if both are."""
    flag = "--" + dest.replace("_", "-")
    path, text = getattr(args, dest, None), getattr(args, dest + "_mm", None)
    if path is not None and text is not None:
        raise ConfigError(flag, path, f"give either {flag} FILE.csv or {flag}-mm SIGMA[:SEED]")
    if path is not None:
        return flag, path
    return None if text is None else (flag + "-mm", text)


def _run_start(cfg, args, m) -> float | None:
    """The z(0) (mm) ``simulate`` is given for the run of ``m`` (None: a profile run at rest on
    its wheels), every value of the run checked before any work: speed, MMF, z(0) (default
    40 mm, a profile run's at rest on the wheels), duration, cost, and that a coupled run stays
    on the line."""
    from maglev_drake.studies.simulate import check_on_line, check_run

    z0_mm = args.z0_mm
    if m.profile is None:
        z0_mm = 40.0 if z0_mm is None else z0_mm
    elif z0_mm is None:
        from maglev_drake.dynamics.landing_wheels import rest_pose

        z0_mm = 1e3 * rest_pose(cfg)[0]
    v = args.v if m.profile is None else max(m.profile.v_max, 1e-3)
    duration = check_run(cfg, m.force, v, args.mmf, z0_mm, args.duration, m.dof,
                         names=OPTION_NAMES, damping=m.damping, engine=m.engine)
    if m.force == "coupled":
        key, value = m.given("drive") if m.profile is not None else ("--duration", duration)
        check_on_line(cfg, args.v if m.profile is None else 0.0, duration, m.profile, key,
                      value)
    return z0_mm if m.profile is None or args.z0_mm is not None else None


def _modal_hz(cfg, args):
    """Linearised modal frequencies of the mean-force model at the run's (v, MMF)."""
    from maglev_drake.dynamics.mean_levitation import curves_for
    from maglev_drake.studies.modes import linearize_modes

    try:
        return [m.freq_hz for m in linearize_modes(cfg, curves_for(cfg, args.v, args.mmf)).modes]
    except ValueError:  # no stable trim inside the table: fall back to the measured peaks
        return None


def _run_case_args(p, model: str, profile_note: str):
    """The options of one run that simulate and animate share."""
    p.add_argument("--model", choices=["table", "coupled", "mean"], default=model)
    p.add_argument("--v", type=float, default=14.0, help="speed, m/s (default 14)")
    p.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt (default 310)")
    p.add_argument("--z0-mm", type=float, default=None,
                   help="initial height z(0), mm (down; default 40, a --profile run: at rest "
                        "on its wheels)")
    p.add_argument("--duration", type=float, default=None, help="simulated time, s (default 10)")
    p.add_argument("--profile", default=None, metavar="T:V,...",
                   help="coupled model: prescribed speed, piecewise linear (s:m/s), e.g. "
                        "0:0,6:14,14:14,20:0; past the last point the speed holds its last "
                        "value" + profile_note)


def _simulate_args(p):
    _run_case_args(p, "table", " (docs/guide/whole-run.md)")
    p.add_argument("--dof", type=int, choices=[3, 6], default=3)
    p.add_argument("--damping", type=float, default=0.0,
                   help="skyhook damping c per SCM position and side, N s/m (coupled only)")
    p.add_argument("--engine", choices=["drake", "compiled"], default="drake",
                   help="drake: the Drake diagram (default); compiled: the same equations and "
                        "steps in compiled code on a moving coil window, for long runs and the "
                        "endless line (coupled, rigid, 3 DOF)")
    p.add_argument("--out", default=None,
                   help="time series file: NetCDF (.nc) or MATLAB (.mat, same names and units)")
    p.add_argument("--json", action="store_true", help="one JSON summary object on stdout")
    p.add_argument("--quench", default=None, metavar="SCM:T_Q[:TAU]",
                   help="coupled model: SCM pair 1..4 loses its current from T_Q s with time "
                        "constant TAU s (default 0.5)")
    p.add_argument("--coil-offsets-mm", default=None, metavar="SIGMA[:SEED]",
                   help="ground-coil vertical offsets drawn from N(0, SIGMA^2) mm (seed 0)")
    p.add_argument("--coil-offsets", default=None, metavar="FILE.csv",
                   help="measured ground-coil offsets: CSV with header offset_mm (mm, down) "
                        "and optionally coil (index, 0 = rearmost); unlisted coils 0")
    p.add_argument("--y0-mm", type=float, default=0.0,
                   help="initial sway y(0), mm, to the right (coupled --dof 6)")
    p.add_argument("--roll0-mrad", type=float, default=0.0, help="initial roll, mrad (--dof 6)")
    p.add_argument("--yaw0-mrad", type=float, default=0.0, help="initial yaw, mrad (--dof 6)")
    p.add_argument("--lateral-offsets-mm", default=None, metavar="SIGMA[:SEED]",
                   help="random guideway alignment per coil pair, mm (coupled --dof 6)")
    p.add_argument("--lateral-offsets", default=None, metavar="FILE.csv",
                   help="measured guideway alignment: CSV as --coil-offsets (offset_mm: mm to "
                        "the right, optionally coil)")


def _animate(args) -> int:
    """Write a run (simulated now, or replayed ``--from`` a NetCDF record) as one HTML page."""
    from maglev_drake.output.animation import write_animation
    from maglev_drake.studies.simulate import RunOptions, run_vehicle

    cfg = args.cfg
    _unused(cfg, args)
    check_out_file("--out", args.out, (".html",))
    scale = args.scale
    if scale is None:   # a whole run's heave (wheels to levitation) is shown true to size
        scale = 1.0 if args.profile is not None else 50.0
    if not (math.isfinite(scale) and 0 < scale <= SCALE_MAX):
        raise ConfigError("--scale", args.scale, f"must be a factor in (0, {SCALE_MAX:g}]")
    status, message = "ok", ""
    if args.from_:
        ds = _read_run_record("--from", args.from_, cfg)
    else:
        m = _case_model(cfg, args, "animate")
        z0_mm = _run_start(cfg, args, m)
        fs = cfg.numerics.sample_rate
        if args.duration is not None and args.duration * fs < 1.0:  # a page needs two samples
            raise ConfigError("--duration", args.duration, f"must be at least 1/{fs:g} s (two "
                              "samples of numerics.sample_rate) for an animation")
        res = run_vehicle(m, args.mmf, z0_mm, args.duration, RunOptions(progress=True))
        ds, status, message = res.dataset, res.status, res.message
    size = write_animation(cfg, ds, args.out, scale=scale)
    print(f"wrote {args.out} ({size / 1e6:.1f} MB, {float(ds.time[-1]):.2f} s of "
          f"{ds.attrs.get('model', '?')} run, heave and pitch x{scale:g})")
    if status != "ok":
        raise RunStopped(f"{status}: {message} (the page shows the run up to then)")
    return 0


# largest heave/pitch exaggeration of `animate` (x 1000 puts a 1 mm oscillation at 1 m)
SCALE_MAX = 1000.0


def _read_run_record(key: str, path, cfg):
    """The run record (NetCDF of ``simulate --out``) at ``path``, loaded; ConfigError naming
    ``key`` for a missing file, a file that is not NetCDF, a NetCDF file of another kind, or a
    record whose speed or MMF no run of ``cfg`` has."""
    import xarray as xr

    what = "must be a NetCDF run record written by simulate --out"
    p = Path(path)
    if not p.is_file():
        raise ConfigError(key, str(path), f"{what} (no such file)")
    with open(p, "rb") as f:
        head = f.read(8)
    if head != b"\x89HDF\r\n\x1a\n":  # NetCDF-4 is HDF5; h5netcdf reads no other kind
        raise ConfigError(key, str(path), f"{what} (this file is not NetCDF-4/HDF5)")
    try:
        with xr.open_dataset(p, engine="h5netcdf") as f:
            ds = f.load()
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(key, str(path), f"{what} (it cannot be read: {type(e).__name__})") \
            from None
    if not {"z", "pitch"} <= set(ds.data_vars) or not {"v_mps", "mmf_kat"} <= set(ds.attrs) \
            or ds.sizes.get("time", 0) < 2:
        raise ConfigError(key, str(path), f"{what} (it has no z, pitch, time and v_mps, mmf_kat)")
    import numpy as np

    try:
        t, z, pitch = (np.asarray(ds[k].values, float) for k in ("time", "z", "pitch"))
        v, mmf = float(ds.attrs["v_mps"]), float(ds.attrs["mmf_kat"])
    except (TypeError, ValueError):
        t = z = pitch = np.array([np.nan])
        v = mmf = np.nan
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0) and np.all(np.isfinite(z))
            and np.all(np.isfinite(pitch)) and z.shape == pitch.shape == t.shape
            and np.isfinite(mmf) and np.isfinite(v) and v > 0):
        raise ConfigError(key, str(path), f"{what} (its time, z, pitch or v_mps, mmf_kat are "
                                          "not a finite record of increasing time)")
    for name, check in (("v_mps", lambda x: check_speed(name, x, cfg)), ("mmf_kat", lambda x:
                                                                        check_mmf(name, x))):
        try:
            check(float(ds.attrs[name]))
        except ConfigError as e:
            raise ConfigError(key, str(path), f"{what} (its {name} {e.allowed})") from None
    return ds


def _animate_args(p):
    _run_case_args(p, "coupled", ": the whole run, wheels included")
    p.add_argument("--from", dest="from_", default=None, metavar="RUN.nc",
                   help="replay a saved run (simulate --out) instead of simulating")
    p.add_argument("--scale", type=float, default=None,
                   help="exaggeration of heave and pitch about their means (default 50; "
                        "1 with --profile)")
    p.add_argument("--out", required=True, help="the HTML page to write (self-contained)")


def _reproduce(args) -> int:
    from maglev_drake.output.report import reproduce

    check_out_dir("--out", args.out)
    return reproduce(args.config, args.out, quick=args.quick, engine=args.engine)


def _reproduce_args(p):
    p.add_argument("--out", default="out", help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="short runs and a coarse sweep (a smoke test of the pipeline)")
    p.add_argument("--engine", choices=["drake", "compiled"], default="drake",
                   help="the coupled beat run's engine (default drake); the coupled sweep and "
                        "the bifurcation study run compiled; the report names each figure's")


def _forces_args(p):
    p.add_argument("--out", default="out/forces", help="output folder")


def _equilibrium_args(p):
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _quiet_import(name: str) -> None:
    """Import ``name`` ahead of its use (a background thread); an error shows at the real import."""
    try:
        importlib.import_module(name)
    except Exception:  # noqa: BLE001 - raised again where the module is used
        pass


def _sweep(args) -> int:
    """Run or resume the sweep, write its results and Figs. 12-14.

    Exit status 0 when every case is ``"ok"``, 1 when some stopped early (they are recorded).
    """
    from maglev_drake.studies.sweep import (default_engine, parse_list, parse_range, run_sweep,
                                            start_local_workers, stop_local_workers)

    cfg = args.cfg
    engine = args.engine or default_engine(args.model)
    _require(cfg, "sweep", args.model, engine=engine)
    if args.scheduler is None:
        start_local_workers(engine, cfg)  # they import the simulator while this one goes on
    # matplotlib (~2 s to import) is loaded while the workers run the cases
    plots = threading.Thread(target=_quiet_import, args=("maglev_drake.output.plots_sweep",),
                             daemon=True)
    plots.start()
    z_max = float(cfg.numerics.z_grid_mm[-1])
    z0 = parse_range(args.z0_mm, "--z0-mm", 0.0, z_max)
    speeds = parse_list(args.v, "--v", cfg.numerics.speeds, 0.0, float("inf"))
    mmfs = parse_list(args.mmf, "--mmf", cfg.numerics.mmfs_kat, 0.0, float("inf"))
    if args.duration is not None:
        check_duration("--duration", args.duration)
    ds = run_sweep(cfg, args.out, model=args.model, z0_mm=z0, speeds=speeds, mmfs=mmfs,
                   duration=args.duration, workers=args.workers, scheduler=args.scheduler,
                   keep_series=args.keep_series, names=OPTION_NAMES, engine=args.engine)
    stop_local_workers()  # the fork server's exit overlaps the figures
    plots.join()
    from maglev_drake.output.plots_sweep import plot_sweep

    paths = plot_sweep(ds, args.out)
    print("wrote " + ", ".join(str(p) for p in paths), file=sys.stderr)
    if ds.attrs["cases_failed"]:
        raise RunStopped(f"{ds.attrs['cases_failed']} of {ds.attrs['cases']} cases stopped early "
                         f"(status and reason of each recorded in {Path(args.out) / 'sweep.csv'})")
    return 0


def _sweep_args(p):
    p.add_argument("--model", choices=["table", "coupled"], default="table")
    p.add_argument("--engine", choices=["compiled", "drake"], default=None,
                   help="the coupled model's engine (default compiled: the same records as "
                        "drake's, several times faster; docs/guide/engines.md)")
    p.add_argument("--z0-mm", default="30:50:1", metavar="START:STOP:STEP",
                   help="initial heights, STOP included (default 30:50:1, 21 values)")
    p.add_argument("--v", default=None, help="comma-separated speeds, m/s (default 13,14,15)")
    p.add_argument("--mmf", default=None, help="comma-separated MMFs, kAt (default 300,310,320)")
    p.add_argument("--duration", type=float, default=None, help="simulated time per case, s")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (all cores)")
    p.add_argument("--scheduler", default=None, help="address of a Dask distributed scheduler")
    p.add_argument("--keep-series", action="store_true", help="also keep each case's time series")
    p.add_argument("--out", required=True, help="output folder (resumable)")


def _check(args) -> int:
    """Validate a configuration and estimate its force tables' cost, computing nothing."""
    from maglev_drake.config import speed_limit
    from maglev_drake.em.force_tables import cache_dir, check_table_cost, table_cost, table_key
    from maglev_drake.inputs import memory_budget, time_budget

    cfg = args.cfg
    check_table_cost(cfg)
    _check_runs(cfg)
    nbytes, seconds = table_cost(cfg)
    out = {"valid": True, "config_digest": cfg.digest(), "table_key": table_key(cfg),
           "tables_cached": (cache_dir() / f"tables-{table_key(cfg)}.nc").exists(),
           "table_memory_bytes": nbytes, "table_seconds": seconds,
           "speed_limit_mps": speed_limit(cfg),
           "memory_limit_bytes": memory_budget(), "wall_time_limit_s": time_budget(),
           "refused": _refusals(cfg)}
    if args.json:
        print(to_json(out))
    else:
        print(f"valid configuration {out['config_digest']} (tables {out['table_key']}, "
              f"{'cached' if out['tables_cached'] else 'not cached'}); speeds up to "
              f"{out['speed_limit_mps']:g} m/s")
        for route, why in out["refused"].items():
            print(f"  {route} refuses this vehicle: {why}")
    return 0


def _check_runs(cfg) -> None:
    """What ``simulate`` refuses of this configuration whatever its options: the default run
    (``numerics.duration``) of each model over its cost budget, the landing wheels outside the
    coupled stroke (:func:`~maglev_drake.studies.simulate.check_rest_pose`), a
    ``profile.points`` run whose front SCM leaves the line."""
    from maglev_drake.config import speed_limit
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.studies.simulate import check_on_line, check_rest_pose, check_run

    check_rest_pose(cfg)
    v, zg = min(14.0, speed_limit(cfg)), cfg.numerics.z_grid_mm
    for model in ("table", "coupled"):
        check_run(cfg, model, v, 310.0, 0.5 * (zg[0] + zg[-1]), None, 3,
                  names={"duration": "numerics.duration"})
    if cfg.profile.points:
        profile = SpeedProfile.from_points("profile.points", cfg.profile.points, cfg)
        check_on_line(cfg, 0.0, cfg.numerics.duration, profile, "profile.points",
                      cfg.profile.points)


def _refusals(cfg) -> dict:
    """Route -> the one line of :meth:`VehicleModel.require` for the configuration's vehicle
    (the coupled 3-DOF model, the config's ``profile.points`` its drive) on each route that
    refuses it: what the command would exit 2 with."""
    from maglev_drake.speed_profile import SpeedProfile
    from maglev_drake.vehicle_model import ROUTES, describe

    profile = (SpeedProfile.from_points("profile.points", cfg.profile.points, cfg)
               if cfg.profile.points else None)
    m = describe(cfg, profile=profile,
                 names={"drive": ("profile.points", cfg.profile.points)} if profile else None)
    out = {}
    for route in ROUTES:
        try:
            m.require(route)
        except ConfigError as e:
            out[route] = str(e)
    return out


def _check_args(p):
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _stability(args) -> int:
    """Modes from H(Omega) at the coupled trim over speeds x MMFs; onset speeds."""
    from maglev_drake.studies import stability as st
    from maglev_drake.studies.sweep import parse_list, parse_range

    cfg = args.cfg
    _require(cfg, "stability", dof=args.dof, damping=check_damping("--damping", args.damping))
    speeds = (parse_range(args.v, "--v", 0.0, 1000.0) if ":" in args.v
              else parse_list(args.v, "--v", None, 0.0, 1000.0))
    mmfs = parse_list(args.mmf, "--mmf", None, 0.0, 10000.0)
    for v in speeds:
        check_speed("--v", float(v), cfg)
    for m in mmfs:
        check_mmf("--mmf", float(m))
    if args.dof == 6:
        return _stability_6dof(cfg, speeds, mmfs, args)
    out = None
    if args.out is not None:
        out = check_out_dir("--out", args.out)
        out.mkdir(parents=True, exist_ok=True)
    ds = st.stability_map(cfg, speeds, mmfs, args.damping, progress=len(speeds) * len(mmfs) > 1,
                          h_freqs_hz=None if out is None else H_FREQS_HZ)
    cross = st.crossings(cfg, ds)
    summary = st.map_summary(ds, cross)
    if cfg.control.enabled:
        summary["control"] = _control_block(cfg, mmfs)
    if out is not None:
        from maglev_drake.em.force_tables import save_atomic
        from maglev_drake.output.plots_stability import plot_stability

        h_vars = [k for k in ds.data_vars if k.startswith("H_")]
        save_atomic(ds.drop_vars(h_vars + ["freq", "l", "k"]), out / "stability_map.nc")
        save_atomic(ds[h_vars + ["levitates", "z_mm", "pitch_mrad"]], out / "stability_H.nc")
        paths = plot_stability(ds, out)
        (out / "stability.json").write_text(to_json(summary, indent=1))
        print(f"wrote {out}/stability_map.nc, stability_H.nc, stability.json, "
              + ", ".join(p.name for p in paths), file=sys.stderr)
    if args.json:
        print(to_json(summary))
        return 0
    print(f"{'v (m/s)':>8} {'MMF':>6} {'z (mm)':>8} {'pitch (mrad)':>13}   "
          "f1 (Hz)  sigma1 (1/s)  zeta1    f2 (Hz)  sigma2 (1/s)  zeta2")
    by = {(r["v_mps"], r["mmf_kat"]): r for r in summary["trim"]}
    for key, tr in by.items():
        md = [r for r in summary["modes"] if (r["v_mps"], r["mmf_kat"]) == key]
        if tr["z_mm"] is None:
            print(f"{key[0]:8.2f} {key[1]:6.0f}   cannot carry the weight in 0-100 mm")
            continue
        print(f"{key[0]:8.2f} {key[1]:6.0f} {tr['z_mm']:8.3f} {tr['pitch_mrad']:13.4f}   "
              + "   ".join(f"{r['f_hz']:7.4f}  {r['sigma_per_s']:+12.4f}  {r['zeta']:+.4f}"
                         for r in md))
    for r in summary["onset"]:
        print(f"onset {r['mmf_kat']:g} kAt mode {r['mode']}: "
              + ("none in the range" if r["v_mps"] is None else f"{r['v_mps']:.2f} m/s"))
    return 0


def _stability_6dof(cfg, speeds, mmfs, args) -> int:
    """``stability --dof 6``: the five named modes (studies/lateral_stability.py)."""
    from maglev_drake.studies.lateral_stability import six_dof_map

    out = None if args.out is None else check_out_dir("--out", args.out)
    summary = six_dof_map(cfg, speeds, mmfs, progress=len(speeds) * len(mmfs) > 1)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        from maglev_drake.output.plots_lateral import plot_lateral_map

        (out / "stability_6dof.json").write_text(to_json(summary, indent=1))
        plot_lateral_map(summary, out / "stability_6dof.png")
        print(f"wrote {out}/stability_6dof.json, stability_6dof.png", file=sys.stderr)
    if args.json:
        print(to_json(summary))
        return 0
    print(f"{'v (m/s)':>8} {'MMF':>6}  {'mode':<6} {'f (Hz)':>8} {'sigma (1/s)':>12} {'zeta':>8}")
    for r in summary["modes"]:
        if r["f_hz"] is None:
            print(f"{r['v_mps']:8.2f} {r['mmf_kat']:6.0f}  {r['name']:<6} {r['reason']}")
        else:
            print(f"{r['v_mps']:8.2f} {r['mmf_kat']:6.0f}  {r['name']:<6} {r['f_hz']:8.4f} "
                  f"{r['sigma_per_s']:+12.4f} {r['zeta']:+8.4f}")
    for t in summary["trim"]:
        if t["z_mm"] is None:
            print(f"{t['v_mps']:8.2f} {t['mmf_kat']:6.0f}  cannot carry the weight: {t['reason']}")
    return 0


# real frequencies (Hz) at which `stability --out` stores H
H_FREQS_HZ = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)


def _stability_args(p):
    p.add_argument("--v", required=True, metavar="V | START:STOP:STEP | V1,V2",
                   help="speed(s), m/s (STOP included)")
    p.add_argument("--mmf", default="310", help="comma-separated MMFs, kAt (default 310)")
    p.add_argument("--damping", type=float, default=0.0,
                   help="skyhook damping c at every SCM, both sides, N s/m (default 0)")
    p.add_argument("--out", default=None, help="folder for NetCDF, figures and JSON")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--dof", type=int, choices=[3, 6], default=3,
                   help="3: heave-pitch modes; 6: also sway, roll, yaw (named modes)")


def _design(args) -> int:
    """Design map over --vary axes, or (--optimize) the best design inside their bounds."""
    from maglev_drake.studies import design as de
    from maglev_drake.studies.optimize import check_settings
    from maglev_drake.studies.sweep import _check_scheduler, parse_list, parse_range

    cfg = args.cfg
    _require(cfg, "design", engine=args.engine)
    speeds = (parse_range(args.v, "--v", 0.0, 1000.0) if ":" in args.v
              else parse_list(args.v, "--v", None, 0.0, 1000.0))
    for v in speeds:
        check_speed("--v", float(v), cfg)
    mmf = check_mmf("--mmf", args.mmf)
    con = _design_constraints(args)
    workers = _design_workers(args)
    if args.scheduler is not None:
        _check_scheduler("--scheduler", args.scheduler)
    settings = check_settings(args.maxiter, args.popsize, args.seed, args.zeta_target,
                              args.verify_duration)
    if args.dof == 6:
        return _design_optimize_6dof(cfg, args, speeds, mmf, settings)
    if args.optimize:
        return _design_optimize(cfg, args, speeds, mmf, con, workers, settings)
    axes, n_points = _design_axes(cfg, args.vary)
    if args.verify and settings["verify_duration"] == 0:
        raise ConfigError("--verify", True, "needs --verify-duration in [4, 600] s, not 0")
    _design_budget(cfg, axes, n_points, speeds, workers, args.scheduler,
                   settings["verify_duration"] if args.verify else 0.0, args.engine)
    out = check_out_dir("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    ds, summ = de.design_map(cfg, axes, speeds, mmf, con, out, workers, args.scheduler,
                             progress=True)
    if args.verify:
        from maglev_drake.studies.optimize import verify_best

        summ["verification"] = verify_best(cfg, summ, settings["verify_duration"], args.engine)
    from maglev_drake.output.report_design import write_map

    if _emit(write_map(ds, summ, out), summ, args.json):
        return 0
    best = summ["best"]
    print(f"design map: {n_points} points x {len(speeds)} speeds, {mmf:g} kAt")
    print("best design meeting every constraint: " + (
        "none" if best is None else f"{best['values']}, max sigma "
        f"{best['max_sigma_per_s']:+.4f} 1/s, min zeta {best['min_zeta']:+.4f}"))
    return 0


def _design_axes(cfg, vary) -> tuple[dict, int]:
    """The map's axes {name: values} from the ``--vary`` texts, and its number of points."""
    from maglev_drake.studies import design as de

    if not vary:
        raise ConfigError("--vary", None, "give at least one NAME=LO:HI:N (or --optimize)")
    if len(vary) > 4:
        raise ConfigError("--vary", vary, "at most 4 variables in a map")
    axes = {}
    for text in vary:
        name, lo, hi, n = de.parse_vary(text)
        if name in axes:
            raise ConfigError("--vary", text, f"{name} is given twice")
        axes[name] = de.grid_values(name, lo, hi, n, cfg)
    n_points = int(np.prod([len(a) for a in axes.values()]))
    if n_points > de.MAX_POINTS:
        raise ConfigError("--vary", vary, f"gives {n_points} points: at most {de.MAX_POINTS}")
    return axes, n_points


def _design_budget(cfg, axes, n_points, speeds, workers, scheduler, verify_duration, engine):
    """Refuse (exit 2) a map whose estimated wall time (with its best point's check of
    ``verify_duration`` s on ``engine``) is over the budget."""
    from maglev_drake.studies.design import check_cost
    from maglev_drake.studies.optimize import verify_seconds

    check_cost(cfg, list(axes), n_points, len(speeds), workers, scheduler, "--vary",
               " ".join(f"{n}({len(v)})" for n, v in axes.items()), "a design map",
               verify_seconds(cfg, verify_duration, speeds, engine))


def _emit(paths, obj, as_json: bool) -> bool:
    """Name the files written (stderr); print ``obj`` as JSON if ``as_json`` (then True)."""
    print("wrote " + ", ".join(str(p) for p in paths), file=sys.stderr)
    if as_json:
        print(to_json(obj))
    return as_json


def _design_constraints(args):
    from maglev_drake.studies.design import Constraints

    try:
        lo, hi = (float(p) for p in args.height_mm.split(":"))
    except ValueError:
        raise ConfigError("--height-mm", args.height_mm, "must be LO:HI in mm, 0 < LO < HI "
                                                         "<= 100") from None
    if not 0 < lo < hi <= 100:
        raise ConfigError("--height-mm", args.height_mm, "must be LO:HI in mm, 0 < LO < HI "
                                                         "<= 100")
    if not (math.isfinite(args.drag_max) and args.drag_max > 0):
        raise ConfigError("--drag-max", args.drag_max, "must be a force > 0 N")
    if not (math.isfinite(args.car_length) and 0 < args.car_length <= 1000):
        raise ConfigError("--car-length", args.car_length, "must be a length > 0 and <= 1000 m")
    return Constraints(lo, hi, args.drag_max, args.car_length)


def _design_workers(args) -> int:
    from maglev_drake.inputs import check_count
    from maglev_drake.inputs import default_workers

    if args.workers is None:
        return default_workers()
    if args.scheduler is not None:
        raise ConfigError("--workers", args.workers, "cannot be combined with --scheduler")
    return check_count("--workers", args.workers, 1, 256)


def _design_optimize(cfg, args, speeds, mmf, con, workers, settings) -> int:
    from maglev_drake.studies import optimize as op

    bounds = op.parse_bounds(args.vary) if args.vary else dict(op.DEFAULT_BOUNDS)
    op.check_cost(cfg, bounds, speeds, settings, workers, args.scheduler, args.engine)
    out = check_out_dir("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = op.optimize(cfg, bounds, speeds, mmf, con, settings, out, workers, args.scheduler,
                      progress=True, engine=args.engine)
    if _emit(op.write_design(cfg, res, out), res, args.json):
        return 0
    b = res["best"]
    print(f"best design {b['values']}: max sigma {b['max_sigma_per_s']:+.4f} 1/s, min zeta "
          f"{b['min_zeta']:+.4f}, constraints {'met' if b['constraints']['ok'] else 'NOT met'}"
          f"; stable at every levitating speed: {res['stable']}")
    return 0


def _design_optimize_6dof(cfg, args, speeds, mmf, settings) -> int:
    """``design --optimize --dof 6``: the lateral keys, with and without guide wheels."""
    from maglev_drake.studies import optimize as op

    if not args.optimize:
        raise ConfigError("--dof", 6, "needs --optimize (the 6-DOF design searches the lateral "
                                      "suspension keys; a map is 3-DOF)")
    bounds = op.parse_bounds(args.vary) if args.vary else None
    if bounds is not None and not set(bounds) <= set(op.LATERAL_BOUNDS):
        raise ConfigError("--vary", args.vary, "with --dof 6 must name only "
                                               f"{', '.join(op.LATERAL_BOUNDS)}")
    out = check_out_dir("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = op.optimize_lateral(cfg, speeds, mmf, settings, bounds, progress=not args.json)
    command = (f"maglev-drake design --optimize --dof 6 --v {args.v} --mmf {args.mmf:g} "
               f"--maxiter {args.maxiter} --popsize {args.popsize} --seed {args.seed} "
               f"--zeta-target {args.zeta_target:g} --out {args.out}"
               + (f" --config {args.config}" if args.config else "")
               + "".join(f" --vary {v}" for v in args.vary or ()))
    if _emit(op.write_lateral_designs(res, out, command), res, args.json):
        return 0
    for key, d in res["designs"].items():
        ex = d["exact"]
        print(f"{key}: {d['values']}: worst sigma {ex['worst_sigma_per_s']:+.4f} 1/s, min zeta "
              f"{ex['min_zeta']:+.4f}, every mode decays: {ex['all_decay']}")
    return 0


def _design_args(p):
    p.add_argument("--vary", action="append", metavar="NAME=LO:HI:N",
                   help="a map axis: N values from LO to HI (both included); repeat for more "
                        "axes. With --optimize: NAME=LO:HI bounds of a variable")
    p.add_argument("--v", default="10:30:2", metavar="START:STOP:STEP | V1,V2",
                   help="speeds, m/s (default 10:30:2)")
    p.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt (default 310)")
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (all cores)")
    p.add_argument("--scheduler", default=None, help="address of a Dask distributed scheduler")
    p.add_argument("--height-mm", default="30:50", metavar="LO:HI",
                   help="trim height window at 14 m/s, mm (default 30:50)")
    p.add_argument("--drag-max", type=float, default=4000.0,
                   help="drag limit at 14 m/s, N both sides (default 4000; reference 3180)")
    p.add_argument("--car-length", type=float, default=4.0,
                   help="car length the SCM windings must fit in, m (default 4.0)")
    p.add_argument("--optimize", action="store_true",
                   help="maximise the smallest damping ratio (differential evolution)")
    p.add_argument("--maxiter", type=int, default=12, help="optimiser generations (default 12)")
    p.add_argument("--popsize", type=int, default=6,
                   help="optimiser population per variable (default 6)")
    p.add_argument("--seed", type=int, default=1, help="optimiser seed (default 1)")
    p.add_argument("--zeta-target", type=float, default=0.01,
                   help="damping ratio every mode should reach (default 0.01)")
    p.add_argument("--verify-duration", type=float, default=20.0,
                   help="free-vibration check of the best design, s (0: skip; default 20)")
    p.add_argument("--dof", type=int, choices=[3, 6], default=3,
                   help="6: with --optimize, the lateral suspension keys over every mode, with "
                        "and without guide wheels (default 3)")
    p.add_argument("--verify", action="store_true",
                   help="a map: also the free-vibration check of its best point "
                        "(--verify-duration s; --optimize always checks its best design)")
    p.add_argument("--engine", choices=["compiled", "drake"], default="compiled",
                   help="the free-vibration check's engine (default compiled; the same "
                        "equations and steps, with or without [control]; docs/guide/engines.md)")


def _montecarlo(args) -> int:
    """The lines of a Monte Carlo of irregular coil lines (:mod:`maglev_drake.studies.montecarlo`):
    ``DIR/montecarlo.nc`` (per line) and ``.json`` (statistics); exit status 0, or 1 when some
    lines stopped early (recorded with their status)."""
    from maglev_drake.studies import montecarlo as mc

    sigma, seed = mc.parse_sigma(args.coil_offsets_mm)
    study = mc.Study(args.v, args.mmf, args.z0_mm, args.duration, sigma, seed, args.engine)
    names = {"n": "--n", "v": "--v", "mmf_kat": "--mmf", "z0_mm": "--z0-mm",
             "duration": "--duration", "workers": "--workers", "out_dir": "--out",
             "engine": "--engine"}
    ds, stats = mc.run_montecarlo(args.cfg, args.out, args.n, study, args.workers,
                                  progress=True, names=names)
    _emit([Path(args.out) / f"montecarlo.{e}" for e in ("nc", "json")], stats, args.json)
    if not args.json:
        for m, (unit, _) in mc.METRICS.items():
            s = stats[m]
            print(f"  {m:20s} " + ("no finite value" if not s["n"] else
                                   f"mean {s['mean']:.4g} sd {s['std']:.3g} (p5 {s['p5']:.4g},"
                                   f" p95 {s['p95']:.4g}) {unit}, {s['n']} lines"))
    stopped = stats["lines"] - stats["status"].get("ok", 0)
    if stopped:
        raise RunStopped(f"{stopped} of {stats['lines']} lines stopped early (status and "
                         f"reason of each in {Path(args.out) / 'montecarlo.nc'})")
    return 0


def _montecarlo_args(p):
    p.add_argument("--n", type=int, default=100, help="number of lines (default 100)")
    p.add_argument("--coil-offsets-mm", required=True, metavar="SIGMA[:SEED]",
                   help="each line's coil offsets drawn from N(0, SIGMA^2) mm, line k with "
                        "seed SEED + k (default seed 0)")
    p.add_argument("--v", type=float, default=14.0, help="speed, m/s (default 14)")
    p.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt (default 310)")
    p.add_argument("--z0-mm", type=float, default=40.0, help="initial height z(0), mm (down; "
                   "default 40)")
    p.add_argument("--duration", type=float, default=None, help="simulated time per line, s "
                   "(default 10)")
    p.add_argument("--engine", choices=["compiled", "drake"], default="compiled",
                   help="compiled (default) or drake (docs/guide/engines.md)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (all cores)")
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")


# name: (run(args) -> exit status, add_arguments(parser), help)
def _bifurcation(args) -> int:
    """Per speed: decay, converged limit cycle, landing or undecided, on the compiled engine and
    the endless line (:mod:`maglev_drake.studies.bifurcation`); ``DIR/bifurcation.json``,
    ``.nc`` and ``.png``. Exit status 0, or 1 when some speeds are undecided."""
    from maglev_drake.studies import bifurcation as bf
    from maglev_drake.studies.bifurcation_run import check_study, run_study
    from maglev_drake.studies.sweep import parse_list, parse_range

    cfg = args.cfg
    _require(bf.run_config(cfg), "simulate", engine=args.engine)
    speeds = parse_range(args.v, "--v", 0.0, math.inf) if ":" in args.v else \
        parse_list(args.v, "--v", None, 0.0, math.inf)
    mmf = check_mmf("--mmf", args.mmf)
    start = bf.parse_start(args.start)
    duration = check_study(cfg, speeds, mmf, args.duration, args.workers,
                           {"v": "--v", "mmf": "--mmf", "duration": "--duration",
                            "workers": "--workers"})
    out = check_out_dir("--out", args.out)
    results = run_study(cfg, out, speeds, mmf, duration, start, args.workers)
    from maglev_drake.output.plots_bifurcation import plot_bifurcation_run

    plot_bifurcation_run(results, out / "bifurcation.png")
    _emit([out / f"bifurcation.{e}" for e in ("json", "nc", "png")],
          [bf.entry(r) for r in results], args.json)
    undecided = [r["v_mps"] for r in results if r["outcome"] == "undecided"]
    if undecided:
        raise RunStopped(f"{len(undecided)} of {len(results)} speeds undecided after "
                         f"{duration:g} s (not converged): {', '.join(f'{v:g}' for v in undecided)}")
    return 0


def _bifurcation_args(p):
    p.add_argument("--v", required=True, help="speeds, m/s: LO:HI:STEP (HI included) or a "
                   "comma-separated list")
    p.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt (default 310)")
    p.add_argument("--duration", type=float, default=1000.0,
                   help="simulated time per speed, s (default 1000)")
    p.add_argument("--start", default="trim+1mm",
                   help="trim+Xmm or trim+Xmm+Ymrad (the coupled trim plus X mm of heave "
                        "and Y mrad of pitch, at rest) or a JSON file with z0_mm and "
                        "pitch0_mrad (default trim+1mm)")
    p.add_argument("--engine", choices=["compiled"], default="compiled",
                   help="compiled (the only one: the study runs on the endless line, which the "
                        "Drake diagram cannot hold; docs/guide/engines.md)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (all cores)")
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument("--json", action="store_true", help="print the per-speed entries as JSON")


# A new command: register it here (it gets --config and --debug and runs inside run_command);
# check its options with the validators of maglev_drake.inputs (check_speed, check_mmf,
# check_z0, check_duration, check_out_file, check_out_dir, check_budget) before any work; raise
# ConfigError for bad input and RunStopped for a run that stopped early with its data kept;
# print JSON with to_json and progress on stderr.
COMMANDS = {
    "check": (_check, _check_args,
              "validate a configuration and estimate its cost, computing nothing"),
    "forces": (_forces, _forces_args,
               "compute (or load) the force tables; Fig. 5 and Fig. 7 plots"),
    "equilibrium": (_equilibrium, _equilibrium_args, "theory equilibrium height z0 over v x MMF"),
    "modes": (_modes, _modes_args, "trim and Drake-linearised heave-pitch modes"),
    "simulate": (_simulate, _simulate_args, "one time-domain run sampled at 2000 Hz"),
    "animate": (_animate, _animate_args,
                "a run as a Meshcat animation in one self-contained HTML page"),
    "reproduce": (_reproduce, _reproduce_args,
                  "the whole reproduction: tables, modes, beat runs, sweep, report.md"),
    "sweep": (_sweep, _sweep_args,
              "the traversing-method parameter sweep (paper §5.2)"),
    "bifurcation": (_bifurcation, _bifurcation_args,
                    "what the beat becomes per speed: decay, limit cycle, landing, undecided"),
    "stability": (_stability, _stability_args,
                  "electromechanical modes from H(Omega): growth, onset speeds, damping"),
    "design": (_design, _design_args,
               "design maps of the stability (--vary) and the optimiser (--optimize)"),
    "montecarlo": (_montecarlo, _montecarlo_args,
                   "a Monte Carlo of irregular coil lines: per-line metrics, their statistics"),
}


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line (exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {_one_line(message)} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="maglev-drake", description=__doc__,
                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (_, add_args, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("--config", help="TOML file layered over the reference vehicle")
        p.add_argument("--debug", action="store_true",
                       help="on an error, also print the traceback and any warnings")
        add_args(p)
    return ap


def _one_line(text, limit: int = 400) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 5] + " ..."


def run_command(run, args, debug: bool = False) -> int:
    """The error boundary: ``run(args)``'s exit status, or one line on stderr and the exit
    status of the failure (2 bad input, 1 run stopped, 3 internal error, 130 interrupted).
    ``args.cfg``: the command's ``--config``, loaded (and checked) before ``run`` imports its
    engine. Warnings raised during the command are shown only with ``debug``."""
    def fail(kind, e, status):
        if debug:
            traceback.print_exc()
        print(f"maglev-drake: {kind}: {_one_line(e)}", file=sys.stderr)
        return status

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            # the configuration first: a bad file or key is reported before the command
            # imports its engine (xarray, scipy, numba, pydrake: seconds)
            args.cfg = load_config(args.config)
            status = run(args)
        except ConfigError as e:
            status = fail("error", e, 2)
        except RunStopped as e:
            status = fail("run stopped", e, 1)
        except KeyboardInterrupt:
            status = fail("interrupted", "stopped by the user", 130)
        except Exception as e:  # a bug: one line, the traceback with --debug
            status = fail("internal error", f"{type(e).__name__}: {_one_line(e, 200)} (a bug; "
                          "rerun with --debug for the traceback)", 3)
    if debug:
        for w in caught:
            print(f"warning: {w.category.__name__}: {w.message} ({w.filename}:{w.lineno})",
                  file=sys.stderr)
    return status


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2), already printed
        return e.code if isinstance(e.code, int) else 2
    code = run_command(COMMANDS[args.command][0], args, debug=args.debug)
    # The process ends next: no final garbage collection of its ~10^6 objects (~0.4 s after a
    # sweep); the operating system frees the memory.
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(main())
