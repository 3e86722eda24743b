"""Draw the mean-force diagram (car body + SCM springs) as Graphviz DOT, and SVG if `dot` exists.

    python diagrams/mean_force.py --out diagrams/out [--dof 3|6] [--config my.toml]

The drawing shows structure only: the springs are linear ones that carry the weight at 40 mm
(the curve values do not change the diagram).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

import numpy as np

from maglev_drake.builders import build_mean_force_diagram
from maglev_drake.config import load_config
from maglev_drake.mean_force import MeanForceCurves


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--dof", type=int, choices=(3, 6), default=3)
    ap.add_argument("--config", type=Path, default=None, help="TOML over the reference vehicle")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    veh = cfg.vehicle
    z = 1e-3 * np.asarray(cfg.numerics.z_grid_mm)
    k = veh.mass * veh.gravity / (2 * len(veh.scm_x) * 0.040)
    curves = MeanForceCurves(z, -k * np.ones((len(veh.scm_x), 1)) * z)
    diagram, _ = build_mean_force_diagram(cfg, curves, args.dof)
    args.out.mkdir(parents=True, exist_ok=True)
    dot_path = args.out / f"mean_force_{args.dof}dof.dot"
    dot_path.write_text(diagram.GetGraphvizString())
    print(dot_path)
    if shutil.which("dot"):
        svg = dot_path.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(svg)], check=True)
        print(svg)
    else:
        print("graphviz `dot` not found: SVG skipped")


if __name__ == "__main__":
    main()
