"""Vehicle dynamics in Drake: the car body, the levitation models and their diagrams.

The one place where the paper's axes (z down) meet Drake's (z up) is ``frames``; ``vehicle``
builds the MultibodyPlant (3-DOF joints or a 6-DOF body on guide-wheel bushings); the levitation
models in numpy are ``table_levitation`` (the paper's decoupled F_z,i(x, z) tables) and
``mean_levitation`` (their Fourier means as nonlinear springs), with ``table_kernel`` the
compiled float path of the table forces and 3-DOF dynamics, ``planar_body`` the body's
equations outside the plant (once, numba) and ``coupled_floor`` the coupled model integrated in
compiled code (both Drake-free); ``systems/`` holds the Drake
LeafSystems that wrap them (one vehicle, or a batch of table-model vehicles), the coil-current systems of the coupled model (one vehicle, or a
batch), the skyhook dampers and the SCM-quench current source; ``builders`` wires each into a
Diagram (``two_side_builder`` the two-wall one, ``suspended_builder`` the suspended vehicle's,
whose plant is ``suspended_plant``'s). Inside the layer data flows one way too: the physics
modules (frames, vehicle, plants, levitation models) import no system and no builder, and
``systems/`` no builder (tests/test_layout.py).

May import: :mod:`maglev_drake.config`, :mod:`maglev_drake.inputs`, :mod:`maglev_drake.em` and
``maglev_drake.dynamics``.
"""
