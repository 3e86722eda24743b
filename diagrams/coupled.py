"""Draw the coupled diagram (car body + coil-current system) as Graphviz DOT, and SVG if `dot`
exists.

    python diagrams/coupled.py --out diagrams/out [--dof 3|6] [--v 14] [--mmf 310]
        [--config my.toml]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

from maglev_drake.builders import build_coupled_diagram
from maglev_drake.config import load_config


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--dof", type=int, choices=(3, 6), default=3)
    ap.add_argument("--v", type=float, default=14.0, help="speed, m/s")
    ap.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt")
    ap.add_argument("--config", type=Path, default=None, help="TOML over the reference vehicle")
    args = ap.parse_args(argv)
    diagram, _ = build_coupled_diagram(load_config(args.config), args.v, args.mmf, args.dof)
    args.out.mkdir(parents=True, exist_ok=True)
    dot_path = args.out / f"coupled_{args.dof}dof.dot"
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
