"""Build the coupled model with skyhook dampers (their force summed with the coils') and draw it.

    python diagrams/coupled_skyhook.py [--out diagrams/out] [--dof 3|6] [--v 14] [--mmf 310] [--config FILE]

Writes coupled_skyhook_<dof>dof.dot, and .svg/.png where Graphviz's `dot` is installed. The
damping (450 N s/m per SCM position and side, the cure of the README) only sets a parameter;
the wiring is the same for any c > 0.
"""

from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.output.graphviz import diagram_script

if __name__ == "__main__":
    diagram_script("coupled_skyhook", lambda cfg, v, mmf, dof: build_coupled_diagram(
        cfg, v, mmf, dof, damping=450.0)[0], __doc__)
