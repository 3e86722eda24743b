"""What the local workers of a compiled-engine study start with (sweep, Monte Carlo), rigid vehicle.

Imported by their forkserver (:func:`maglev_drake.studies.sweep._run_local`), so every forked
worker has the compiled engine's modules imported and its numba functions loaded, and no
Drake: otherwise each worker loads them (~1-2 s on the shared 2-core machine) at its first
case, and the Drake preload of :mod:`~maglev_drake.studies.worker_preload` costs ~3 s of a
core for nothing. The warm-up (:func:`warm_up`) is a 0.05 s run of the reference vehicle at
14 m/s with its record and judge (numba's argument types do not depend on the vehicle's
values); a study of the suspended vehicle preloads
:mod:`~maglev_drake.studies.engine_preload_suspended` instead, which also runs the suspended
vehicle (its plant's functions and its record, which imports the Drake route's recorder and so
pydrake). The imported objects are then frozen out of the garbage collector's reach (as
``worker_preload``).
"""

import gc

from maglev_drake.config import load_config
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import describe


def warm_up(suspended: bool = False) -> None:
    """A 0.05 s compiled run of the reference vehicle (``suspended``: with the reference
    ``[suspension]`` on), recorded and judged; then ``gc.freeze()``."""
    cfg = load_config()
    if suspended:
        cfg = cfg.replace(suspension={"enabled": True})
    run_vehicle(describe(cfg, "coupled", 3, v=14.0, engine="compiled"), 310.0, 40.0, 0.05)
    gc.freeze()


warm_up()
