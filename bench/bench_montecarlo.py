"""The Monte Carlo of irregular lines and a design map's time-domain check as whole commands:
the compiled engine against the floor and against the Drake engine, paired.

``maglev-drake montecarlo --n N --coil-offsets-mm 1 --v 14 --mmf 310 --duration 10 --out DIR``
(fresh processes, 2 workers on the 2-core machine), each in turn with its pair (A B A B ..., the
machine's speed drifts; :func:`bench_engine_commands.paired`: wall and CPU seconds, medians,
the median of the pairwise ratios):

* ``compiled_vs_floor``: ``--n N`` (``--n``, default 100) on the compiled engine against
  ``maglev-drake --version`` (the interpreter and import floor);
* ``compiled_small``: ``--n N_SMALL`` (``--n-small``, default 10): with the N run, the
  marginal wall time per line (wall(N) - wall(N_SMALL)) / (N - N_SMALL) and the extrapolated
  whole command for 1000 lines, wall(N_SMALL) + (1000 - N_SMALL) x that rate (``--n 1000``
  measures it instead);
* ``compiled_vs_drake``: ``--n N_DRAKE`` lines (``--n-drake``, default 4) on each engine: the
  per-line cost of the Drake diagram (every coil of the line as state) against the engine's.

* ``design_verify_vs_floor`` and ``design_verify_vs_drake``: ``design --vary
  ground.time_constant=0.0256:0.0256:1 --v 14 --verify --verify-duration 20 --workers 1`` (one
  map point, its trim and modes, then the best point's free vibration: the periodic orbit by
  shooting and 20 s from it) on ``--engine compiled`` against the floor and against ``--engine
  drake``.

Each Monte Carlo line's start-up currents (the steady state at its start pose over its own coil offsets)
come from the height-interpolated kernel (:mod:`maglev_drake.em.offset_kernel`). The 1-minute
load average before and after each pair is recorded: on the shared machine the wall times scale
with it. Updates ``bench/results/montecarlo.json`` (the pairs run; the others kept).

    .venv/bin/python bench/bench_montecarlo.py [--rounds 2] [--n 100] [--n-small 10]
        [--n-drake 4] [--only montecarlo,design]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine_commands import CLI, ROOT, paired  # noqa: E402

MC = ["montecarlo", "--coil-offsets-mm", "1", "--v", "14", "--mmf", "310", "--duration", "10"]
DESIGN = ["design", "--vary", "ground.time_constant=0.0256:0.0256:1", "--v", "14", "--verify",
          "--verify-duration", "20", "--workers", "1"]


def command(n: int, engine: str, out: str) -> list[str]:
    """The Monte Carlo command line of ``n`` lines on ``engine`` into ``out``."""
    return [*MC, "--n", str(n), "--engine", engine, "--out", out]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--n-small", type=int, default=10)
    ap.add_argument("--n-drake", type=int, default=4)
    ap.add_argument("--only", default="montecarlo,design")
    args = ap.parse_args(argv)
    import subprocess

    subprocess.run([CLI, "simulate", "--model", "coupled", "--engine", "compiled",
                    "--duration", "0.1"], capture_output=True)      # warm: numba's cache
    res = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "n": args.n}
    only = set(args.only.split(","))
    if "montecarlo" in only:
        res.update(montecarlo(args))
    if "design" in only:
        res.update(design(args.rounds))
    print(json.dumps(res, indent=1))
    out = ROOT / "bench" / "results" / "montecarlo.json"
    kept = json.loads(out.read_text()) if out.exists() else {}   # the pairs not run this time
    out.write_text(json.dumps({**kept, **res}, indent=1) + "\n")
    return 0


def design(rounds: int) -> dict:
    """The design map's check on each engine, and against the floor (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        def run(engine):
            return lambda i: [*DESIGN, "--engine", engine, "--out", f"{tmp}/{engine}{i}"]
        return {"design_verify_vs_floor": paired(run("compiled"), lambda i: ["--version"],
                                                 rounds),
                "design_verify_vs_drake": paired(run("compiled"), run("drake"), rounds)}


def montecarlo(args) -> dict:
    """The Monte Carlo pairs and the per-line rate (module docstring)."""
    res = {}
    with tempfile.TemporaryDirectory() as tmp:   # a fresh folder a run: nothing resumed
        res["compiled_vs_floor"] = paired(
            lambda i: command(args.n, "compiled", f"{tmp}/c{i}"), lambda i: ["--version"],
            args.rounds)
        res["compiled_small"] = paired(
            lambda i: command(args.n_small, "compiled", f"{tmp}/s{i}"),
            lambda i: ["--version"], args.rounds)
        res["compiled_vs_drake"] = paired(
            lambda i: command(args.n_drake, "compiled", f"{tmp}/dc{i}"),
            lambda i: command(args.n_drake, "drake", f"{tmp}/dd{i}"), 1)
    big, small = res["compiled_vs_floor"]["wall_s"]["a"], res["compiled_small"]["wall_s"]["a"]
    rate = (big - small) / (args.n - args.n_small)
    res["per_line_wall_s"] = rate
    res["extrapolated_1000_lines_wall_s"] = small + (1000 - args.n_small) * rate
    return res


if __name__ == "__main__":
    raise SystemExit(main())
