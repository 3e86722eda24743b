"""Benchmark: the 189-case sweep, table model vs scipy; --command: the coupled sweep command.

The paper's 189-case table-model sweep against a serial scipy baseline; with ``--command``,
the whole coupled sweep command against a baseline command.

    python bench/bench_sweep.py [--duration 10] [--workers N]
    python bench/bench_sweep.py --command [--baseline PATH/maglev-drake] [--rounds 3]

``--command``: ``maglev-drake sweep --model coupled --out DIR`` (189 cases x 10 s, compiled
engine, a fresh DIR each run) as a whole process, start-up and figures included, in turn with
the same command of ``--baseline`` (another checkout's ``maglev-drake``, e.g. main's; default
this one's ``--engine drake``): wall and CPU seconds (the workers included), medians and the
median of the pairwise ratios (``bench_engine_commands.paired``), the load average before and
after; written to bench/results/speed_commands.json under ``"sweep"`` (target <= 15 s).

Sweep: :func:`maglev_drake.studies.sweep.run_sweep` (Drake, all cores, force tables already cached; the
table cases run in mixed-speed batches of <= 10 vehicles in one vectorised system, :mod:`maglev_drake.studies.batch_simulate`),
z(0) = 30..50 mm x v = 13, 14, 15 m/s x MMF = 300, 310, 320 kAt, 10 s each, into the emptied
folder out/bench_sweep (its Figs. 12-14 are drawn there afterwards, outside the timing).

Baseline, what a user would write instead: the same 3-DOF model (body-origin heave z, pitch,
x free with x(0) = 0, x'(0) = v, the C.G. offset coupling them through the full mass matrix;
each SCM's force F_z,i interpolated at its own track position and height from the same force
tables with the project's interpolation kernel :class:`maglev_drake.dynamics.table_levitation.ForceTable`),
integrated case by case, serially, by ``scipy.integrate.solve_ivp(method="RK45", rtol=1e-8)``
(default atol 1e-6), sampled at ``cfg.numerics.sample_rate``, reduced with
:func:`maglev_drake.studies.spectra.summary_metrics`.

Prints both wall times, their ratio and the largest differences between the metrics; writes
bench/results/sweep.json. Targets on the 2-core machine: sweep <= 60 s, >= 5x the baseline.
"""

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from maglev_drake.config import load_config
from maglev_drake.em.force_tables import load_tables, table_for
from maglev_drake.output.plots_sweep import plot_sweep
from maglev_drake.studies.spectra import summary_metrics
from maglev_drake.studies.sweep import run_sweep
from maglev_drake.dynamics.table_levitation import ForceTable

METRICS = ("z_mean", "z_amp", "pitch_mean", "pitch_amp")


def baseline_case(cfg, table: ForceTable, v, z0, duration):
    """One run of the 3-DOF table model with solve_ivp; paper metrics (m, rad)."""
    veh = cfg.vehicle
    X = np.asarray(veh.scm_x)
    m, J, g = veh.mass, veh.inertia[1], veh.gravity
    h = -veh.cg_z  # C.G. above the body origin (z up) by h; Drake-like axes: z up, theta = -gamma

    def rhs(t, y):
        x, z, th, xd, zd, thd = y
        s, c = np.sin(th), np.cos(th)
        f = table.force(x + X * (c - 1), -z + X * s)      # paper sign (down +), one side
        F = -2.0 * f                                      # upward force of both sides
        tau = np.array([m * h * s * thd**2, F.sum() - m * g + m * h * c * thd**2,
                        -(X * c * F).sum() + m * g * h * s])
        M = np.array([[m, 0.0, m * h * c], [0.0, m, -m * h * s],
                      [m * h * c, -m * h * s, J + m * h * h]])
        return np.concatenate([[xd, zd, thd], np.linalg.solve(M, tau)])

    fs = cfg.numerics.sample_rate
    t = np.arange(int(round(duration * fs)) + 1) / fs
    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, -z0, 0.0, v, 0.0, 0.0], method="RK45",
                    rtol=1e-8, t_eval=t)
    if sol.status != 0:
        raise RuntimeError(sol.message)
    return summary_metrics(-sol.y[1], -sol.y[2])


def command(baseline: str | None, rounds: int) -> dict:
    """The whole coupled sweep command against ``baseline`` (module docstring)."""
    import tempfile

    from bench_engine_commands import CLI, paired, record_speed

    with tempfile.TemporaryDirectory() as tmp:
        sweep = ["sweep", "--model", "coupled", "--out"]
        ours = lambda i: [*sweep, f"{tmp}/a{i}"]  # noqa: E731
        extra = [] if baseline else ["--engine", "drake"]
        theirs = lambda i: [*sweep, f"{tmp}/b{i}", *extra]  # noqa: E731
        res = paired(ours, theirs, rounds, baseline or CLI)
    return record_speed("sweep", {"cli": CLI, "baseline": baseline or "--engine drake", **res})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="s per case (default config)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--command", action="store_true", help="the whole coupled sweep command")
    ap.add_argument("--baseline", default=None, help="--command: the other maglev-drake")
    ap.add_argument("--rounds", type=int, default=3, help="--command: runs of each")
    args = ap.parse_args()
    if args.command:
        print(json.dumps(command(args.baseline, args.rounds), indent=1))
        return
    cfg = load_config()
    duration = cfg.numerics.duration if args.duration is None else args.duration
    load_tables(cfg)  # both sides start from cached tables
    z0_mm = np.arange(30.0, 51.0)

    run_dir = Path(__file__).resolve().parents[1] / "out" / "bench_sweep"
    shutil.rmtree(run_dir, ignore_errors=True)  # a fresh sweep, nothing to resume
    t0 = time.perf_counter()
    ds = run_sweep(cfg, run_dir, model="table", z0_mm=z0_mm, duration=duration,
                   workers=args.workers)
    t_sweep = time.perf_counter() - t0
    plot_sweep(ds, run_dir)

    t0 = time.perf_counter()
    base = {k: np.full(ds.z_mean.shape, np.nan) for k in METRICS}
    for j, v in enumerate(ds.v.values):
        for l, mmf in enumerate(ds.mmf.values):
            table = ForceTable.from_dataset(table_for(cfg, float(v), float(mmf)))
            for i, z0 in enumerate(z0_mm):
                r = baseline_case(cfg, table, float(v), z0 * 1e-3, duration)
                for k in METRICS:
                    base[k][i, j, l] = r[k]
    t_base = time.perf_counter() - t0

    diff = {f"max_abs_diff_{k}": float(np.nanmax(np.abs(ds[k].values - base[k])))
            for k in METRICS}
    res = {"cases": int(ds.attrs["cases"]), "cases_ok": int(ds.attrs["cases_ok"]),
           "duration_s": duration, "sweep_wall_s": round(t_sweep, 2),
           "baseline_wall_s": round(t_base, 2), "baseline_over_sweep": round(t_base / t_sweep, 2),
           **diff, "units": "m and rad",
           "median_case_wall_s": float(np.nanmedian(ds.wall_time.values)),
           "target_sweep_s": 60.0, "target_ratio": 5.0}
    print(json.dumps(res, indent=2))
    out = Path(__file__).parent / "results" / "sweep.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
