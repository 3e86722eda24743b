"""Build the paper's decoupled force-table model (car body + per-SCM force tables) and draw its wiring.

    python diagrams/table_force.py [--out diagrams/out] [--dof 3|6] [--v 14] [--mmf 310] [--config FILE]

Writes table_force_<dof>dof.dot, and .svg/.png where Graphviz's `dot` is installed.
"""

import argparse

from maglev_drake.builders import build_table_diagram
from maglev_drake.config import load_config
from maglev_drake.graphviz import write_graphviz


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="diagrams/out", help="output folder")
    ap.add_argument("--dof", type=int, choices=(3, 6), default=3)
    ap.add_argument("--v", type=float, default=14.0, help="speed, m/s")
    ap.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt")
    ap.add_argument("--config", default=None, help="TOML over the reference vehicle")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    diagram, _ = build_table_diagram(cfg, args.v, args.mmf, args.dof)
    for path in write_graphviz(diagram, f"{args.out}/table_force_{args.dof}dof"):
        print(path)


if __name__ == "__main__":
    main()
