"""Benchmark of the per-case summary :func:`maglev_drake.studies.simulate.run_summary`: the
spectral analysis and ride comfort before and after issue 9's rewrite, same process, same records.

Before: ``studies/spectra.py`` and ``studies/comfort.py`` as of commit :data:`BEFORE` (read with
``git show``), swapped into ``simulate.run_summary`` (whose own code is unchanged apart from
slicing the first 5 s with numpy instead of ``Dataset.sel``); after: the working tree. Records:
10 s at 2000 Hz (20 001 samples) at 14 m/s, 310 kAt, z(0) = 40 mm, table and coupled model. The
two implementations are timed interleaved (one call of each per repetition); the medians and
their ratio are reported, with the load average (the machine is shared: the ratio is the number
that travels).

It also runs all 189 table cases of the default sweep grid (z(0) = 30..50 mm x the
config's speeds x MMFs, :func:`maglev_drake.studies.batch_simulate.simulate_batch`, one batch per
speed and MMF), summarises every record with both implementations and reports the largest
relative difference of every field the sweep records (:func:`maglev_drake.studies.sweep._flat`)
and of every number in the summary, and does the same for ``--coupled-cases`` coupled runs
(``--quick``: timing only).

    .venv/bin/python bench/bench_summary.py [--reps 30] [--quick] [--coupled-cases 3]

Writes ``bench/results/summary.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import maglev_drake.studies.batch_simulate as batch_mod
import maglev_drake.studies.simulate as sim_mod
from maglev_drake.config import load_config
from maglev_drake.studies.sweep import _flat

BEFORE = "40314b3"  # the last commit with the previous spectra.py and comfort.py
ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "summary.json"
V, MMF, Z0 = 14.0, 310.0, 40.0


def _old_module(name):
    """``studies/<name>.py`` of commit BEFORE, imported under a private name."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE}:maglev_drake/studies/{name}.py"],
                         check=True, capture_output=True, text=True).stdout
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location(f"_old_{name}", f.name)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    os.unlink(f.name)
    return mod


OLD_SPECTRA, OLD_COMFORT = _old_module("spectra"), _old_module("comfort")


@contextlib.contextmanager
def _before():
    """simulate.run_summary on the previous spectra and comfort modules."""
    saved = sim_mod.spectra, sim_mod.comfort_indices
    sim_mod.spectra, sim_mod.comfort_indices = OLD_SPECTRA, OLD_COMFORT.comfort_indices
    try:
        yield
    finally:
        sim_mod.spectra, sim_mod.comfort_indices = saved


def old_summary(result):
    with _before():
        return sim_mod.run_summary(result)


def _numbers(d, path=""):
    """Every number in a summary, by its path."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _numbers(v, f"{path}/{k}")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        yield path, float(d)


def _rel(a, b):
    if a is None or b is None:
        return 0.0 if a is b else math.inf
    if a == b:
        return 0.0
    return abs(a - b) / max(abs(a), abs(b))


class Diff:
    """Largest relative difference old vs new, per sweep field and over every summary number."""

    SKIP = ("wall_time",)  # the run's wall time is not a result

    def __init__(self):
        self.fields, self.absolute, self.cases = {}, {}, 0
        self.worst, self.worst_not_rate = (0.0, ""), (0.0, "")

    def add(self, old, new):
        self.cases += 1
        fo, fn = _flat(old), _flat(new)
        for k in fo:
            if k not in self.SKIP and isinstance(fo[k], (int, float, type(None))):
                self.fields[k] = max(self.fields.get(k, 0.0), _rel(fo[k], fn[k]))
                if fo[k] is not None and fn[k] is not None:
                    self.absolute[k] = max(self.absolute.get(k, 0.0), abs(fo[k] - fn[k]))
        no, nn = dict(_numbers(old)), dict(_numbers(new))
        if no.keys() != nn.keys():
            raise AssertionError(f"summary keys differ: {set(no) ^ set(nn)}")
        for k in no:
            if not k.startswith("/" + self.SKIP[0]):
                r = _rel(no[k], nn[k])
                self.worst = max(self.worst, (r, k))
                if not k.startswith("/envelope_rate"):
                    self.worst_not_rate = max(self.worst_not_rate, (r, k))

    def json(self):
        return {"cases": self.cases, "max_rel_diff_by_sweep_field": self.fields,
                "max_abs_diff_by_sweep_field": self.absolute,
                "max_rel_diff_any_number": self.worst[0], "worst_number": self.worst[1],
                "max_rel_diff_but_envelope_rates": self.worst_not_rate[0],
                "worst_number_but_envelope_rates": self.worst_not_rate[1]}


def time_pair(result, reps):
    """Median wall time (s) of run_summary before and after, interleaved; checks equality."""
    old, new = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        old_summary(result)
        t1 = time.perf_counter()
        sim_mod.run_summary(result)
        t2 = time.perf_counter()
        old.append(t1 - t0)
        new.append(t2 - t1)
    return statistics.median(old), statistics.median(new)


def sweep_diff(cfg):
    """Old vs new summaries of the 189 table-model records of the default sweep grid."""
    diff = Diff()
    orig = batch_mod.run_summary

    def both(result):
        new = orig(result)
        diff.add(old_summary(result), new)
        return new

    batch_mod.run_summary = both
    try:
        for v in cfg.numerics.speeds:
            for mmf in cfg.numerics.mmfs_kat:
                z0 = np.arange(30.0, 51.0)
                batch_mod.simulate_batch(cfg, v, [mmf] * z0.size, z0)
                print(f"  v = {v:g} m/s, {mmf:g} kAt: {diff.cases} cases", flush=True)
    finally:
        batch_mod.run_summary = orig
    return diff.json()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--quick", action="store_true",
                    help="timing only, without the 189 table cases and the coupled runs")
    ap.add_argument("--coupled-cases", type=int, default=3,
                    help="old vs new over this many coupled runs (speeds x MMFs at 40 mm)")
    a = ap.parse_args()
    cfg = load_config(None)
    out = {"before_commit": BEFORE, "reps": a.reps, "records": {}}
    for model in ("table", "coupled"):
        res = sim_mod.simulate(cfg, model, V, MMF, Z0)
        d = Diff()
        d.add(old_summary(res), sim_mod.run_summary(res))
        load0 = os.getloadavg()[0]
        t_old, t_new = time_pair(res, a.reps)
        out["records"][model] = {"samples": int(res.dataset.sizes["time"]),
                                 "before_ms": 1e3 * t_old, "after_ms": 1e3 * t_new,
                                 "ratio": t_old / t_new, "load_1min": [load0, os.getloadavg()[0]],
                                 **d.json()}
        print(f"{model:>8}: run_summary before {1e3 * t_old:6.1f} ms, after {1e3 * t_new:5.1f} ms"
              f" ({t_old / t_new:.1f}x), max rel diff {d.worst[0]:.1e} ({d.worst[1]}); "
              f"load {load0:.2f}", flush=True)
    if not a.quick:
        t0 = time.perf_counter()
        out["sweep_table"] = sweep_diff(cfg)
        print(f"189 table cases in {time.perf_counter() - t0:.0f} s:",
              json.dumps(out["sweep_table"], indent=1))
    if a.coupled_cases and not a.quick:
        d = Diff()
        cases = [(v, m) for v in cfg.numerics.speeds for m in cfg.numerics.mmfs_kat]
        for v, m in cases[: a.coupled_cases]:
            res = sim_mod.simulate(cfg, "coupled", v, m, Z0)
            d.add(old_summary(res), sim_mod.run_summary(res))
        out["coupled_runs"] = d.json()
        print("coupled runs:", json.dumps(out["coupled_runs"], indent=1))
    out["target_ms"] = 15.0
    OUT.write_text(json.dumps(out, indent=2, allow_nan=False) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
