"""Drawing Drake diagrams: Graphviz DOT always, SVG and PNG where the ``dot`` binary exists."""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path


def write_graphviz(diagram, stem) -> list[Path]:
    """Write ``stem.dot`` (Diagram.GetGraphvizString) and, with Graphviz, ``stem.svg``/``.png``."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    dot = stem.with_suffix(".dot")
    dot.write_text(diagram.GetGraphvizString(max_depth=2))
    paths = [dot]
    if shutil.which("dot"):
        for fmt in ("svg", "png"):
            out = stem.with_suffix(f".{fmt}")
            subprocess.run(["dot", f"-T{fmt}", str(dot), "-o", str(out)], check=True)
            paths.append(out)
    return paths


def write_model_diagrams(cfg, out_dir, v: float = 14.0, mmf_kat: float = 310.0,
                         dof: int = 3) -> list[Path]:
    """Draw the mean-force, table-force and coupled diagrams of ``cfg`` into ``out_dir``."""
    from maglev_drake.dynamics.builders import build_coupled_diagram, build_mean_force_diagram, build_table_diagram
    from maglev_drake.dynamics.mean_levitation import curves_for

    out_dir = Path(out_dir)
    built = {
        "mean_force": build_mean_force_diagram(cfg, curves_for(cfg, v, mmf_kat), dof)[0],
        "table_force": build_table_diagram(cfg, v, mmf_kat, dof)[0],
        "coupled": build_coupled_diagram(cfg, v, mmf_kat, dof)[0],
    }
    return [p for name, d in built.items() for p in write_graphviz(d, out_dir / f"{name}_{dof}dof")]


def diagram_script(name: str, build, doc: str, argv=None) -> None:
    """Command line of the diagrams/ scripts: ``build(cfg, v, mmf_kat, dof) -> diagram``."""
    from maglev_drake.config import load_config

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", default="diagrams/out", help="output folder")
    ap.add_argument("--dof", type=int, choices=(3, 6), default=3)
    ap.add_argument("--v", type=float, default=14.0, help="speed, m/s")
    ap.add_argument("--mmf", type=float, default=310.0, help="SCM MMF, kAt")
    ap.add_argument("--config", default=None, help="TOML over the reference vehicle")
    args = ap.parse_args(argv)
    diagram = build(load_config(args.config), args.v, args.mmf, args.dof)
    for path in write_graphviz(diagram, f"{args.out}/{name}_{args.dof}dof"):
        print(path)
