"""Design maps of the electromechanical stability: named design variables, per-point evaluation,
resumable maps run on local processes or a Dask cluster.

A *design* is a TOML overlay of the configuration (loadable with ``--config``) plus, for
``mmf_kat``, the operating MMF. The named variables (:data:`VARIABLES`) map onto config keys:

* ``bogie_spacing`` (m): the distance between the front and rear SCM of each bogie
  (``suspension.groups``, default SCMs 1-2 and 3-4), bogie centres (mean X of their SCMs)
  kept; the SCMs of a group keep their relative layout, scaled. SCM positions are rounded to
  the coupling kernel's grid (``numerics.kernel_step``, 0.5 mm: the spacing to 1 mm), where
  the moving-frame response samples the closed-form couplings from a shared table instead of
  evaluating them at every point (~20 ms instead of ~1 s per SCM height set); the realised
  spacing is what the map records.
* ``bogie_distance`` (m): the distance between the first and the last bogie centre, scaled
  about their middle, each bogie's SCMs moving with its centre (rounded like the spacing).
* ``scm_length`` -> ``scm.length``; ``ground.time_constant``, ``ground.lateral_gap`` as named.
* ``mmf_kat``: the SCM MMF (kAt) of every evaluation (replaces ``--mmf``).
* ``suspension.k_z``, ``suspension.c_z``, ``suspension.bogie_mass``: also set
  ``suspension.enabled = true``.

At each design point (:func:`evaluate_point`) the vehicle is re-trimmed at every speed of the
map (:func:`maglev_drake.studies.stability.stability_map`, the very code of ``maglev-drake
stability``) and the point records the worst growth rate max sigma over the modes and the
levitating speeds, the smallest damping ratio, the trim height, pitch and drag at 14 m/s (a
separate trim if 14 m/s is not a map speed) with the mode frequencies there, and the static
spring deflection. Constraints (:class:`Constraints`, applied when the map is assembled, so
changing them re-uses every point): height at 14 m/s inside a window (default 30-50 mm), drag
at 14 m/s below a limit, geometry (the config is valid: SCMs do not overlap; the SCM windings
inside the car length), static deflection within ``suspension.stroke``. A config the overlay
makes invalid (e.g. overlapping SCMs), or where the mode solver finds no root, is an
infeasible point (``valid`` False, ``reason`` says why), not an error.

Resumable like the sweep: every finished point is written atomically to
``DIR/points/<key>.json``, the key hashing everything the point depends on (format, package
version, the base config's digest, the values, the speeds, the MMF); a rerun computes only the
missing ones. Execution: local worker processes (forkserver, pure numpy) or the tasks of a
``dask.distributed`` scheduler; points sharing a coupling geometry go in the same task so a
worker builds each coupling table once.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maglev_drake import __version__
from maglev_drake.config import Config, ConfigError, bogie_centres

POINT_FORMAT = 3  # 2: distinct mode roots (stability._distinct_modes); 3: compiled H(Omega)
V_REF = 14.0          # speed (m/s) of the height, drag and frequency columns
KILL_SHARE = 10       # a killed map loses at most ~1/KILL_SHARE of its points
MAX_POINTS = 100_000
# Core seconds per design point and speed (trim and modes; bench/bench_design.py, x ~2 for a
# loaded machine) and the factor for the suspended vehicle (more modes, more H(Omega) calls).
RATE_S = 0.1
SUSPENDED_FACTOR = 4.0


@dataclass(frozen=True)
class Variable:
    """A named design variable: ``key`` the config key it sets (dotted) or a special name,
    ``unit``, ``lo``/``hi`` the range any value must lie in (open below unless ``lo_closed``),
    ``help``."""

    name: str
    unit: str
    lo: float
    hi: float
    help: str
    lo_closed: bool = False


VARIABLES = {v.name: v for v in (
    Variable("bogie_spacing", "m", 0.0, 10.0, "distance between the front and rear SCM of each "
             "bogie (suspension.groups), bogie centres kept; rounded to 1 mm"),
    Variable("bogie_distance", "m", 0.0, 100.0, "distance between the first and last bogie "
             "centres, the SCM layout of each bogie and the middle kept; rounded to 1 mm"),
    Variable("scm_length", "m", 0.0, 10.0, "SCM winding length along x (scm.length)"),
    Variable("ground.time_constant", "s", 0.0, 1.0, "ground-coil time constant tau = L/R"),
    Variable("ground.lateral_gap", "m", 0.0, 0.5, "SCM plane to ground-coil plane"),
    Variable("mmf_kat", "kAt", 0.0, 10_000.0, "SCM MMF of every evaluation"),
    Variable("suspension.k_z", "N/m", 0.0, 1e12, "vertical spring per bogie and side "
             "(turns the suspension on)"),
    Variable("suspension.c_z", "N s/m", 0.0, 1e9, "vertical damper per bogie and side "
             "(turns the suspension on)", lo_closed=True),
    Variable("suspension.bogie_mass", "kg", 0.0, 1e6, "bogie mass per bogie and side "
             "(turns the suspension on)"),
)}


# ----------------------------------------------------------------------------- overlays


def spacing_positions(cfg: Config, spacing: float) -> list[float]:
    """``vehicle.scm_x`` with each bogie's SCMs ``spacing`` apart front to rear, bogie centres
    kept, rounded to ``numerics.kernel_step``."""
    X = np.asarray(cfg.vehicle.scm_x, float)
    h = cfg.numerics.kernel_step
    out = X.copy()
    for grp, xb in zip(cfg.suspension.groups, bogie_centres(cfg)):
        idx = [k - 1 for k in grp]
        span = X[idx].max() - X[idx].min()
        scale = spacing / span if span > 0 else 0.0
        out[idx] = xb + (X[idx] - xb) * scale
    return [float(np.round(np.round(x / h) * h, 9)) for x in out]


def distance_positions(cfg: Config, distance: float, scm_x=None) -> list[float]:
    """``vehicle.scm_x`` (or ``scm_x``) with the bogie centres ``distance`` apart (first to
    last), their middle kept, each bogie's SCMs moved with its centre; rounded to the grid."""
    X = np.asarray(cfg.vehicle.scm_x if scm_x is None else scm_x, float)
    xb = np.array([X[[k - 1 for k in grp]].mean() for grp in cfg.suspension.groups])
    mid, span = 0.5 * (xb.max() + xb.min()), xb.max() - xb.min()
    scale = distance / span if span > 0 else 0.0
    out = X.copy()
    h = cfg.numerics.kernel_step
    for grp, c in zip(cfg.suspension.groups, xb):
        idx = [k - 1 for k in grp]
        out[idx] += mid + (c - mid) * scale - c
    return [float(np.round(np.round(x / h) * h, 9)) for x in out]


def realised_distance(cfg: Config, scm_x=None) -> float:
    """Distance (m) between the first and last bogie centres of ``cfg`` (or ``scm_x``)."""
    X = np.asarray(cfg.vehicle.scm_x if scm_x is None else scm_x, float)
    xb = np.array([X[[k - 1 for k in grp]].mean() for grp in cfg.suspension.groups])
    return float(np.round(xb.max() - xb.min(), 9))


def realised_spacing(cfg: Config, scm_x=None) -> float:
    """Front-to-rear SCM distance (m) of the first bogie, of ``cfg`` or of positions
    ``scm_x``."""
    X = np.asarray(cfg.vehicle.scm_x if scm_x is None else scm_x, float)
    X = X[[k - 1 for k in cfg.suspension.groups[0]]]
    return float(np.round(X.max() - X.min(), 9))


def overlay(base: Config, values: dict) -> tuple[dict, float | None]:
    """The TOML overlay (nested dict) of a design and its MMF (None: the caller's)."""
    out: dict = {}
    mmf = None
    for name, val in values.items():
        val = float(val)
        if name in ("bogie_spacing", "bogie_distance"):
            continue
        if name == "scm_length":
            out.setdefault("scm", {})["length"] = val
        elif name == "mmf_kat":
            mmf = val
        else:
            section, key = name.split(".")
            out.setdefault(section, {})[key] = val
            if section == "suspension":
                out["suspension"]["enabled"] = True
    if "bogie_spacing" in values or "bogie_distance" in values:
        X = base.vehicle.scm_x
        if "bogie_spacing" in values:
            X = spacing_positions(base, float(values["bogie_spacing"]))
        if "bogie_distance" in values:
            X = distance_positions(base, float(values["bogie_distance"]), X)
        out.setdefault("vehicle", {})["scm_x"] = X
    return out, mmf


def design_config(base: Config, values: dict) -> tuple[Config, float | None]:
    """(config of the design, its MMF or None); ConfigError if the overlay is invalid."""
    ov, mmf = overlay(base, values)
    return base.replace(**ov) if ov else base, mmf


def realised(cfg: Config, values: dict, mmf: float) -> dict:
    """The values a design really has (the spacing after rounding)."""
    out = {}
    for name in values:
        if name == "bogie_spacing":
            out[name] = realised_spacing(cfg)
        elif name == "bogie_distance":
            out[name] = realised_distance(cfg)
        elif name == "scm_length":
            out[name] = cfg.scm.length
        elif name == "mmf_kat":
            out[name] = mmf
        else:
            section, key = name.split(".")
            out[name] = float(getattr(getattr(cfg, section), key))
    return out


def toml_text(ov: dict, comment: str = "") -> str:
    """A config overlay as TOML (sections of numbers, booleans and number lists)."""
    def fmt(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, (list, tuple)):
            return "[" + ", ".join(fmt(e) for e in x) + "]"
        return repr(float(x)) if isinstance(x, float) else str(x)

    lines = [f"# {c}" for c in comment.splitlines()] if comment else []
    for section, keys in ov.items():
        lines += ["", f"[{section}]"] + [f"{k} = {fmt(v)}" for k, v in keys.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


# ----------------------------------------------------------------------------- parsing


def parse_vary(text: str, option: str = "--vary", need_n: bool = True):
    """Parse one ``--vary`` axis.

    Parameters
    ----------
    text : str
        ``NAME=LO:HI:N`` (``N`` points including both ends; ``NAME=LO:HI`` when not
        ``need_n``), NAME a design variable (module docstring).
    option : str, optional
        The option named in the error.
    need_n : bool, optional
        Whether N is required (a map) or optional (the optimiser's bounds).

    Returns
    -------
    tuple
        (name, lo, hi, n or None).

    Raises
    ------
    ConfigError
        Naming ``option`` and the allowed range.

    Examples
    --------
    >>> parse_vary("bogie_spacing=0.30:1.20:16")
    ('bogie_spacing', 0.3, 1.2, 16)
    """
    form = (f"must be NAME=LO:HI{':N' if need_n else '[:N]'} with NAME one of "
            f"{sorted(VARIABLES)}, LO <= HI inside the variable's range"
            + (", N >= 1 points" if need_n else ""))
    name, sep, rng = str(text).partition("=")
    parts = rng.split(":")
    if not sep or name not in VARIABLES or len(parts) not in ((3,) if need_n else (2, 3)):
        raise ConfigError(option, text, form)
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ConfigError(option, text, form) from None
    var = VARIABLES[name]
    above = var.lo <= lo if var.lo_closed else var.lo < lo
    if not (math.isfinite(lo) and math.isfinite(hi) and above and lo <= hi <= var.hi):
        raise ConfigError(option, text, f"{name} must satisfy {var.lo:g} "
                                        f"{'<=' if var.lo_closed else '<'} LO <= HI <= "
                                        f"{var.hi:g} {var.unit}")
    if n is not None and not (1 <= n <= MAX_POINTS and (n > 1 or lo == hi)):
        raise ConfigError(option, text, f"N must be an integer in 1..{MAX_POINTS} (1 only "
                                        "with LO = HI)")
    return name, lo, hi, n


def grid_values(name: str, lo: float, hi: float, n: int, base: Config, option="--vary"):
    """The N values of a map axis (bogie_spacing: realised, distinct after rounding)."""
    vals = np.linspace(lo, hi, n) if n > 1 else np.array([lo])
    if name in ("bogie_spacing", "bogie_distance"):
        pos, real = ((spacing_positions, realised_spacing) if name == "bogie_spacing"
                     else (distance_positions, realised_distance))
        vals = np.array([real(base, pos(base, v)) for v in vals])
        if len(np.unique(np.round(vals, 9))) != len(vals):
            raise ConfigError(option, f"{name}={lo:g}:{hi:g}:{n}", "gives spacings closer than "
                              "the 1 mm grid the SCMs are rounded to: fewer points")
    return [float(v) for v in np.round(vals, 12)]


# ----------------------------------------------------------------------------- one point


@dataclass(frozen=True)
class Constraints:
    """Design constraints: height window at 14 m/s (mm), drag limit at 14 m/s (N, both sides,
    magnitude; the reference vehicle has 3.18 kN at 310 kAt), car length the SCM windings must
    fit in (m; the reference's reach max |X| + length / 2 is 1.50 m)."""

    z_min_mm: float = 30.0
    z_max_mm: float = 50.0
    drag_max_n: float = 4000.0
    car_length_m: float = 4.0


def _num(x):
    return None if x is None or not np.isfinite(x) else float(x)


def evaluate_point(base: Config, values: dict, speeds, mmf_kat: float) -> dict:
    """Everything a map or the optimiser needs of one design point (JSON-able; module
    docstring). Never raises for a bad design: an invalid overlay gives ``valid`` False."""
    from maglev_drake.studies import stability as st

    t0 = time.perf_counter()
    try:
        cfg, mmf = design_config(base, values)
    except ConfigError as e:
        return {"values": dict(values), "valid": False, "reason": str(e), "levitates": False,
                "max_sigma_per_s": None, "wall_time_s": time.perf_counter() - t0}
    mmf = mmf_kat if mmf is None else mmf
    try:
        ds = st.stability_map(cfg, speeds, [mmf])
    except RuntimeError as e:  # the mode solver found no root: recorded, not a crash
        return {"values": realised(cfg, values, mmf), "valid": False, "reason": f"modes: {e}",
                "levitates": False, "max_sigma_per_s": None, "mmf_kat": mmf,
                "wall_time_s": time.perf_counter() - t0}
    sig = ds.sigma_per_s.isel(mmf=0).values          # (v, mode)
    zeta = ds.zeta.isel(mmf=0).values
    lev = ds.levitates.isel(mmf=0).values
    worst = np.where(lev, np.nanmax(np.where(lev[:, None], sig, -np.inf), axis=1), np.nan)
    rec = {"values": realised(cfg, values, mmf), "valid": True, "reason": "",
           "mmf_kat": mmf, "levitates": bool(lev.any()),
           "levitating_speeds_mps": [float(v) for v, ok in zip(ds.v.values, lev) if ok],
           "sigma_per_s": [_num(x) for x in worst],
           "zeta_min": [_num(np.nanmin(z)) if ok else None for z, ok in zip(zeta, lev)],
           "max_sigma_per_s": _num(np.nanmax(worst)) if lev.any() else None,
           "min_zeta": _num(np.nanmin(zeta[lev])) if lev.any() else None,
           "v_max_sigma_mps": float(ds.v.values[np.nanargmax(worst)]) if lev.any() else None}
    rec.update(_reference_speed(st, cfg, mmf, ds))
    rec["scm_extent_m"] = float(np.max(np.abs(cfg.vehicle.scm_x)) + 0.5 * cfg.scm.length)
    rec["stroke_m"] = cfg.suspension.stroke if cfg.suspension.enabled else None
    rec["wall_time_s"] = time.perf_counter() - t0
    return rec


def _reference_speed(st, cfg: Config, mmf: float, ds) -> dict:
    """Trim height, pitch, drag, static deflection and mode frequencies at :data:`V_REF`."""
    if V_REF in ds.v.values:
        d = ds.sel(v=V_REF).isel(mmf=0)
        tr = st.coupled_trim(cfg, V_REF, mmf) if bool(d.levitates) else {"levitates": False}
        f = d.f_hz.values
    else:
        tr = st.coupled_trim(cfg, V_REF, mmf)
        f = [m["f_hz"] for m in st.modes_at(cfg, tr)] if tr["levitates"] else []
    if not tr["levitates"]:
        return {"z_14_mm": None, "pitch_14_mrad": None, "drag_14_n": None,
                "deflection_14_mm": None, "f_14_hz": None}
    defl = tr.get("deflection_m")
    return {"z_14_mm": 1e3 * tr["z_m"], "pitch_14_mrad": 1e3 * tr["pitch_rad"],
            "drag_14_n": abs(tr["drag_n"]),
            "deflection_14_mm": None if defl is None else 1e3 * max(defl),
            "f_14_hz": [_num(x) for x in f]}


def check_constraints(rec: dict, con: Constraints) -> dict:
    """Which constraints a point meets (each True/False) and ``ok`` (all)."""
    valid = rec["valid"]
    z, drag = rec.get("z_14_mm"), rec.get("drag_14_n")
    out = {"geometry": bool(valid and rec["scm_extent_m"] <= 0.5 * con.car_length_m),
           "height": bool(z is not None and con.z_min_mm <= z <= con.z_max_mm),
           "drag": bool(drag is not None and drag <= con.drag_max_n),
           "stroke": bool(valid and (rec["stroke_m"] is None or (
               rec.get("deflection_14_mm") is not None
               and rec["deflection_14_mm"] <= 1e3 * rec["stroke_m"])))}
    out["ok"] = all(out.values())
    return out


# ----------------------------------------------------------------------------- the map


def point_key(base_digest: str, values: dict, speeds, mmf: float) -> str:
    """File-name key of a map point: readable prefix + hash of what it depends on."""
    payload = json.dumps({"format": POINT_FORMAT, "version": __version__, "config": base_digest,
                          "values": values, "speeds": [float(v) for v in speeds],
                          "mmf": float(mmf)}, sort_keys=True, allow_nan=False)
    h = hashlib.sha256(payload.encode()).hexdigest()[:16]
    return "_".join(f"{k.split('.')[-1]}{v:g}" for k, v in values.items()) + f"_{h}"


def _geometry(base: Config, values: dict):
    """What the coupling table of a point depends on (points sharing it share a task)."""
    return tuple((k, v) for k, v in values.items() if k in ("scm_length", "ground.lateral_gap"))


def run_points(base: Config, points: list[dict], speeds, mmf: float):
    """Evaluate ``points`` in one worker task: list of records."""
    return [evaluate_point(base, p, speeds, mmf) for p in points]


def _tasks(base: Config, todo: list[dict], slots: int) -> list[list[dict]]:
    groups: dict = {}
    for p in todo:
        groups.setdefault(_geometry(base, p), []).append(p)
    size = max(1, math.ceil(len(todo) / (KILL_SHARE * slots)))
    out = []
    for pts in groups.values():
        out += [pts[i:i + size] for i in range(0, len(pts), size)]
    return out


def _run_local(base, tasks, speeds, mmf, workers):
    from concurrent.futures import as_completed

    if workers == 1 or len(tasks) == 1:
        for t in tasks:
            yield t, run_points(base, t, speeds, mmf)
        return
    pool = _pool(workers)
    futs = {pool.submit(run_points, base, t, speeds, mmf): t for t in tasks}
    try:
        for fut in as_completed(futs):
            yield futs[fut], fut.result()
    finally:
        for fut in futs:
            fut.cancel()


@functools.lru_cache(maxsize=1)
def _pool(workers: int):
    """One pool of local worker processes per process, kept for every map and optimiser
    generation (pure numpy workers: nothing leaks; shut down at exit)."""
    import atexit
    from concurrent.futures import ProcessPoolExecutor

    from maglev_drake.studies.sweep import _NoMainContext

    ctx = _NoMainContext()  # forkserver workers that do not re-run an unguarded __main__
    ctx.set_forkserver_preload(["maglev_drake.studies.stability"])
    pool = ProcessPoolExecutor(workers, mp_context=ctx)
    atexit.register(pool.shutdown, cancel_futures=True)
    return pool


def _run_dask(base, tasks, speeds, mmf, scheduler):
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, set_as_default=False, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise ConfigError("--scheduler", scheduler, f"no dask scheduler answered: {e}") from None
    with client:
        futs = {client.submit(run_points, base, t, speeds, mmf, pure=False): i
                for i, t in enumerate(tasks)}
        for fut in as_completed(futs, loop=client.loop):
            yield tasks[futs[fut]], fut.result()


def evaluate_many(base: Config, points: list[dict], speeds, mmf: float, workers: int = 1,
                  scheduler: str | None = None, cache_dir: Path | None = None,
                  progress: bool = False) -> list[dict]:
    """Records of ``points`` (in order), reusing those finished in ``cache_dir``."""
    from tqdm.auto import tqdm

    from maglev_drake.studies.sweep import _write_atomic

    digest = base.digest()
    keys = [point_key(digest, p, speeds, mmf) for p in points]
    done = {}
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        for k in keys:
            try:
                rec = json.loads((cache_dir / f"{k}.json").read_text())
                if rec.get("key") == k:
                    done[k] = rec["record"]
            except (OSError, ValueError, KeyError):
                pass
    todo = [p for p, k in zip(points, keys) if k not in done]
    if progress:
        print(f"design: {len(points)} points, {len(points) - len(todo)} done, {len(todo)} to "
              f"run", file=sys.stderr, flush=True)
    by_values = {json.dumps(p, sort_keys=True): k for p, k in zip(points, keys)}
    if todo:
        slots = workers if scheduler is None else 4
        tasks = _tasks(base, todo, slots)
        runs = (_run_dask(base, tasks, speeds, mmf, scheduler) if scheduler
                else _run_local(base, tasks, speeds, mmf, workers))
        with tqdm(total=len(todo), desc="design", unit="point", file=sys.stderr,
                  disable=not progress) as bar:
            for pts, recs in runs:
                for p, rec in zip(pts, recs):
                    k = by_values[json.dumps(p, sort_keys=True)]
                    done[k] = rec
                    if cache_dir is not None:
                        _write_atomic(cache_dir / f"{k}.json", json.dumps(
                            {"key": k, "record": rec}, allow_nan=False))
                    bar.update()
    return [done[k] for k in keys]


def design_map(base: Config, axes: dict, speeds, mmf: float, con: Constraints, out_dir=None,
               workers: int = 1, scheduler: str | None = None, progress: bool = False):
    """Map of ``axes`` ({name: values}) over their product: (xarray Dataset, summary dict).

    Dataset dims: one per variable, then ``v`` and ``mode``; variables ``max_sigma_per_s``,
    ``min_zeta``, ``sigma_per_s`` (worst mode per speed), ``z_14_mm``, ``pitch_14_mrad``,
    ``drag_14_n``, ``deflection_14_mm``, ``f_14_hz``, ``levitates``, ``valid`` and one boolean
    per constraint (``ok_geometry``, ``ok_height``, ``ok_drag``, ``ok_stroke``, ``ok``)."""
    from maglev_drake.studies.control_run import control_label

    names = list(axes)
    grids = [axes[n] for n in names]
    points = [dict(zip(names, combo)) for combo in _product(grids)]
    cache = None if out_dir is None else Path(out_dir) / "points"
    recs = evaluate_many(base, points, speeds, mmf, workers, scheduler, cache, progress)
    for r in recs:
        r["constraints"] = check_constraints(r, con)
    ds = _assemble(names, grids, recs, speeds)
    ds.attrs.update(mmf_kat=float(mmf), config_digest=base.digest(),
                    control=control_label(base),
                    maglev_drake_version=__version__, z_min_mm=con.z_min_mm,
                    z_max_mm=con.z_max_mm, drag_max_n=con.drag_max_n,
                    car_length_m=con.car_length_m)
    strokes = [r["stroke_m"] for r in recs if r.get("stroke_m") is not None]
    if strokes:
        ds.attrs["stroke_mm"] = 1e3 * strokes[0]
    return ds, summary(names, recs)


def _product(grids):
    import itertools

    return itertools.product(*grids)


def _assemble(names, grids, recs, speeds):
    import xarray as xr

    shape = tuple(len(g) for g in grids)
    n_mode = max((len(r.get("f_14_hz") or []) for r in recs), default=0) or 2
    scal = ("max_sigma_per_s", "min_zeta", "z_14_mm", "pitch_14_mrad", "drag_14_n",
            "deflection_14_mm")
    data = {k: np.full(shape, np.nan) for k in scal}
    flags = {k: np.zeros(shape, bool) for k in ("levitates", "valid", "ok_geometry",
                                                 "ok_height", "ok_drag", "ok_stroke", "ok")}
    sig = np.full(shape + (len(speeds),), np.nan)
    f14 = np.full(shape + (n_mode,), np.nan)
    for idx, r in zip(np.ndindex(*shape), recs):
        for k in scal:
            if r.get(k) is not None:
                data[k][idx] = r[k]
        flags["levitates"][idx], flags["valid"][idx] = r["levitates"], r["valid"]
        for k, ok in r["constraints"].items():
            flags["ok" if k == "ok" else f"ok_{k}"][idx] = ok
        if r.get("sigma_per_s"):
            sig[idx] = [np.nan if s is None else s for s in r["sigma_per_s"]]
        if r.get("f_14_hz"):
            f14[idx][:len(r["f_14_hz"])] = [np.nan if f is None else f for f in r["f_14_hz"]]
    units = {"max_sigma_per_s": "1/s", "z_14_mm": "mm", "pitch_14_mrad": "mrad",
             "drag_14_n": "N", "deflection_14_mm": "mm", "min_zeta": "1"}
    dims = tuple(names)
    variables = {k: (dims, a, {"units": units[k]}) for k, a in data.items()}
    variables.update({k: (dims, a) for k, a in flags.items()})
    variables["sigma_per_s"] = (dims + ("v",), sig, {"units": "1/s",
                                                      "long_name": "worst mode per speed"})
    variables["f_14_hz"] = (dims + ("mode",), f14, {"units": "Hz"})
    coords = {n: (n, np.asarray(g, float), {"units": VARIABLES[n].unit})
              for n, g in zip(names, grids)}
    coords.update(v=("v", np.asarray(speeds, float), {"units": "m/s"}),
                  mode=("mode", np.arange(1, n_mode + 1)))
    return xr.Dataset(variables, coords=coords)


def summary(names, recs) -> dict:
    """The JSON object of ``design --json``: variables, points, best (smallest max sigma of
    the points meeting every constraint; None if none does) and best_unconstrained."""
    def best_of(rs):
        rs = [r for r in rs if r["max_sigma_per_s"] is not None]
        return min(rs, key=lambda r: r["max_sigma_per_s"]) if rs else None

    pts = [{k: r.get(k) for k in ("values", "max_sigma_per_s", "min_zeta", "levitates", "valid",
                                  "reason", "v_max_sigma_mps", "levitating_speeds_mps",
                                  "z_14_mm", "pitch_14_mrad", "drag_14_n", "deflection_14_mm",
                                  "f_14_hz", "constraints", "mmf_kat")} for r in recs]
    return {"variables": [{"name": n, "unit": VARIABLES[n].unit} for n in names],
            "points": pts, "best": best_of([p for p in pts if p["constraints"]["ok"]]),
            "best_unconstrained": best_of(pts)}


def check_cost(cfg: Config, names, n_points: int, n_speeds: int, workers: int,
               scheduler, key: str, value, what: str, extra_s: float = 0.0) -> None:
    """Refuse (:class:`ConfigError` naming ``key``, exit 2) ``n_points`` designs x ``n_speeds``
    speeds whose estimated wall time (:data:`RATE_S` per point and speed, x
    :data:`SUSPENDED_FACTOR` for the suspended vehicle or a suspension variable among ``names``,
    over ``workers``; ``extra_s`` added) is over :func:`maglev_drake.inputs.time_budget`."""
    from maglev_drake.inputs import check_budget

    suspended = cfg.suspension.enabled or any(n.startswith(("suspension.", "bogie_"))
                                              for n in names)
    rate = RATE_S * (SUSPENDED_FACTOR if suspended else 1.0)
    check_budget(key, value, f"{what} of {n_points} points x {n_speeds} speeds",
                 seconds=n_points * n_speeds * rate / (1 if scheduler else workers) + extra_s)
