"""Batched table model: N vehicles (any speeds and MMFs) in one diagram give the single runs'
results.

Short runs at 13-15 m/s on the reference tables; every single run goes through
:func:`maglev_drake.studies.simulate.simulate` (the MultibodyPlant diagram).
"""

import math

import numpy as np
import pytest

from maglev_drake.studies.batch_simulate import build_batch_table_diagram, simulate_batch
from maglev_drake.studies.simulate import run_summary, simulate
from maglev_drake.studies.sweep import KILL_SHARE, Case, _tasks, run_sweep

V = 14.0
METRICS = ("z_mean", "z_amp", "pitch_mean", "pitch_amp")


@pytest.fixture(scope="module")
def cfg(ref_cfg, ref_tables):
    return ref_cfg


@pytest.mark.slow
def test_batch_derivatives_equal_the_plant_diagrams(cfg):
    """Each vehicle's derivative (own speed's tables, own MMF) equals its single MultibodyPlant
    table diagram's at the same state to 1e-12 (the same physics; round-off only), and depends
    on its own state only."""
    from maglev_drake.dynamics.builders import build_table_diagram

    speeds, mmfs = [13.0, 15.0, 14.0], [300.0, 320.0, 310.0]
    diagram, system = build_batch_table_diagram(cfg, speeds, mmfs)
    ctx = diagram.CreateDefaultContext()
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(0.0, 2.0, 3), -rng.uniform(0.03, 0.05, 3),
                         rng.uniform(-3e-3, 3e-3, 3), speeds, rng.normal(0, 0.05, 3),
                         rng.normal(0, 0.1, 3)])
    system.set_states(system.GetMyMutableContextFromRoot(ctx), x)
    xd = diagram.EvalTimeDerivatives(ctx).CopyToVector().reshape(3, 6)
    for k, (v, mmf) in enumerate(zip(speeds, mmfs)):
        single, h = build_table_diagram(cfg, v, mmf)
        sctx = single.CreateDefaultContext()
        h.plant.SetPositionsAndVelocities(h.plant.GetMyMutableContextFromRoot(sctx), x[k])
        ref = single.EvalTimeDerivatives(sctx).CopyToVector()
        np.testing.assert_allclose(xd[k], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    x2 = x.copy()
    x2[0, 1:3] += [0.01, 1e-3]
    system.set_states(system.GetMyMutableContextFromRoot(ctx), x2)
    xd2 = diagram.EvalTimeDerivatives(ctx).CopyToVector().reshape(3, 6)
    assert np.array_equal(xd2[1:], xd[1:]) and not np.array_equal(xd2[0], xd[0])


def test_batch_equals_single_runs(cfg):
    """Mixed speeds and MMFs in one batch: every case's metrics equal its single run's."""
    speeds, mmfs, z0s = [13.0, 14.0, 15.0], [300.0, 310.0, 320.0], [32.0, 40.0, 47.0]
    batch = simulate_batch(cfg, speeds, mmfs, z0s, duration=2.0)
    assert len(batch) == 3
    for v, mmf, z0, b in zip(speeds, mmfs, z0s, batch):
        single = simulate(cfg, "table", v, mmf, z0, duration=2.0)
        s = run_summary(single)
        assert b["status"] == "ok" and b["message"] == "" and b["batch_size"] == 3
        assert b["steps"] == s["steps"]  # error control over all states: the same steps
        for k in ("z_mean", "z_amp"):
            assert abs(b[k] - s[k]) < 1e-6, k            # m
        for k in ("pitch_mean", "pitch_amp"):
            assert abs(b[k] - s[k]) < 1e-6, k            # rad
        assert b["z0_mm"] == z0 and b["mmf_kat"] == mmf and b["v_mps"] == v
        assert b["wall_time"] > 0   # its share of the batch (no timed assertion in a test)


def test_a_case_does_not_depend_on_its_batch(cfg):
    """Vehicles share only the step sequence (all steps at the cap here): a case's metrics are
    bitwise the same alone and among others, so a resumed sweep (other batches) equals the
    uninterrupted one."""
    alone = simulate_batch(cfg, 14.0, [310.0], [40.0], duration=1.0)[0]
    among = simulate_batch(cfg, [13.0, 14.0, 15.0], [320.0, 310.0, 300.0], [33.0, 40.0, 47.0],
                           duration=1.0)[1]
    for k in METRICS + ("steps",):
        assert among[k] == alone[k], k


def test_failing_vehicle_does_not_poison_the_batch(cfg):
    """z(0) = 99 mm is past the 95 mm touchdown height: that case alone fails."""
    batch = simulate_batch(cfg, V, [300.0, 320.0, 310.0], [38.0, 99.0, 40.0], duration=0.5)
    assert [b["status"] for b in batch] == ["ok", "touchdown", "ok"]
    single = run_summary(simulate(cfg, "table", V, 320.0, 99.0, duration=0.5))
    assert batch[1]["message"] == single["message"] and "touchdown" in single["message"]
    ok = run_summary(simulate(cfg, "table", V, 300.0, 38.0, duration=0.5))
    for k in METRICS:
        assert abs(batch[0][k] - ok[k]) < 1e-9


def test_tasks_mix_speeds_and_bound_the_kill_loss():
    """The paper's 189 cases on 2 slots: 19 batches of <= 10 cases of mixed speeds, so the two
    in flight when a sweep is killed hold <= 20 cases (~1/10 of the work)."""
    todo = [Case(z, v, m) for z in range(30, 51) for v in (13.0, 14.0, 15.0)
            for m in (300.0, 310.0, 320.0)]
    tasks = _tasks(todo, "table", True, 2)
    assert len(tasks) == 19 and max(len(t) for t in tasks) == 10
    assert 2 * max(len(t) for t in tasks) <= math.ceil(len(todo) / KILL_SHARE) + 1
    assert any(len({c.v for c in t}) > 1 for t in tasks)
    assert [c for t in tasks for c in t] == todo
    assert [len(t) for t in _tasks(todo, "table", False, 2)] == [1] * len(todo)


@pytest.mark.slow
def test_sweep_batches_equal_single_runs(cfg, tmp_path):
    ds = run_sweep(cfg, tmp_path, z0_mm=[36.0, 40.0, 44.0], speeds=[V], mmfs=[300.0, 320.0],
                   duration=1.0, workers=1, progress=False)
    assert (ds.status == "ok").all() and ds.attrs["cases_computed"] == 6
    assert len(list((tmp_path / "cases").glob("*.json"))) == 6
    for z0 in (36.0, 44.0):
        s = run_summary(simulate(cfg, "table", V, 320.0, z0, duration=1.0))
        for k in METRICS:
            assert abs(float(ds[k].sel(z0=z0, v=V, mmf=320.0)) - s[k]) < 1e-9, k
