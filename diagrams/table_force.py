"""Build the paper's decoupled force-table model (car body + per-SCM tables) and draw it.

    python diagrams/table_force.py [--out diagrams/out] [--dof 3|6] [--v 14] [--mmf 310] [--config FILE]

Writes table_force_<dof>dof.dot, and .svg/.png where Graphviz's `dot` is installed.
"""

from maglev_drake.dynamics.builders import build_table_diagram
from maglev_drake.output.graphviz import diagram_script

if __name__ == "__main__":
    diagram_script("table_force", lambda cfg, v, mmf, dof: build_table_diagram(
        cfg, v, mmf, dof)[0], __doc__)
