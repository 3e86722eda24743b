"""The bifurcation study over speeds (``maglev-drake bifurcation``): one
:func:`maglev_drake.studies.bifurcation.speed_run` per speed, resumable and parallel.

Like :mod:`maglev_drake.studies.sweep`: each finished speed is written on its own, atomically,
to ``DIR/cases/<key>.json``; the key hashes everything its result depends on (config digest,
package version, speed, MMF, duration, start, tolerance and the amplitude definitions), so a
killed study loses no finished speed and the same command again runs only the missing ones.
A speed whose worker raised is recorded with status ``"error"`` and run again next time.
Locally the speeds run in a ``ProcessPoolExecutor`` (forkserver) of ``workers`` processes, one
speed per task. Results: ``DIR/bifurcation.json`` (the per-speed entries and full results),
``DIR/bifurcation.nc`` (:func:`maglev_drake.studies.bifurcation.to_dataset`).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from maglev_drake import __version__
from maglev_drake.config import Config, ConfigError, check_mmf, check_speed
from maglev_drake.inputs import check_budget, check_duration, default_workers, to_json
from maglev_drake.studies import bifurcation as bf

CASE_FORMAT = 1
# measured wall time per simulated second of one speed at a 200 Hz record (1000 s: 5-15 s on
# the shared 2-core machine); the memory estimate is the compiled engine's own (run_cost)
RUN_RATE_S = 0.015
MAX_WORKERS = 64


def check_study(cfg: Config, speeds, mmf_kat, duration, workers, names: dict) -> float:
    """Every input checked before any work (``names``: the caller's option per parameter);
    return the duration. The duration must cover :data:`bf.SPAN_S` plus one window."""
    for v in speeds:
        check_speed(names["v"], float(v), bf.run_config(cfg))
    check_mmf(names["mmf"], mmf_kat)
    duration = check_duration(names["duration"], duration)
    if duration < bf.SPAN_S + bf.WINDOW_S:
        raise ConfigError(names["duration"], duration, f"must be >= {bf.SPAN_S + bf.WINDOW_S:g}"
                          " s (the convergence span plus one window)")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= MAX_WORKERS):
        raise ConfigError(names["workers"], workers, f"must be an integer in 1..{MAX_WORKERS}")
    from maglev_drake.studies.run_settings import run_cost

    n = min(workers or default_workers(), len(speeds))
    nbytes = run_cost(bf.run_config(cfg), "coupled", duration, 3, float(max(speeds)),
                      "compiled")[0]
    check_budget(names["duration"], duration, f"{len(speeds)} run(s) of {duration:g} s on {n} "
                 "worker(s)", n * nbytes, len(speeds) * duration * RUN_RATE_S / n)
    return duration


def case_key(cfg: Config, v: float, mmf_kat: float, duration: float, start: dict) -> str:
    """File-name key of one speed: readable prefix + hash of what its result depends on."""
    fields = {"format": CASE_FORMAT, "version": __version__, "config": cfg.digest(),
              "v": float(v), "mmf": float(mmf_kat), "duration": float(duration),
              "start": start, "definitions": bf.definitions()}
    h = hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:16]
    return f"v{v:g}_mmf{mmf_kat:g}_{h}"


def _task(cfg, v, mmf_kat, duration, start) -> dict:
    """One speed in a worker; never raises (an exception becomes status ``"error"``)."""
    t0 = time.perf_counter()
    try:
        return bf.speed_run(cfg, v, mmf_kat, duration, start)
    except Exception as e:  # recorded, rerun next time
        tb = traceback.extract_tb(e.__traceback__)[-1]
        return {"v_mps": float(v), "mmf_kat": float(mmf_kat), "start": start,
                "outcome": "undecided", "converged": False, "status": "error",
                "message": f"{type(e).__name__}: {e} ({Path(tb.filename).name}:{tb.lineno})",
                "wall_time_s": time.perf_counter() - t0}


def _read(path: Path):
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return rec if rec.get("status") != "error" else None


def _write(path: Path, obj) -> None:
    tmp = path.with_suffix(".part")
    tmp.write_text(to_json(obj, indent=1))
    os.replace(tmp, path)


def _speeds(todo: dict, cfg, mmf_kat, duration, start, workers):
    """Yield (key, result) as the worker processes finish the speeds of ``todo`` (one
    process and no pool when one worker is asked for or one speed is left)."""
    import multiprocessing

    n = min(workers or default_workers(), len(todo))
    if n == 1:
        for k, v in todo.items():
            yield k, _task(cfg, v, mmf_kat, duration, start)
        return
    ctx = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(n, mp_context=ctx) as pool:
        running = {pool.submit(_task, cfg, v, mmf_kat, duration, start): k
                   for k, v in todo.items()}
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                yield running.pop(fut), fut.result()


def run_study(cfg: Config, out_dir, speeds, mmf_kat: float, duration: float, start: dict,
              workers: int | None = None, progress: bool = True) -> list[dict]:
    """Run (or resume) every speed into ``out_dir``; write ``bifurcation.json`` and
    ``bifurcation.nc``; return the full results in speed order (inputs checked by the caller,
    :func:`check_study`)."""
    from tqdm.auto import tqdm

    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    keys = {case_key(cfg, v, mmf_kat, duration, start): float(v) for v in speeds}
    records = {k: r for k in keys if (r := _read(out / "cases" / f"{k}.json")) is not None}
    todo = {k: v for k, v in keys.items() if k not in records}
    if progress:
        print(f"bifurcation: {len(records)} speeds done, {len(todo)} to run", file=sys.stderr,
              flush=True)
    with tqdm(total=len(todo), desc="bifurcation", unit="speed", file=sys.stderr,
              disable=not progress) as bar:
        for k, res in (_speeds(todo, cfg, mmf_kat, duration, start, workers) if todo else ()):
            records[k] = res
            _write(out / "cases" / f"{k}.json", res)
            bar.update()
    results = sorted(records.values(), key=lambda r: r["v_mps"])
    write_results(out, results, {"mmf_kat": float(mmf_kat), "duration_s": float(duration),
                                 "start": json.dumps(start), "engine": "compiled",
                                 **bf.definitions()})
    return results


def write_results(out: Path, results: list, attrs: dict) -> None:
    """``out/bifurcation.json`` (entries, full results, attributes) and ``bifurcation.nc``."""
    from maglev_drake.em.force_tables import save_atomic

    _write(out / "bifurcation.json", {"attrs": attrs, "entries": [bf.entry(r) for r in results],
                                      "results": results})
    save_atomic(bf.to_dataset(results, attrs), out / "bifurcation.nc")
