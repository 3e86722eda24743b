"""The traversing-method sweep (paper §5.2): one run per initial height z(0), speed v and MMF.

For every case of the grid z(0) x v x MMF (the paper's 21 x 3 x 3 = 189 by default) the vehicle
starts at rest in heave and pitch at height z(0) and runs at constant speed for ``duration`` s;
the two steps of :func:`maglev_drake.studies.simulate.run_case` (``simulate``, ``run_summary``) reduce the
run to the §5.2 metrics z_mean = mean z(t), z_amp = (max z - min z) / 2, the same for the pitch,
and the dominant (modal and beat) frequencies.

Guarantees
----------
* Resumable: each finished case is written on its own, atomically (temporary file, then
  ``os.replace``), to ``DIR/cases/<key>.json`` as soon as it completes. The key hashes everything
  the result depends on (config digest, model, duration, dof, package version, z(0), v, MMF), so
  killing the sweep loses no finished case and rerunning the same command computes only the
  missing ones (the log line says "N cases done, M to run"). Cases recorded with status
  ``"error"`` (an exception in the worker, e.g. out of memory) are not physical outcomes and are
  run again; every other status (``"ok"``, ``"out_of_range"``, ``"touchdown"``,
  ``"solver_failure"``) is final.
* A failing case never stops the sweep: its status and reason are recorded and counted.
* Results: ``DIR/sweep.nc`` (one Dataset on dims z0, v, mmf, with the theory equilibrium
  ``z0_theory`` on v, mmf from :func:`maglev_drake.em.equilibrium.equilibria`) and ``DIR/sweep.csv``
  (one row per case), and the Dataset as MATLAB ``DIR/sweep.mat``, all written atomically; each case's time series only with
  ``keep_series`` (``DIR/series/<key>.nc``).

Batching: cases of any speed and MMF run together, many vehicles in one Drake diagram, with
the same integrator and metrics as a single run (table model:
:func:`maglev_drake.studies.batch_simulate.simulate_batch`, each vehicle on its speed's tables;
coupled model: :func:`maglev_drake.studies.batch_simulate.simulate_batch_coupled`, each vehicle
on its own coil line, bitwise the single run's metrics), in batches of
``ceil(n / (KILL_SHARE slots))`` cases, so the batches in flight when a sweep is killed hold at
most ~1/:data:`KILL_SHARE` of the work.
Each case's file is still written on its own when its batch returns, so resuming works per
case. A table batch in which any vehicle fails runs its cases one by one (see
:mod:`maglev_drake.studies.batch_simulate`); a coupled batch ends a failing vehicle's run where
its single run ends and goes on. ``case_fn`` and ``keep_series`` (the full record
of a single run) run case by case through :func:`maglev_drake.studies.simulate.run_case`'s steps;
every other case goes through a batch, even alone, so a resumed sweep (whose missing cases are
split differently) equals the uninterrupted one bitwise.

Execution: locally, a ``ProcessPoolExecutor`` on all cores whose worker processes are replaced
every :data:`MAX_TASKS_PER_CHILD` tasks (Drake's Python LeafSystems leak across diagrams built in
one process, DESIGN.md §5; the compiled engine's workers leak nothing and live the whole sweep,
keeping what they cache per process: force tables, the steady currents' kernel rows), forked from a server that has the simulator imported already; or,
with ``scheduler``, the tasks of an existing ``dask.distributed`` cluster. Workers get the
config dataclass and return plain values; all files are written by the calling process, so a
remote cluster needs no shared file system. Missing force tables are computed once, up
front, in the calling process; each worker loads a (v, MMF) table once from the shared cache.
Dask workers are not recycled by the sweep: each case leaves ~5 MB behind in its worker (the
leaked diagram holds its spline table), so for long sweeps start the workers with
``--lifetime ... --lifetime-restart``. All runs use the 3-DOF vehicle (x, heave, pitch).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import multiprocessing
import os
import sys
import tempfile
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from maglev_drake import __version__
from maglev_drake.config import Config, ConfigError
from maglev_drake.inputs import default_workers
from maglev_drake.vehicle_model import describe

if TYPE_CHECKING:  # xarray is imported where it is used: the CLI starts the workers first
    import xarray as xr

CASE_FORMAT = 2  # 2: comfort fields
MAX_TASKS_PER_CHILD = 24
MAX_BATCH = 64  # cases per diagram
MODELS = ("table", "coupled")
KILL_SHARE = 10  # a killed sweep loses at most ~1/KILL_SHARE of its cases
FINAL = ("ok", "out_of_range", "touchdown", "solver_failure")
DOF = 3
MAX_VALUES = 10_000  # values of one grid axis
# Core seconds per simulated case-second of the batched table model (~0.004 measured on the
# idle 2-core machine: ~40 ms per 10 s case in a batch, summary included; x4 for a loaded
# machine) and per-process memory of a worker (Drake imported).
BATCH_RATE_S = 0.015
WORKER_BYTES = 4e8
POOL_START_S = 5.0  # local worker processes importing Drake, in parallel


@dataclass(frozen=True)
class Case:
    """One run of the grid: initial height (mm), speed (m/s), MMF (kAt)."""

    z0_mm: float
    v: float
    mmf: float


# ----------------------------------------------------------------------------- parsing


def parse_range(text: str, option: str, lo: float, hi: float) -> np.ndarray:
    """The values of a ``START:STOP:STEP`` option (STOP included).

    Parameters
    ----------
    text : str
        ``"START:STOP:STEP"``.
    option : str
        The option named in the error.
    lo, hi : float
        Open bounds every value must lie in.

    Returns
    -------
    ndarray
        The values, rounded to 1e-9.

    A bad text raises ConfigError naming ``option`` and the allowed form.

    Examples
    --------
    >>> parse_range("30:34:2", "--z0-mm", 0.0, 100.0).tolist()
    [30.0, 32.0, 34.0]
    """
    form = f"must be START:STOP:STEP with {lo:g} < START <= STOP < {hi:g} and STEP > 0, " \
           "STOP - START a multiple of STEP"
    try:
        start, stop, step = (float(p) for p in text.split(":"))
    except ValueError:
        raise ConfigError(option, text, form) from None
    if not (all(map(math.isfinite, (start, stop, step))) and step > 0
            and lo < start <= stop < hi):
        raise ConfigError(option, text, form)
    n = (stop - start) / step
    if abs(n - round(n)) > 1e-6:
        raise ConfigError(option, text, form)
    if n + 1 > MAX_VALUES:
        raise ConfigError(option, text, f"gives {n + 1:.3g} values: at most {MAX_VALUES}")
    return np.round(start + step * np.arange(round(n) + 1), 9)


def parse_list(text: str | None, option: str, default, lo: float, hi: float) -> np.ndarray:
    """Comma-separated distinct numbers in ``(lo, hi)``; ``None`` gives ``default``."""
    if text is None:
        return np.asarray(default, float)
    form = f"must be a comma-separated list of distinct numbers in ({lo:g}, {hi:g})"
    if text.count(",") >= MAX_VALUES:
        raise ConfigError(option, text, f"must list at most {MAX_VALUES} values")
    try:
        vals = [float(p) for p in text.split(",")]
    except ValueError:
        raise ConfigError(option, text, form) from None
    if not vals or len(set(vals)) != len(vals) or not all(lo < x < hi for x in vals):
        raise ConfigError(option, text, form)
    return np.asarray(vals)


# ----------------------------------------------------------------------------- case keys


def case_key(cfg_digest: str, model: str, duration: float, case: Case,
             engine: str = "drake") -> str:
    """File-name key of one case: readable prefix + hash of everything the result depends on
    (the engine too, when it is the compiled one: the Drake keys stay as they were)."""
    fields = {"format": CASE_FORMAT, "version": __version__, "config": cfg_digest,
              "model": model, "duration": duration, "dof": DOF,
              "z0_mm": case.z0_mm, "v": case.v, "mmf": case.mmf}
    if engine != "drake":
        fields["engine"] = engine
    payload = json.dumps(fields, sort_keys=True, allow_nan=False)
    h = hashlib.sha256(payload.encode()).hexdigest()[:16]
    return f"z{case.z0_mm:g}_v{case.v:g}_mmf{case.mmf:g}_{h}"


def _check_scheduler(key: str, address) -> None:
    """A ``tcp://HOST:PORT`` address must answer a TCP connection within 3 s (other schemes are
    left to dask)."""
    import socket
    from urllib.parse import urlsplit

    if not isinstance(address, str) or not address.strip():
        raise ConfigError(key, address, "must be a scheduler address tcp://HOST:PORT")
    u = urlsplit(address if "://" in address else f"tcp://{address}")
    if u.scheme != "tcp":
        return
    try:
        host, port = u.hostname, u.port
    except ValueError:
        host = port = None
    if not host or port is None:
        raise ConfigError(key, address, "must be a scheduler address tcp://HOST:PORT")
    try:
        socket.create_connection((host, port), timeout=3.0).close()
    except OSError as e:
        raise ConfigError(key, address, f"no scheduler answers at {host}:{port} within 3 s "
                                        f"({e.strerror or type(e).__name__})") from None


def _check_grid(cfg: Config, key: dict, z0_mm, speeds, mmfs) -> dict:
    """The sweep's grid as arrays, each a list of distinct valid values (``key``: the names)."""
    from maglev_drake.inputs import check_mmf, check_speed, check_z0

    grid = {}
    for name, values, default in (("z0_mm", z0_mm, None), ("speeds", speeds, cfg.numerics.speeds),
                                  ("mmfs", mmfs, cfg.numerics.mmfs_kat)):
        values = default if values is None else values
        try:
            arr = np.atleast_1d(np.asarray(values, float))
        except (TypeError, ValueError, OverflowError):
            raise ConfigError(key[name], values, "must be a list of numbers") from None
        if arr.ndim != 1 or not 1 <= len(arr) <= MAX_VALUES or len(set(arr.tolist())) != len(arr):
            raise ConfigError(key[name], values, f"must list 1 to {MAX_VALUES} distinct numbers")
        check = {"z0_mm": lambda k, x: check_z0(k, x, cfg),
                 "speeds": lambda k, x: check_speed(k, x, cfg), "mmfs": check_mmf}[name]
        for x in arr:
            check(key[name], float(x))
        grid[name] = arr
    return grid


def default_engine(model: str) -> str:
    """The engine a sweep of ``model`` runs on by default: the compiled engine for the coupled
    model (the same records as Drake's, ~8x faster per case), Drake for the table model."""
    return "compiled" if model == "coupled" else "drake"


def check_sweep(cfg: Config, out_dir, model, z0_mm, speeds, mmfs, duration, workers,
                scheduler, keep_series=False, case_fn=None, names=None, engine=None):
    """Check every input of :func:`run_sweep`, its output folder, the scheduler's address and
    the estimated cost (memory per worker, wall time of all cases) before any work.

    Returns ``(z0_mm, speeds, mmfs, duration)`` as arrays and a float. ``names`` maps a
    parameter to the name the caller shows (``{"speeds": "--v", ...}``).
    """
    from maglev_drake.em.force_tables import check_table_cost
    from maglev_drake.inputs import check_budget, check_count, check_duration, check_out_dir
    from maglev_drake.studies.run_settings import COMPILED_RATE_S, RUN_RATE_S, run_cost

    key = {k: k for k in ("out_dir", "model", "z0_mm", "speeds", "mmfs", "duration", "workers",
                          "scheduler", "engine")}
    key.update(names or {})
    engine = default_engine(model) if engine is None else engine
    describe(cfg, model, DOF, engine=engine,
             names={"force": (key["model"], model), "engine": (key["engine"], engine)}
             ).require("sweep")
    if model not in MODELS:
        raise ConfigError(key["model"], model, f"must be one of {MODELS}")
    duration = check_duration(key["duration"], duration, cfg)
    grid = _check_grid(cfg, key, z0_mm, speeds, mmfs)
    if scheduler is not None:
        if workers is not None:
            raise ConfigError(key["workers"], workers, f"cannot be combined with "
                              f"{key['scheduler']}")
        _check_scheduler(key["scheduler"], scheduler)
        n_workers = 1
    else:
        n_workers = default_workers() if workers is None else \
            check_count(key["workers"], workers, 1, 256)
    if case_fn is not None and keep_series:
        raise ValueError("keep_series needs the default case function (simulate.simulate)")
    check_out_dir(key["out_dir"], out_dir)
    n_cases = len(grid["z0_mm"]) * len(grid["speeds"]) * len(grid["mmfs"])
    batched = model == "table" and case_fn is None and not keep_series
    per_case, _ = run_cost(cfg, model, duration, DOF, engine=engine)
    in_flight = min(MAX_BATCH, n_cases) if batched else 1
    rate = (BATCH_RATE_S if batched else COMPILED_RATE_S if engine == "compiled"
            else RUN_RATE_S[model])
    check_budget(key["duration"], duration,
                 f"a sweep of {n_cases} cases x {duration:g} s ({model} model, {n_workers} "
                 "workers)", nbytes=n_workers * (WORKER_BYTES + in_flight * per_case),
                 seconds=(0 if scheduler else POOL_START_S) + n_cases * duration * rate / n_workers)
    check_table_cost(cfg.replace(numerics={"speeds": [float(v) for v in grid["speeds"]]}))
    return grid["z0_mm"], grid["speeds"], grid["mmfs"], duration, engine


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".part")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _read_case(path: Path, key: str) -> dict | None:
    """A finished case's record, or None if missing, unreadable or to be rerun."""
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if rec.get("key") != key or rec.get("result", {}).get("status") not in FINAL:
        return None
    return rec


# ----------------------------------------------------------------------------- worker side

# Numeric results per case: name -> (units, long name). Heights in m, angles in rad (as the
# runner's records); the modal peaks are those of z_ddot and pitch_ddot (lambda_1 < lambda_2).
FIELDS = {
    "z_mean": ("m", "mean of z(t), down +"),
    "z_amp": ("m", "(max z - min z) / 2"),
    "pitch_mean": ("rad", "mean of the pitch gamma(t), nose up +"),
    "pitch_amp": ("rad", "(max gamma - min gamma) / 2"),
    "z_mode1_hz": ("Hz", "lower modal peak of z_ddot"),
    "z_mode2_hz": ("Hz", "upper modal peak of z_ddot"),
    "pitch_mode1_hz": ("Hz", "lower modal peak of pitch_ddot"),
    "pitch_mode2_hz": ("Hz", "upper modal peak of pitch_ddot"),
    "z_beat_hz": ("Hz", "beat frequency of z (envelope)"),
    "pitch_beat_hz": ("Hz", "beat frequency of the pitch (envelope)"),
    "z_growth_per_s": ("1/s", "growth rate sigma of the envelope of z, exp(sigma t)"),
    "pitch_growth_per_s": ("1/s", "growth rate sigma of the envelope of the pitch"),
    "z_amp_5s": ("m", "z_amp over the first 5 s of the run"),
    **{f"{k}_{loc}": (u, f"{name} at the body {loc} (studies/comfort.py)")
       for k, u, name in (("wz", "1", "Sperling ride index Wz"),
                          ("aw", "m/s^2", "ISO 2631-1 Wk-weighted r.m.s. acceleration"))
       for loc in ("centre", "front", "rear")},
    "touchdowns": ("1", "landings on the wheels after the start (coupled model: the landing "
                        "wheels are a contact, studies/whole_run.py)"),
    "first_touchdown_s": ("s", "time of the first landing on the wheels"),
    "time_on_wheels_s": ("s", "time with a wheel load"),
    "peak_wheel_force_n": ("N", "largest total wheel load"),
    "steps": ("1", "integrator steps"),
    "wall_time": ("s", "wall time of the case in its worker (build, run, summary; a batched "
                       "case: its share of the batch)"),
}
STRINGS = ("status", "message")


def _flat(summary: dict) -> dict:
    """The sweep's fields from a :func:`maglev_drake.studies.simulate.run_summary` dict."""
    out = {k: summary.get(k) for k in ("z_mean", "z_amp", "pitch_mean", "pitch_amp")}
    for sig in ("z", "pitch"):
        peaks = summary.get("modal_peaks", {}).get(f"{sig}_ddot", [])
        for i in (0, 1):
            out[f"{sig}_mode{i + 1}_hz"] = peaks[i]["freq_hz"] if i < len(peaks) else None
        out[f"{sig}_beat_hz"] = summary.get("beat_hz", {}).get(sig)
        out[f"{sig}_growth_per_s"] = summary.get("envelope_rate_per_s", {}).get(sig)
    out["z_amp_5s"] = summary.get("z_amp_5s")
    comfort = summary.get("comfort", {})
    for loc in ("centre", "front", "rear"):
        out[f"wz_{loc}"] = comfort.get(loc, {}).get("sperling_wz")
        out[f"aw_{loc}"] = comfort.get(loc, {}).get("iso_aw_mps2")
    wheels = summary.get("wheels") or {}
    out["touchdowns"] = wheels.get("touchdowns")
    out["first_touchdown_s"] = (wheels.get("first_touchdown") or {}).get("t_s")
    out["time_on_wheels_s"] = wheels.get("time_on_wheels_s")
    out["peak_wheel_force_n"] = wheels.get("peak_wheel_force_n")
    out["steps"] = summary.get("steps")
    out.update(status=summary["status"], message=summary.get("message", ""))
    return _plain(out)


def _plain(result: dict) -> dict:
    """JSON-safe copy: numpy scalars to Python numbers, non-finite floats to None."""
    out = {}
    for k, v in result.items():
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


@functools.lru_cache(maxsize=16)
def _tables(cfg: Config, v: float, mmf: float) -> xr.Dataset:
    """Force tables of one (v, MMF), loaded once per worker process (cfg is hashable)."""
    from maglev_drake.em.force_tables import table_for

    return table_for(cfg, v, mmf)


def run_one(case_fn, cfg: Config, model: str, case: Case, duration: float,
            keep_series: bool, engine: str = "drake") -> tuple[dict, xr.Dataset | None]:
    """Run one case in a worker: (sweep fields, time series or None). Never raises: an
    exception becomes status ``"error"`` with its type, text and the line that raised it.

    ``case_fn`` None means the two steps of :func:`maglev_drake.studies.simulate.run_case`
    (``simulate`` then ``run_summary``), here with the worker's cached force tables and the
    record kept for ``keep_series``.
    """
    t0 = time.perf_counter()
    series = None
    try:
        if case_fn is not None:
            summary = case_fn(cfg, model, case.v, case.mmf, case.z0_mm, duration=duration, dof=DOF)
        else:
            from maglev_drake.studies.simulate import run_summary, simulate

            tables = _tables(cfg, case.v, case.mmf) if model == "table" else None
            res = simulate(cfg, model, case.v, case.mmf, case.z0_mm, duration, DOF,
                           tables=tables, engine=engine)
            summary = run_summary(res)
            series = res.dataset if keep_series else None
        out = _flat(summary)
    except Exception as e:  # recorded, the sweep goes on
        tb = traceback.extract_tb(e.__traceback__)[-1]
        out = {"status": "error",
               "message": f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})"}
        series = None
    out["wall_time"] = time.perf_counter() - t0
    return out, series


def run_batch(cfg: Config, cases: tuple, duration: float,
              model: str = "table") -> list[tuple[dict, None]]:
    """Run cases (any speeds and MMFs) in one diagram in a worker: per case (sweep fields, None), ``wall_time`` the case's share of the batch. Never
    raises (like :func:`run_one`)."""
    t0 = time.perf_counter()
    try:
        from maglev_drake.studies.batch_simulate import simulate_batch, simulate_batch_coupled

        v, mmf, z0 = ([getattr(c, k) for c in cases] for k in ("v", "mmf", "z0_mm"))
        if model == "coupled":
            summaries = simulate_batch_coupled(cfg, v, mmf, z0, duration)
        else:
            # every batch scales the same tables (the cache's first MMF; F ∝ MMF^2), so a
            # case's forces, hence its result, do not depend on which batch it is in
            ref = float(cfg.numerics.mmfs_kat[0])
            tables = {vk: _tables(cfg, vk, ref) for vk in dict.fromkeys(v)}
            summaries = simulate_batch(cfg, v, mmf, z0, duration, tables=tables)
        outs = [_flat(s) for s in summaries]
    except Exception as e:  # recorded for every case of the batch, the sweep goes on
        tb = traceback.extract_tb(e.__traceback__)[-1]
        outs = [{"status": "error",
                 "message": f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})"}
                for _ in cases]
    share = (time.perf_counter() - t0) / len(cases)
    return [({**o, "wall_time": share}, None) for o in outs]


def run_task(case_fn, cfg: Config, model: str, cases: tuple, duration: float,
             keep_series: bool, engine: str = "drake") -> list[tuple[dict, xr.Dataset | None]]:
    """One worker task: cases one by one (:func:`run_one`: ``case_fn``, ``keep_series`` or the
    compiled engine), or a Drake batch of any size (:func:`run_batch`: even a lone case goes
    through the batch, so a case's result never depends on how the missing cases of a resumed
    sweep were split). The suspended vehicle and the ``[control]`` closed loop run case by
    case: the batch diagram holds rigid open-loop vehicles only."""
    if (case_fn is not None or keep_series or engine == "compiled" or cfg.suspension.enabled
            or cfg.control.enabled):
        return [run_one(case_fn, cfg, model, c, duration, keep_series, engine) for c in cases]
    return run_batch(cfg, cases, duration, model)


def _tasks(todo, model, batched, slots):
    """Tuples of cases, one per worker task: singletons, or (batched models: cases of any speed
    and MMF together) batches of ``ceil(n / (KILL_SHARE slots))`` cases (at most
    :data:`MAX_BATCH`), so that the batches in flight when a sweep is killed hold at most about
    1/KILL_SHARE of the work."""
    if not batched:
        return [(c,) for c in todo]
    size = max(1, min(MAX_BATCH, math.ceil(len(todo) / (KILL_SHARE * slots))))
    return [tuple(todo[i:i + size]) for i in range(0, len(todo), size)]


# ----------------------------------------------------------------------------- the sweep


def _theory(cfg: Config, speeds, mmfs) -> xr.DataArray:
    """Theory equilibrium z0 (m) per (v, MMF)."""
    import xarray as xr

    from maglev_drake.em.equilibrium import equilibria
    from maglev_drake.em.force_tables import table_for

    z0 = np.full((len(speeds), len(mmfs)), np.nan)
    for i, v in enumerate(speeds):
        tab = table_for(cfg, float(v), float(mmfs[0]))  # forces scale exactly with MMF^2
        scale = xr.DataArray((mmfs / mmfs[0]) ** 2, dims="mmf", coords={"mmf": mmfs})
        tabs = (tab[["fz_mean"]] * scale).expand_dims(v=[v]).transpose("v", "mmf", ...)
        for j, eq in enumerate(equilibria(tabs, cfg.vehicle.mass, cfg.vehicle.gravity)):
            z0[i, j] = np.nan if eq.z0 is None else eq.z0
    return xr.DataArray(z0, dims=("v", "mmf"),
                        attrs={"units": "m", "long_name": "theory equilibrium height (paper §3)"})


def _outcomes(fut, cases) -> list[tuple[dict, xr.Dataset | None]]:
    try:
        return fut.result()
    except Exception as e:  # its worker process died: recorded, retried next run
        return [({"status": "error", "message": f"{type(e).__name__}: {e}"}, None)
                for _ in cases]


# What the local workers start with, per engine: Drake's batch simulator, or the compiled engine
PRELOAD = {"drake": "maglev_drake.studies.worker_preload",
           "compiled": "maglev_drake.studies.engine_preload"}


def preload(engine: str, cfg: Config | None = None) -> str:
    """The workers' preload module of ``engine`` (:data:`PRELOAD`) for ``cfg``'s vehicle: the
    compiled engine's suspended vehicle warms its own record too."""
    if engine == "compiled" and cfg is not None and cfg.suspension.enabled:
        return "maglev_drake.studies.engine_preload_suspended"
    return PRELOAD[engine]


def start_local_workers(engine: str = "drake", cfg: Config | None = None) -> None:
    """Start the local workers' fork server now, in the background: it imports the simulator
    of ``engine`` for ``cfg``'s vehicle (:func:`preload`, ~1-3 s) while the caller goes on
    (checks its inputs, imports the rest); the sweep's pool then forks its workers from it.
    Without this call the pool starts it itself."""
    from multiprocessing import forkserver

    forkserver.set_forkserver_preload([preload(engine, cfg)])
    forkserver.ensure_running()


def stop_local_workers() -> None:
    """Tell the local workers' fork server to exit now, without waiting for it (else it exits
    with this process and holds the process's output streams while it tears down)."""
    import threading
    from multiprocessing import forkserver

    stop = getattr(forkserver._forkserver, "_stop", None)  # CPython >= 3.8; it waits
    if stop is not None:
        threading.Thread(target=stop, name="forkserver-stop", daemon=True).start()


class _NoMainWorker(multiprocessing.context.ForkServerProcess):
    """A forkserver worker that does not re-run the parent's ``__main__`` script.

    multiprocessing starts each worker by importing the parent's main script (as
    ``__mp_main__``) unless the main module has a spec; an unguarded script (no
    ``if __name__ == "__main__":``) would then start the sweep again inside every worker.
    The sweep's tasks live in this package, so while a worker is launched the main module
    is given the spec name ``__main__``, which the child skips.
    """

    @staticmethod
    def _Popen(process_obj):
        import importlib.machinery

        main = sys.modules["__main__"]
        if getattr(main, "__spec__", None) is not None:
            return multiprocessing.context.ForkServerProcess._Popen(process_obj)
        main.__spec__ = importlib.machinery.ModuleSpec("__main__", None)
        try:
            return multiprocessing.context.ForkServerProcess._Popen(process_obj)
        finally:
            main.__spec__ = None


class _NoMainContext(multiprocessing.context.ForkServerContext):
    Process = _NoMainWorker


def _run_local(make_tasks, args, workers, case_fn, engine="drake", task_fn=None, cfg=None):
    """Yield (case, outcome) as local worker processes finish their tasks: ``task_fn(*args(
    task))`` (default :func:`run_task`), a list of (result, series) per case of the task; the
    workers start from :func:`preload` of ``engine`` and ``cfg``.

    At most one task per worker is in flight: with a queued backlog, CPython 3.11-3.14's
    ProcessPoolExecutor stops replacing workers that reached ``max_tasks_per_child`` and hangs
    (python/cpython#115634); submitting as tasks finish never builds that backlog.
    """
    n = workers or default_workers()
    ctx = multiprocessing.get_context("forkserver")
    if case_fn is None or case_fn.__module__ != "__main__":
        ctx = _NoMainContext()
    ctx.set_forkserver_preload([preload(engine, cfg) if case_fn is None else case_fn.__module__])
    recycle = MAX_TASKS_PER_CHILD if engine == "drake" or case_fn is not None else None
    pool = ProcessPoolExecutor(n, mp_context=ctx, max_tasks_per_child=recycle)
    queue, running = iter(make_tasks(n)), {}
    try:
        while True:
            while len(running) < n and (task := next(queue, None)) is not None:
                running[pool.submit(task_fn or run_task, *args(task))] = task
            if not running:
                return
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                task = running.pop(fut)
                yield from zip(task, _outcomes(fut, task))
    finally:
        pool.shutdown(cancel_futures=True)


def _run_dask(make_tasks, args, scheduler):
    """Yield (case, outcome) as the tasks of a dask.distributed cluster finish them."""
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, set_as_default=False, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise ConfigError("scheduler", scheduler, f"no dask scheduler answered: {e}") from None
    with client:
        slots = max(1, sum(client.nthreads().values()))
        futures = {client.submit(run_task, *args(task), pure=False): task
                   for task in make_tasks(slots)}
        for fut in as_completed(futures, loop=client.loop):
            task = futures[fut]
            yield from zip(task, _outcomes(fut, task))


def run_sweep(cfg: Config, out_dir, model: str = "table", z0_mm=np.arange(30.0, 51.0),
              speeds=None, mmfs=None, duration: float | None = None, workers: int | None = None,
              scheduler: str | None = None, keep_series: bool = False, case_fn=None,
              progress: bool = True, names: dict | None = None,
              engine: str | None = None) -> xr.Dataset:
    """Run (or resume) the sweep into ``out_dir``; return the results Dataset.

    Parameters
    ----------
    cfg : Config
    out_dir : path
        Output folder; cases already finished there (same key) are reused.
    model : {"table", "coupled"}
    z0_mm, speeds, mmfs : array_like
        Grid: initial heights (mm), speeds (m/s, default ``cfg.numerics.speeds``), MMFs (kAt,
        default ``cfg.numerics.mmfs_kat``).
    duration : float, optional
        Simulated time per case, s (default ``cfg.numerics.duration``).
    workers, scheduler : int, optional; str, optional
        Local worker processes (default: all cores), or a ``dask.distributed`` scheduler's address.
    keep_series : bool
        Also write each case's time series to ``out_dir/series/<key>.nc``.
    case_fn : callable, optional
        Picklable module-level replacement for :func:`maglev_drake.studies.simulate.run_case` (same
        call and result); not with ``keep_series``.
    progress : bool
        Log line and tqdm progress bar (ETA) on stderr.
    names : dict, optional
        Names to show in input errors, per parameter (the CLI's options).
    engine : {"compiled", "drake"}, optional
        Default :func:`default_engine`; the results' attribute ``engine`` says which ran.

    Every input, the output folder, the scheduler address and the estimated cost are checked
    (:func:`check_sweep`) before any work: a bad one raises ConfigError.

    Returns
    -------
    xarray.Dataset
        Dims ``z0`` (mm), ``v``, ``mmf``; the :data:`FIELDS` (metrics of ``run_case`` in m and
        rad, modal and beat frequencies, steps, wall time), ``status`` and ``message`` (strings);
        ``z0_theory`` (v, mmf), m. Also written to ``sweep.nc``, ``sweep.mat``
        (:mod:`maglev_drake.studies.matlab`) and ``sweep.csv``.
    """
    z0_mm, speeds, mmfs, duration, engine = check_sweep(
        cfg, out_dir, model, z0_mm, speeds, mmfs, duration, workers, scheduler, keep_series,
        case_fn, names, engine)
    sw = _start(cfg, Path(out_dir), model, duration, keep_series, (z0_mm, speeds, mmfs),
                engine)
    records = _finished(sw)
    todo = [c for c in sw.keys if c not in records]
    n_reused = len(records)
    if progress:
        _report_start(sw, n_reused, len(todo), scheduler, workers)
    theory = functools.partial(_theory, cfg, speeds, mmfs)
    z0_theory = _run_cases(sw, todo, records, (case_fn, scheduler, workers, progress), theory)
    ds = _results(sw, records, (z0_mm, speeds, mmfs),
                  theory() if z0_theory is None else z0_theory, n_reused, len(todo))
    if progress:
        _report_end(ds, sw.out)
    return ds


@dataclass(frozen=True)
class _Sweep:
    """What every case of one sweep shares: its inputs, its cases' keys (in grid order) and the
    folder their records go to."""

    cfg: Config
    out: Path
    model: str
    duration: float
    keep_series: bool
    digest: str
    keys: dict
    engine: str = "drake"


def _start(cfg: Config, out: Path, model: str, duration: float, keep_series: bool,
           grid, engine: str = "drake") -> _Sweep:
    """The sweep's folders, its force tables and every case of the grid ``(z0, v, mmf)``."""
    from maglev_drake.em.force_tables import ensure_tables

    (out / "cases").mkdir(parents=True, exist_ok=True)
    if keep_series:
        (out / "series").mkdir(exist_ok=True)
    z0_mm, speeds, mmfs = grid
    ensure_tables(cfg, speeds)
    digest = cfg.digest()
    cases = [Case(float(z), float(v), float(m)) for z in z0_mm for v in speeds for m in mmfs]
    keys = {c: case_key(digest, model, duration, c, engine) for c in cases}
    return _Sweep(cfg, out, model, duration, keep_series, digest, keys, engine)


def _finished(sw: _Sweep) -> dict:
    """The records of the cases already finished in the folder (with their series if kept)."""
    records = {}
    for c, key in sw.keys.items():
        rec = _read_case(sw.out / "cases" / f"{key}.json", key)
        if rec is not None and (not sw.keep_series or (sw.out / "series" / f"{key}.nc").exists()):
            records[c] = rec
    return records


def _run_cases(sw: _Sweep, todo: list, records: dict, how: tuple, theory):
    """Run ``todo`` (``how`` = (case_fn, scheduler, workers, progress)), writing each record as
    it comes into the folder and ``records``; the theory's z0 (``theory()``) is computed in a
    thread while the workers start. Return it, or None with nothing to run."""
    from tqdm.auto import tqdm

    from maglev_drake.em.force_tables import save_atomic

    if not todo:
        return None
    case_fn, scheduler, workers, progress = how

    def args(task):
        return case_fn, sw.cfg, sw.model, task, sw.duration, sw.keep_series, sw.engine

    # Drake batches many vehicles in one diagram; the compiled engine runs a case at a time,
    # so its tasks are single cases (no worker idles at the end behind a batch)
    batched = case_fn is None and not sw.keep_series and sw.engine == "drake"
    make_tasks = functools.partial(_tasks, todo, sw.model, batched)
    runs = _run_dask(make_tasks, args, scheduler) if scheduler else \
        _run_local(make_tasks, args, workers, case_fn, sw.engine, cfg=sw.cfg)
    # the theory in a thread: it runs while this one waits for the workers to start
    with ThreadPoolExecutor(1, thread_name_prefix="sweep-theory") as side:
        z0_theory = side.submit(theory)
        with closing(runs), tqdm(total=len(todo), desc="sweep", unit="case", file=sys.stderr,
                                 disable=not progress) as bar:
            for c, (result, series) in runs:
                if series is not None:
                    save_atomic(series, sw.out / "series" / f"{sw.keys[c]}.nc")
                records[c] = _record(sw, c, result)
                bar.update()
        return z0_theory.result()


def _record(sw: _Sweep, c: Case, result: dict) -> dict:
    """Case ``c``'s record, written to its JSON file in the folder."""
    key = sw.keys[c]
    rec = {"key": key, "format": CASE_FORMAT, "model": sw.model,
           "duration": sw.duration, "config_digest": sw.digest,
           "case": {"z0_mm": c.z0_mm, "v": c.v, "mmf": c.mmf}, "result": result}
    _write_atomic(sw.out / "cases" / f"{key}.json", json.dumps(rec, indent=1, allow_nan=False))
    return rec


def _results(sw: _Sweep, records: dict, grid, z0_theory, n_reused: int,
             n_computed: int) -> xr.Dataset:
    """The results Dataset of every record on the grid, written as sweep.nc, .mat and .csv."""
    from maglev_drake.em.force_tables import save_atomic
    from maglev_drake.studies.control_run import control_label
    from maglev_drake.studies.matlab import save_mat

    z0_mm, speeds, mmfs = grid
    ds = _assemble(records, z0_mm, speeds, mmfs)
    ds["z0_theory"] = z0_theory.assign_coords(v=speeds, mmf=mmfs)
    n_ok = int((ds.status.values.ravel() == "ok").sum())
    ds.attrs.update(model=sw.model, engine=sw.engine, config_digest=sw.digest,
                    control=control_label(sw.cfg),
                    duration_s=sw.duration, dof=DOF,
                    maglev_drake_version=__version__, cases=len(sw.keys), cases_ok=n_ok,
                    cases_failed=len(sw.keys) - n_ok, cases_reused=n_reused,
                    cases_computed=n_computed)
    save_atomic(ds, sw.out / "sweep.nc")
    save_mat(ds, sw.out / "sweep.mat")
    _write_atomic(sw.out / "sweep.csv", _csv(ds))
    return ds


def _report_start(sw: _Sweep, n_reused: int, n_todo: int, scheduler, workers) -> None:
    """The opening log line: cases, how many done and to run, where."""
    where = f"dask scheduler {scheduler}" if scheduler else \
        f"{workers or default_workers()} local workers"
    print(f"sweep: {len(sw.keys)} cases, {n_reused} cases done, {n_todo} to run "
          f"({where}) -> {sw.out}", file=sys.stderr, flush=True)


def _report_end(ds: xr.Dataset, out: Path) -> None:
    """The closing log line: cases ok, failed by kind, files written."""
    status = ds.status.values.ravel()
    n_ok, n = ds.attrs["cases_ok"], ds.attrs["cases"]
    kinds, counts = np.unique(status[status != "ok"], return_counts=True)
    detail = ", ".join(f"{k} {m}" for k, m in zip(kinds, counts))
    print(f"sweep: {n_ok} ok, {n - n_ok} failed{f' ({detail})' if detail else ''};"
          f" wrote {out / 'sweep.nc'}, {out / 'sweep.mat'}, {out / 'sweep.csv'}",
          file=sys.stderr, flush=True)


def _assemble(records: dict, z0_mm, speeds, mmfs) -> xr.Dataset:
    """Records {Case: record} -> Dataset on (z0, v, mmf); a missing number is NaN."""
    import xarray as xr

    shape = (len(z0_mm), len(speeds), len(mmfs))
    data = {k: np.full(shape, np.nan) for k in FIELDS}
    text = {k: np.full(shape, "", object) for k in STRINGS}
    where = {(float(z), float(v), float(m)): (i, j, l) for i, z in enumerate(z0_mm)
             for j, v in enumerate(speeds) for l, m in enumerate(mmfs)}
    for c, rec in records.items():
        ijl = where[(c.z0_mm, c.v, c.mmf)]
        for k, val in rec["result"].items():
            if k in text:
                text[k][ijl] = val
            elif val is not None:
                data[k][ijl] = val
    dims = ("z0", "v", "mmf")
    variables = {k: (dims, a, {"units": FIELDS[k][0], "long_name": FIELDS[k][1]})
                 for k, a in data.items()}
    variables.update({k: (dims, a.astype(str)) for k, a in text.items()})
    return xr.Dataset(variables, coords={
        "z0": ("z0", np.asarray(z0_mm, float),
               {"units": "mm", "long_name": "initial height z(0), down +"}),
        "v": ("v", np.asarray(speeds, float), {"units": "m/s"}),
        "mmf": ("mmf", np.asarray(mmfs, float), {"units": "kA"})})


def _csv(ds: xr.Dataset) -> str:
    """One row per case: z0_mm, v_mps, mmf_kat, then every (z0, v, mmf) variable."""
    names = [k for k, a in ds.data_vars.items() if a.dims == ("z0", "v", "mmf")]
    df = ds[names].to_dataframe().reset_index()
    df = df.rename(columns={"z0": "z0_mm", "v": "v_mps", "mmf": "mmf_kat"})
    return df.to_csv(index=False, float_format="%.10g")
