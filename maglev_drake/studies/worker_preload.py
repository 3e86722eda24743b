"""What the sweep's local worker processes start with.

Imported by their forkserver (:func:`maglev_drake.studies.sweep._run_local`), so every forked
worker has Drake and the simulator imported and the table model's compiled kernel loaded:
otherwise each worker imports Drake (~2-3 s) and numba loads (~0.3 s) or compiles (~3 s) the
kernel at its first batch. The imported objects are then frozen out of the garbage
collector's reach: the workers' collections skip them (and leave their pages shared with the
server), and the server's exit does not walk them.
"""

import gc

from maglev_drake.dynamics.table_kernel import warm_up
from maglev_drake.studies import batch_simulate  # noqa: F401

warm_up()
gc.freeze()
