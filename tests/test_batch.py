"""Batched table model: N vehicles in one diagram give the single runs' results.

2 s runs at 14 m/s on the reference tables; every single run goes through
:func:`maglev_drake.studies.simulate.simulate`.
"""

import numpy as np
import pytest

from maglev_drake.studies.batch_simulate import build_batch_table_diagram, simulate_batch
from maglev_drake.studies.simulate import run_summary, simulate
from maglev_drake.studies.sweep import Case, _tasks, run_sweep

V = 14.0
METRICS = ("z_mean", "z_amp", "pitch_mean", "pitch_amp")


@pytest.fixture(scope="module")
def cfg(ref_cfg, ref_tables):
    return ref_cfg


def test_diagram_vehicles_are_independent(cfg):
    """Plant state indices are a permutation; vehicle k's force depends on its state only."""
    diagram, h = build_batch_table_diagram(cfg, V, [300.0, 320.0])
    assert sorted(h.state_index.ravel()) == list(range(12))
    ctx = diagram.CreateDefaultContext()
    plant_ctx = h.plant.GetMyMutableContextFromRoot(ctx)
    x = np.zeros(12)
    x[h.state_index[0]] = [0.1, -0.04, 0.002, V, 0.0, 0.0]
    x[h.state_index[1]] = [0.1, -0.04, 0.002, V, 0.0, 0.0]
    h.plant.SetPositionsAndVelocities(plant_ctx, x)
    tau = h.force.GetOutputPort("generalized_force").Eval(h.force.GetMyContextFromRoot(ctx))
    nq = h.plant.num_positions()
    t0, t1 = tau[h.state_index[0, 3:] - nq], tau[h.state_index[1, 3:] - nq]
    np.testing.assert_allclose(t1, t0 * (320.0 / 300.0) ** 2, rtol=1e-12)
    assert t0[1] > 0  # levitation (Drake z up)


def test_batch_equals_single_runs(cfg):
    mmfs, z0s = [300.0, 310.0, 320.0], [32.0, 40.0, 47.0]
    batch = simulate_batch(cfg, V, mmfs, z0s, duration=2.0)
    assert len(batch) == 3
    for mmf, z0, b in zip(mmfs, z0s, batch):
        single = simulate(cfg, "table", V, mmf, z0, duration=2.0)
        s = run_summary(single)
        assert b["status"] == "ok" and b["message"] == "" and b["batch_size"] == 3
        assert b["steps"] == s["steps"]  # error control over all states: the same steps
        for k in ("z_mean", "z_amp"):
            assert abs(b[k] - s[k]) < 1e-6, k            # m
        for k in ("pitch_mean", "pitch_amp"):
            assert abs(b[k] - s[k]) < 1e-6, k            # rad
        assert b["z0_mm"] == z0 and b["mmf_kat"] == mmf and b["v_mps"] == V
        assert 0 < b["wall_time"] < single.wall_time


def test_failing_vehicle_does_not_poison_the_batch(cfg):
    """z(0) = 99 mm is past the 95 mm touchdown height: that case alone fails."""
    batch = simulate_batch(cfg, V, [300.0, 320.0, 310.0], [38.0, 99.0, 40.0], duration=0.5)
    assert [b["status"] for b in batch] == ["ok", "touchdown", "ok"]
    single = run_summary(simulate(cfg, "table", V, 320.0, 99.0, duration=0.5))
    assert batch[1]["message"] == single["message"] and "touchdown" in single["message"]
    ok = run_summary(simulate(cfg, "table", V, 300.0, 38.0, duration=0.5))
    for k in METRICS:
        assert abs(batch[0][k] - ok[k]) < 1e-9


def test_tasks_group_by_speed_and_split():
    todo = [Case(z, v, m) for z in range(30, 51) for v in (13.0, 14.0, 15.0)
            for m in (300.0, 310.0, 320.0)]
    tasks = _tasks(todo, "table", True, 2)
    assert len(tasks) == 6 and sorted(len(t) for t in tasks) == [31, 31, 31, 32, 32, 32]
    assert all(len({c.v for c in t}) == 1 for t in tasks)
    assert {c for t in tasks for c in t} == set(todo)
    assert [len(t) for t in _tasks(todo, "table", False, 2)] == [1] * len(todo)
    assert [len(t) for t in _tasks(todo, "table", False, 2)] == [1] * len(todo)


def test_sweep_batches_equal_single_runs(cfg, tmp_path):
    ds = run_sweep(cfg, tmp_path, z0_mm=[36.0, 40.0, 44.0], speeds=[V], mmfs=[300.0, 320.0],
                   duration=1.0, workers=1, progress=False)
    assert (ds.status == "ok").all() and ds.attrs["cases_computed"] == 6
    assert len(list((tmp_path / "cases").glob("*.json"))) == 6
    for z0 in (36.0, 44.0):
        s = run_summary(simulate(cfg, "table", V, 320.0, z0, duration=1.0))
        for k in METRICS:
            assert abs(float(ds[k].sel(z0=z0, v=V, mmf=320.0)) - s[k]) < 1e-9, k
