"""Build the coupled model (car body + ground-coil currents as continuous state) and draw it.

    python diagrams/coupled.py [--out diagrams/out] [--dof 3|6] [--v 14] [--mmf 310] [--config FILE]

Writes coupled_<dof>dof.dot, and .svg/.png where Graphviz's `dot` is installed.
"""

from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.output.graphviz import diagram_script

if __name__ == "__main__":
    diagram_script("coupled", lambda cfg, v, mmf, dof: build_coupled_diagram(
        cfg, v, mmf, dof)[0], __doc__)
