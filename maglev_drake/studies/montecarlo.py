"""Monte Carlo of irregular lines: one coupled run per random coil line, and their statistics.

Line k (k = 0 .. n-1) has the vertical ground-coil offsets delta_j ~ N(0, sigma^2), independent
per coil (m, paper z down: a positive offset lowers the coil), drawn by
``numpy.random.default_rng(seed + k)`` (:func:`maglev_drake.studies.scenarios.random_offsets`):
line k is the line of ``simulate --coil-offsets-mm SIGMA:SEED+k``, so every line can be rerun
alone, and a study is reproducible and resumable line by line (``DIR/lines/<key>.json``). On an
endless line (``ground.endless``) the drawn pattern repeats with the configured line's period.
sigma = 0 gives the smooth line exactly (every offset 0.0).

Every line runs the rigid 3-DOF coupled vehicle (coil currents as state, the landing wheels a
contact) at the constant speed v and SCM MMF, from rest at z(0) = z0 (paper z, down; pitch 0),
for ``duration`` s, on the compiled engine by default (``engine``; which vehicles the route
serves: :data:`maglev_drake.vehicle_model.RULES`, route ``montecarlo``). Per line, from its
run's summary (:func:`maglev_drake.studies.simulate.run_summary`, :data:`METRICS`): the heave
amplitude z_amp = (max z - min z) / 2, the growth rate of the beat's envelope of z (1/s, > 0
grows; records of at least ``MIN_SPECTRAL_S`` only, else NaN), Sperling's Wz and the ISO 2631-1
a_w at the body's centre and the largest a_w of centre, front and rear, and the touchdowns
(landing-wheel contacts after the first lift-off).

Statistics per metric over the lines where it is finite: count, mean, sample standard
deviation (ddof = 1), the standard error of the mean sd / sqrt(n), min, the 5, 50 and 95 %
quantiles (numpy's linear interpolation) and max; the lines per status and the share of lines
that touched down. Nothing here is pydrake: the compiled route imports none.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from maglev_drake import __version__
from maglev_drake.config import Config, ConfigError
from maglev_drake.vehicle_model import describe

LINE_FORMAT = 1
MAX_LINES = 100_000
# per-line metric -> (units, long name): the run summary's numbers of each line
METRICS = {
    "z_amp": ("m", "heave amplitude (max z - min z) / 2"),
    "envelope_rate_z": ("1/s", "growth rate of the beat envelope of z (> 0 grows)"),
    "sperling_wz_centre": ("1", "Sperling Wz at the body centre"),
    "iso_aw_centre": ("m/s^2", "ISO 2631-1 a_w at the body centre"),
    "iso_aw_max": ("m/s^2", "largest ISO 2631-1 a_w of centre, front and rear"),
    "touchdowns": ("1", "landing-wheel touchdowns after the first lift-off"),
}
QUANTILES = (0.05, 0.5, 0.95)


@dataclass(frozen=True)
class Study:
    """What every line of one Monte Carlo shares (the line index k is the only difference)."""

    v: float
    mmf_kat: float
    z0_mm: float
    duration: float
    sigma_mm: float
    seed: int
    engine: str = "compiled"


def parse_sigma(text: str, key: str = "--coil-offsets-mm") -> tuple[float, int]:
    """``"SIGMA[:SEED]"`` -> (sigma mm, first line's seed): the form and bounds of
    ``simulate --coil-offsets-mm`` (0 <= SIGMA <= 20 mm, SEED an integer >= 0, default 0)."""
    form = "must be SIGMA[:SEED] with SIGMA >= 0 mm (at most 20) and SEED an integer >= 0"
    parts = str(text).split(":")
    try:
        sigma, seed = float(parts[0]), int(parts[1]) if len(parts) == 2 else 0
    except (ValueError, IndexError):
        raise ConfigError(key, text, form) from None
    if len(parts) > 2 or not (math.isfinite(sigma) and 0 <= sigma <= 20 and seed >= 0):
        raise ConfigError(key, text, form)
    return sigma, seed


def check_study(cfg: Config, out_dir, n: int, study: Study, workers, names=None) -> Study:
    """Every input before any work: the route (RULES), the run's values and cost
    (:func:`~maglev_drake.studies.simulate.check_run`, on the line), the count of lines, the
    workers, the output folder and the whole study's estimate (a line's
    :func:`~maglev_drake.studies.run_settings.run_cost`, memory per worker, wall time over the
    workers). Returns the study with its duration resolved."""
    from maglev_drake.inputs import check_budget, check_count, check_out_dir
    from maglev_drake.studies.run_settings import run_cost
    from maglev_drake.studies.simulate import check_on_line, check_run

    key = {k: k for k in ("n", "v", "mmf_kat", "z0_mm", "duration", "workers", "out_dir",
                          "engine")}
    key.update(names or {})
    describe(cfg, "coupled", 3, v=study.v, engine=study.engine, offsets=np.zeros(1),
             names={"engine": (key["engine"], study.engine)}).require("montecarlo")
    check_count(key["n"], n, 1, MAX_LINES)
    n_workers = _workers(key["workers"], workers)
    duration = check_run(cfg, "coupled", study.v, study.mmf_kat, study.z0_mm, study.duration,
                         3, names=key, engine=study.engine)
    check_on_line(cfg, study.v, duration, None, key["duration"], duration)
    nbytes, seconds = run_cost(cfg, "coupled", duration, 3, study.v, study.engine)
    check_budget(key["n"], n, f"a Monte Carlo of {n} lines x {duration:g} s ({study.engine} "
                 f"engine, {n_workers} workers)", n_workers * nbytes, n * seconds / n_workers)
    check_out_dir(key["out_dir"], out_dir)
    return Study(**{**asdict(study), "duration": duration})


def _workers(key: str, workers) -> int:
    from maglev_drake.inputs import check_count, default_workers

    return default_workers() if workers is None else check_count(key, workers, 1, 256)


def line_key(cfg: Config, study: Study, k: int) -> str:
    """The identity of line k's record: the configuration, the study and k."""
    text = json.dumps({"format": LINE_FORMAT, "config": cfg.digest(), **asdict(study), "k": k},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def line_offsets(cfg: Config, study: Study, k: int) -> np.ndarray:
    """Line k's coil offsets (m, one per coil of the configured line)."""
    from maglev_drake.studies.scenarios import line_coils, random_offsets

    return random_offsets(study.sigma_mm, study.seed + k, line_coils(cfg)[1])


def line_metrics(summary: dict) -> dict:
    """The :data:`METRICS` of one run summary (NaN where the record has none), its status."""
    comfort = summary.get("comfort", {})
    aw = [c["iso_aw_mps2"] for c in comfort.values() if isinstance(c, dict)]
    wheels = summary.get("wheels") or {}
    out = {"z_amp": summary.get("z_amp"),
           "envelope_rate_z": (summary.get("envelope_rate_per_s") or {}).get("z"),
           "sperling_wz_centre": comfort.get("centre", {}).get("sperling_wz"),
           "iso_aw_centre": comfort.get("centre", {}).get("iso_aw_mps2"),
           "iso_aw_max": max(aw) if aw else None,
           "touchdowns": wheels.get("touchdowns")}
    out = {k: (math.nan if v is None else float(v)) for k, v in out.items()}
    return {**out, "status": summary["status"], "message": summary.get("message", "")}


def run_line(cfg: Config, study: Study, k: int) -> dict:
    """Line k's run and metrics; never raises (an exception is status ``"error"``)."""
    from maglev_drake.studies.simulate import run_summary, run_vehicle

    t0 = time.perf_counter()
    try:
        m = describe(cfg, "coupled", 3, v=study.v, offsets=line_offsets(cfg, study, k),
                     engine=study.engine)
        out = line_metrics(run_summary(run_vehicle(m, study.mmf_kat, study.z0_mm,
                                                   study.duration)))
    except Exception as e:  # recorded, the study goes on
        tb = traceback.extract_tb(e.__traceback__)[-1]
        out = {**{k_: math.nan for k_ in METRICS}, "status": "error",
               "message": f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})"}
    return {**out, "wall_time": time.perf_counter() - t0}


def run_task(cfg: Config, study: Study, ks: tuple) -> list[tuple[dict, None]]:
    """One worker task: the lines ``ks`` one after the other, as (metrics, None) pairs (the
    sweep pool's task shape, :func:`maglev_drake.studies.sweep._run_local`)."""
    return [(run_line(cfg, study, k), None) for k in ks]


def run_montecarlo(cfg: Config, out_dir, n: int, study: Study, workers: int | None = None,
                   progress: bool = True, names: dict | None = None):
    """Run (or resume) the ``n`` lines of ``study`` into ``out_dir``; return (per-line
    Dataset, statistics dict), also written as ``montecarlo.nc`` and ``montecarlo.json``.

    Every input is checked first (:func:`check_study`). Lines already recorded in
    ``out_dir/lines`` (same key) are reused; the others run in ``workers`` local processes
    (default: all cores; 1: in this process), started from the compiled engine's preload.
    """
    study = check_study(cfg, out_dir, n, study, workers, names)
    out = Path(out_dir)
    (out / "lines").mkdir(parents=True, exist_ok=True)
    keys = [line_key(cfg, study, k) for k in range(n)]
    records = {k: r for k, r in ((k, _read_line(out, key)) for k, key in enumerate(keys)) if r}
    todo = [k for k in range(n) if k not in records]
    n_workers = _workers("workers", workers)
    if progress:
        print(f"montecarlo: {n} lines, {len(records)} done, {len(todo)} to run "
              f"({n_workers} workers, {study.engine} engine) -> {out}", file=sys.stderr,
              flush=True)
    for k, result in _run(cfg, study, todo, n_workers, progress):
        records[k] = _write_line(out, keys[k], study, k, result)
    ds = line_dataset(cfg, study, [records[k]["result"] for k in range(n)])
    ds.attrs.update(lines_reused=n - len(todo), lines_computed=len(todo))
    stats = statistics(ds)
    _save(ds, stats, out)
    return ds, stats


def _run(cfg: Config, study: Study, todo: list, n_workers: int, progress: bool):
    """Yield (k, result) as the lines of ``todo`` finish, with a progress bar on stderr."""
    from tqdm.auto import tqdm

    from maglev_drake.studies.sweep import _run_local, _tasks

    if n_workers == 1:
        runs = ((k, run_line(cfg, study, k)) for k in todo)
    else:
        runs = ((k, res) for k, (res, _) in _run_local(
            lambda slots: _tasks(todo, "coupled", True, slots), lambda ks: (cfg, study, ks),
            n_workers, None, study.engine, run_task, cfg))
    with tqdm(total=len(todo), desc="montecarlo", unit="line", file=sys.stderr,
              disable=not progress or not todo) as bar:
        for k, res in runs:
            bar.update()
            yield k, res


def _read_line(out: Path, key: str) -> dict | None:
    """A finished line's record, or None if missing, unreadable or of another study."""
    try:
        rec = json.loads((out / "lines" / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    return rec if rec.get("key") == key and rec["result"]["status"] != "error" else None


def _write_line(out: Path, key: str, study: Study, k: int, result: dict) -> dict:
    from maglev_drake.studies.sweep import _write_atomic

    rec = {"key": key, "format": LINE_FORMAT, "study": asdict(study), "k": k,
           "result": {m: (None if isinstance(v, float) and not math.isfinite(v) else v)
                      for m, v in result.items()}}
    _write_atomic(out / "lines" / f"{key}.json", json.dumps(rec, indent=1, allow_nan=False))
    return rec


def line_dataset(cfg: Config, study: Study, results: list[dict]):
    """The per-line Dataset: :data:`METRICS`, status and message over ``line`` (k), with each
    line's seed; the study's settings as attributes."""
    import xarray as xr

    n = len(results)
    data = {m: ("line", np.array([np.nan if r[m] is None else r[m] for r in results], float),
                {"units": u, "long_name": name}) for m, (u, name) in METRICS.items()}
    data.update(status=("line", np.array([r["status"] for r in results], str)),
                message=("line", np.array([r.get("message", "") for r in results], str)),
                wall_time=("line", np.array([r.get("wall_time", np.nan) for r in results],
                                            float), {"units": "s"}))
    ds = xr.Dataset(data, coords={"line": ("line", np.arange(n)),
                                  "seed": ("line", study.seed + np.arange(n))})
    ds.attrs.update(**{k: v for k, v in asdict(study).items()}, lines=n,
                    config_digest=cfg.digest(), maglev_drake_version=__version__)
    return ds


def statistics(ds) -> dict:
    """Per metric over its finite lines (module docstring); lines per status, touchdown share."""
    out = {"lines": int(ds.sizes["line"]),
           "status": {str(s): int(c) for s, c in zip(*np.unique(ds.status.values,
                                                                return_counts=True))}}
    for m in METRICS:
        x = ds[m].values[np.isfinite(ds[m].values)]
        if x.size == 0:
            out[m] = {"n": 0}
            continue
        sd = float(np.std(x, ddof=1)) if x.size > 1 else math.nan
        q = np.quantile(x, QUANTILES)
        out[m] = {"n": int(x.size), "mean": float(x.mean()), "std": sd,
                  "sem": sd / math.sqrt(x.size), "min": float(x.min()),
                  **{f"p{round(100 * p)}": float(v) for p, v in zip(QUANTILES, q)},
                  "max": float(x.max())}
    td = ds.touchdowns.values[np.isfinite(ds.touchdowns.values)]
    out["touchdown_share"] = float(np.mean(td > 0)) if td.size else math.nan
    return out


def _save(ds, stats: dict, out: Path) -> None:
    from maglev_drake.em.force_tables import save_atomic
    from maglev_drake.inputs import to_json
    from maglev_drake.studies.sweep import _write_atomic

    save_atomic(ds, out / "montecarlo.nc")
    _write_atomic(out / "montecarlo.json", to_json({"study": dict(ds.attrs), **stats},
                                                   indent=1))
