"""The sweep's fast paths give the reference's numbers to the bit.

Steady coil currents: :func:`maglev_drake.em.coupled_model.steady_currents` builds its
single-SCM kernel from per-height forcing rows kept in the process
(``coupled_model._forcing``); the oracle is
:func:`maglev_drake.em.force_tables.current_kernel` on the same grid, which evaluates the
coupling of all heights at once. The arithmetic per grid point is the same (elementwise
numpy, a causal filter per row: compiled in :mod:`maglev_drake.em.relaxation_kernel`, scipy's
lfilter in the oracle), so the tolerance is zero: any difference is a change of arithmetic,
not rounding noise we accept. The same holds for a sweep case's metrics
(:func:`maglev_drake.studies.sweep.run_one` on the compiled engine), fast against the oracle.
The whole 189-case default sweep was compared against main's the same way when this was
written (bench/results/coupled_sweep_fast.json): every metric equal.
"""

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.em import coupled_model as cm
from maglev_drake.em.force_tables import current_kernel


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def _oracle(par, v, z, grid):
    return current_kernel(par, v, z, np.arange(*grid))


@pytest.mark.parametrize("v", [0.7, 13.0, 15.0])
def test_kernel_equals_current_kernel(cfg, v):
    """Per-height rows, cold and warm cache, equal the batch kernel bitwise; the kernel rises
    from zero (no current before the coupling) and is not identically zero."""
    model = cm.coupled_model(cfg, 310.0)
    grid = (-model.cut - model.par.pitch, cfg.numerics.kernel_span + 5e-4, 5e-4)
    z = np.array([0.03, 0.0405, 0.05])
    cm._forcing.cache_clear()
    cold = cm._kernel(model.par, v, z, grid)
    warm = cm._kernel(model.par, v, z[::-1], grid)[::-1]
    ref = _oracle(model.par, v, z, grid)
    assert np.array_equal(cold, ref) and np.array_equal(warm, ref)
    assert abs(ref[:, 0]).max() < 1e-6 * abs(ref).max() and abs(ref).max() > 0


@pytest.mark.parametrize("offsets", [False, True])
def test_steady_currents_equal_reference(cfg, monkeypatch, offsets):
    """Whole steady currents (pitched, with and without coil offsets: many heights) equal
    those of the reference kernel bitwise."""
    full = int(cfg.ground.track_length / cfg.ground.pitch) + 1
    off = np.random.default_rng(3).normal(0, 2e-3, full) if offsets else None
    model = cm.coupled_model(cfg, 310.0, coil_offsets=off, n_coils=60)
    fast = cm.steady_currents(model, cfg, 14.0, 0.04, 2e-3)
    monkeypatch.setattr(cm, "_kernel", _oracle)
    ref = cm.steady_currents(model, cfg, 14.0, 0.04, 2e-3)
    assert np.array_equal(fast, ref) and np.abs(ref).max() > 0


def test_sweep_cases_equal_reference(cfg, monkeypatch):
    """Two sweep cases at one height (the second on the kept forcing rows) give the metrics of
    the reference kernel exactly; both ran to the end."""
    from maglev_drake.studies.sweep import Case, run_one

    cases = [Case(40.0, 14.0, 310.0), Case(40.0, 13.0, 300.0)]

    def metrics():
        out = [run_one(None, cfg, "coupled", c, 1.0, False, "compiled")[0] for c in cases]
        return [{k: v for k, v in o.items() if k != "wall_time"} for o in out]

    cm._forcing.cache_clear()
    fast = metrics()
    monkeypatch.setattr(cm, "_kernel", _oracle)
    assert fast == metrics() and all(o["status"] == "ok" for o in fast)
