"""Build the mean-force model (car body + the SCMs' Fourier-mean springs, linearisable) and draw it.

    python diagrams/mean_force.py [--out diagrams/out] [--dof 3|6] [--v 14] [--mmf 310] [--config FILE]

Writes mean_force_<dof>dof.dot, and .svg/.png where Graphviz's `dot` is installed.
"""

from maglev_drake.dynamics.builders import build_mean_force_diagram
from maglev_drake.output.graphviz import diagram_script
from maglev_drake.dynamics.mean_levitation import curves_for

if __name__ == "__main__":
    diagram_script("mean_force", lambda cfg, v, mmf, dof: build_mean_force_diagram(
        cfg, curves_for(cfg, v, mmf), dof)[0], __doc__)
