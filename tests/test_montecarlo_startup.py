"""Start-up currents of an irregular line from the height-interpolated kernel (em/offset_kernel.py).

Oracles: the exact per-height kernel of :func:`maglev_drake.em.coupled_model._kernel` (the
closed-form coupling at every relative height, what ``steady_currents`` did before); the
4-point Lagrange weights reproduce cubics exactly and sum to one; a node row is the exact row.
Tolerance 1e-8 of the peak current: the cubic's measured forcing error at 1 mm nodes is 1.5e-9
of its peak (module docstring), and the relaxation filter is a positive average of the forcing.
"""

from __future__ import annotations

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.em import coupled_model as cm
from maglev_drake.em import offset_kernel as ok
from maglev_drake.studies.scenarios import line_coils, random_offsets

CFG = load_config()


def _grid(model):
    h = CFG.numerics.kernel_step
    return (-model.cut - model.par.pitch, CFG.numerics.kernel_span + h, h)


def test_weights_sum_to_one_and_reproduce_cubics():
    u = np.linspace(0.0, 1.0, 7, endpoint=False)
    w = ok.cubic_weights(u)
    nodes = np.arange(-1, 3, dtype=float)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    for p in range(4):     # exact for every polynomial of degree <= 3 (round-off)
        np.testing.assert_allclose(w @ nodes ** p, u ** p, rtol=0, atol=1e-14)


def test_a_node_is_the_exact_row():
    model = cm.coupled_model(CFG, 310.0)
    grid = _grid(model)
    exact = cm._forcing.__wrapped__(model.par, 0.037, grid)
    got = ok.interpolated_forcing(model.par, np.array([0.037]), grid)[0]
    # 0.037 / 1e-3 rounds within 1e-15 of node 37: the weights are (0, 1, 0, 0) to round-off
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-12 * np.abs(exact).max())


@pytest.mark.parametrize("sigma_mm,seed,z,pitch,v", [(2.0, 0, 0.040, 0.0, 14.0),
                                                     (5.0, 5, 0.030, 4e-3, 25.0)])
def test_irregular_start_currents_equal_the_exact_kernels(monkeypatch, sigma_mm, seed, z, pitch,
                                                          v):
    """Every coil's steady current on an irregular line equals the one from the exact per-height
    kernels within 1e-8 of the peak current (module docstring)."""
    offsets = random_offsets(sigma_mm, seed, line_coils(CFG)[1])
    model = cm.coupled_model(CFG, 310.0, coil_offsets=offsets)
    fast = cm.steady_currents(model, CFG, v, z, pitch)
    monkeypatch.setattr(cm, "interpolated_kernel", cm._kernel)
    exact = cm.steady_currents(model, CFG, v, z, pitch)
    peak = np.abs(exact).max()
    assert peak > 0.1      # kA: the coils under the SCMs carry current
    assert np.count_nonzero(exact) > 8
    np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-8 * peak)
    assert not np.array_equal(fast, cm.steady_currents(cm.coupled_model(CFG, 310.0), CFG, v, z,
                                                       pitch))   # the offsets do matter


def test_lines_of_a_study_share_the_height_nodes():
    """The cost claim without a clock: after one line, another line of the same sigma needs
    (almost) no new closed-form coupling rows; its heights fall between the same nodes."""
    coils = line_coils(CFG)[1]
    for seed in (100, 101):
        cm.steady_currents(cm.coupled_model(CFG, 310.0, coil_offsets=random_offsets(
            2.0, seed, coils)), CFG, 14.0, 0.040)
    before = ok._node_row.cache_info().misses
    model = cm.coupled_model(CFG, 310.0, coil_offsets=random_offsets(2.0, 102, coils))
    cm.steady_currents(model, CFG, 14.0, 0.040)
    assert ok._node_row.cache_info().misses - before <= 2


def test_workers_preload_the_engine_of_the_study():
    from maglev_drake.studies.sweep import preload

    suspended = CFG.replace(suspension={"enabled": True})
    assert preload("compiled", CFG) == "maglev_drake.studies.engine_preload"
    assert preload("compiled", suspended) == "maglev_drake.studies.engine_preload_suspended"
    assert preload("drake", suspended) == preload("drake") == "maglev_drake.studies.worker_preload"


@pytest.mark.slow
@pytest.mark.parametrize("module,suspended", [("engine_preload", False),
                                              ("engine_preload_suspended", True)])
def test_a_preload_warms_its_vehicle_and_only_the_suspended_one_loads_drake(module, suspended):
    """In a fresh interpreter (as the fork server): the rigid preload leaves pydrake out, the
    suspended one has run the suspended vehicle's record (which needs it)."""
    import subprocess
    import sys

    code = (f"import sys, maglev_drake.studies.{module}; "
            "print('maglev_drake.studies.engine_suspended_record' in sys.modules, "
            "'pydrake' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.split() == [str(suspended), str(suspended)]
