"""Command-line interface: ``maglev-drake <command> [options]``.

Exit status: 0 success, 1 a run stopped early (vehicle out of range, solver failure), 2 bad
input (the message names the field and what is allowed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .config import ConfigError, load_config


class RunStopped(Exception):
    """A run ended early for a physical reason; the data up to then was kept."""


def _forces(args) -> int:
    from .equilibrium import equilibrium_table
    from .force_tables import line_forces, load_tables, save_atomic
    from .plots_forces import plot_equilibrium, plot_line_forces, plot_table_periods

    cfg = load_config(args.config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tables = load_tables(cfg, progress=True)
    save_atomic(tables, out / "force_tables.nc")
    v, m = float(tables.v.values[0]), float(tables.mmf.values[0])
    line = line_forces(cfg, v, m, [0.02, 0.04, 0.06, 0.08], x_step=0.004, x_max=8.0)
    plot_line_forces(line, out / "fig05_line_forces.png")
    plot_table_periods(tables, v, m, path=out / "fig05b_steady_forces.png")
    plot_equilibrium(tables, cfg.vehicle.mass, cfg.vehicle.gravity,
                     path=out / "fig07_equilibrium.png")
    eq = equilibrium_table(tables, cfg.vehicle.mass, cfg.vehicle.gravity)
    (out / "equilibrium.json").write_text(json.dumps(eq, indent=2))
    print(f"wrote {out}/force_tables.nc, fig05_line_forces.png, fig05b_steady_forces.png, "
          "fig07_equilibrium.png, equilibrium.json")
    return 0


def _equilibrium(args) -> int:
    from .equilibrium import equilibrium_table
    from .force_tables import load_tables

    cfg = load_config(args.config)
    tables = load_tables(cfg, progress=True)  # tqdm writes to stderr
    eq = equilibrium_table(tables, cfg.vehicle.mass, cfg.vehicle.gravity)
    mean = tables.fz_mean
    eq["coil"] = {"L_H": tables.attrs["L"], "R_ohm": tables.attrs["R"],
                  "tau_s": tables.attrs["tau"], "lateral_gap_m": cfg.ground.lateral_gap}
    eq["null_flux_max_abs_fz_N"] = float(abs(tables.fz.sel(z=0.0)).max())
    eq["front_vs_rear_mean_N"] = [
        {"v_mps": float(v), "mmf_kat": float(m), "z_mm": 40.0,
         "scm_mean_N": [round(float(f), 2) for f in
                        -mean.sel(v=v, mmf=m).sel(z=0.04, method="nearest").values]}
        for v in tables.v.values for m in tables.mmf.values]
    if args.json:
        print(json.dumps(eq))
        return 0
    print(f"theory equilibrium z0 (mm), weight m g = {eq['weight_N']:.0f} N")
    print("  v (m/s) " + "".join(f"{m:>10.0f} kAt" for m in tables.mmf.values))
    for v in tables.v.values:
        row = [r for r in eq["z0_mm"] if r["v_mps"] == v]
        print(f"  {v:7.1f} " + "".join(
            f"{'none' if r['z0_mm'] is None else format(r['z0_mm'], '.2f'):>14}" for r in row))
    return 0


COMMANDS = {
    "forces": (_forces, "compute (or load) the force tables; Fig. 5 and Fig. 7 plots"),
    "equilibrium": (_equilibrium, "theory equilibrium height z0 over v x MMF"),
}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="maglev-drake", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (_, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("--config", help="TOML file layered over the reference vehicle")
        if name == "forces":
            p.add_argument("--out", default="out/forces", help="output folder")
        if name == "equilibrium":
            p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command][0](args)
    except ConfigError as e:
        print(f"maglev-drake: error: {e}", file=sys.stderr)
        return 2
    except RunStopped as e:
        print(f"maglev-drake: run stopped: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
