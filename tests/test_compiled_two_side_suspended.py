"""The compiled engine of the suspended 6-DOF vehicle between both walls against the Drake plant
and diagram (dynamics/compiled_two_side_suspended.py, studies/engine_two_side_suspended.py).

The engine claims the MultibodyPlant's equations and the Drake run's tableau and steps, so:

- its joint order is the plant's (position and velocity starts read from the plant), and its
  mass matrix, velocity-product terms (CalcBiasTerm), kinetic and potential energy and
  generalized accelerations under random applied forces equal the plant's at random states for
  every joint combination (sway k_y, roll k_roll, bogie pitch on and off) to 1e-10 of the
  largest entry (Drake's own multibody algorithms, an independent oracle; measured ~1e-15);
- its SCM positions, velocities and generalized force J^T F equal those of
  :class:`~maglev_drake.dynamics.suspended_plant_6dof.SuspendedKinematics6` (the plant's
  Jacobians) to 1e-10 relative;
- its (position, velocity) pairs with q_dot = v are the plant's (the run loop's quintic);
- a run equals the Drake run step for step: every plant state at every step to 1e-9 (m, rad,
  m/s, rad/s: the issue's bound; measured ~1e-13 over 1 s) and the records as
  tests/test_compiled_engine_suspended.py compares them.
"""

import itertools

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.dynamics import compiled_two_side_suspended as cs
from maglev_drake.studies import engine_two_side_suspended as es
from maglev_drake.studies import run_loop

from test_compiled_engine_suspended import assert_same_record
from test_compiled_two_side import LATERAL0, _offsets, _pair

BASE = load_config().replace(numerics={"sample_rate": 200.0}, suspension={"enabled": True})


def _susp(cfg, sway, roll, pitch):
    """``cfg`` with the lateral joints and the bogie pitch on or off ([estimate] values)."""
    return cfg.replace(suspension={"enabled": True, "k_y": 4e5 * sway, "c_y": 1e4 * sway,
                                   "k_roll": 2e5 * roll, "c_roll": 3e3 * roll,
                                   "bogie_pitch": bool(pitch), "k_pitch": 5e4 * pitch})


COMBOS = list(itertools.product((0, 1), repeat=3))
IDS = [f"sway{a}-roll{b}-pitch{c}" for a, b, c in COMBOS]


def _plant(cfg):
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics.suspended_plant_6dof import add_suspended_vehicle_6dof

    return add_suspended_vehicle_6dof(DiagramBuilder(), cfg)


def _close(a, b, rel=1e-10):
    np.testing.assert_allclose(a, b, rtol=0, atol=rel * np.abs(b).max())


@pytest.mark.parametrize("combo", COMBOS, ids=IDS)
def test_forward_dynamics_equal_the_multibody_plant(combo):
    cfg = _susp(BASE, *combo)
    plant, _ = _plant(cfg)
    t = cs.tree_data(cfg)
    assert t.nq == plant.num_positions() == plant.num_velocities()
    for b in range(t.xb.size):
        for j, (name, *_) in enumerate(cs.chain(cfg)):
            joint = plant.GetJointByName(f"bogie_{b + 1}_{name}")
            assert joint.position_start() == joint.velocity_start() == t.qi[b, j]
    ctx = plant.CreateDefaultContext()
    port = plant.get_applied_generalized_force_input_port()
    w, rng = cs.work_arrays(t), np.random.default_rng(sum(combo) + 4 * combo[0])
    free = t._replace(body=t.body * [1, 1, 1, 0], k=0 * t.k, c=0 * t.c)   # no g, no joints
    for _ in range(4):
        y = np.concatenate([rng.uniform(-0.3, 0.3, t.nq), rng.uniform(-1.0, 1.0, t.nq)])
        plant.SetPositionsAndVelocities(ctx, y)
        cs.mass_and_rest(t, y, w.R, w.F, w.J, w.M, w.r)
        _close(w.M, plant.CalcMassMatrix(ctx))
        cs.mass_and_rest(free, y, w.R, w.F, w.J, w.M, w.r)
        _close(-w.r, plant.CalcBiasTerm(ctx))
        tau = rng.uniform(-3e4, 3e4, t.nq)
        port.FixValue(ctx, tau)
        yd = np.empty(2 * t.nq)
        cs.forward(t, y, tau, yd, w.R, w.F, w.J, w.M, w.r)
        _close(yd, plant.EvalTimeDerivatives(ctx).CopyToVector())
        ke, pe, spring = cs.energies(t, y, w)
        assert ke == pytest.approx(plant.CalcKineticEnergy(ctx), rel=1e-10)
        assert pe + spring == pytest.approx(plant.CalcPotentialEnergy(ctx), rel=1e-10)


@pytest.mark.parametrize("combo", COMBOS, ids=IDS)
def test_record_splits_gravity_and_every_spring(combo):
    """The record's spring_energy holds every joint spring (slider, sway, roll, pitch), so its
    potential_energy is gravity alone: the recorder's spring term against the engine's
    per-joint sum at random states (and hence, by the test above, the plant's)."""
    from maglev_drake.studies.engine_two_side_suspended import CompiledRecorder6

    cfg = _susp(BASE, *combo)
    t = cs.tree_data(cfg)
    rec = CompiledRecorder6(cfg, None, t, None, None)
    ps = np.random.default_rng(7 + sum(combo)).uniform(-0.05, 0.05, (5, 2 * t.nq))
    w = cs.work_arrays(t)
    want = [cs.energies(t, y, w)[2] for y in ps]
    np.testing.assert_allclose(rec._spring_energy(ps), want, rtol=1e-12)


def test_scm_motion_and_generalized_force_equal_the_plants_jacobians():
    """All joints on: positions, velocities (paper) and Q = sum J^T F (F_x left out) of
    :class:`SuspendedKinematics6` on the plant, at random states and forces."""
    from maglev_drake.dynamics.suspended_plant_6dof import SuspendedKinematics6

    cfg = _susp(BASE, 1, 1, 1)
    plant, handles = _plant(cfg)
    kin = SuspendedKinematics6(cfg)
    kin.bind(plant, handles)
    t, rng = cs.tree_data(cfg), np.random.default_rng(2)
    w = cs.work_arrays(t)
    for _ in range(4):
        y = np.concatenate([rng.uniform(-0.3, 0.3, t.nq), rng.uniform(-1.0, 1.0, t.nq)])
        forces = rng.uniform(-2e4, 2e4, (t.scm_b.size, 3))
        mo = kin.motion(y)
        cs.frames(t, y, w.R, w.F, w.J)
        cs.scm_motion(t, w.R, w.F, w.pos, w.vel, w.arm)
        _close(w.pos, mo.pos.reshape(-1, 3))
        _close(w.vel, mo.vel.reshape(-1, 3))
        tau = np.zeros(t.nq)
        cs.scm_tau(t, w.J, w.arm, forces, tau)
        _close(tau, kin.generalized_force(mo, forces.reshape(2, -1, 3)))


def test_columns_pair_what_the_plant_integrates_twice():
    cfg = _susp(BASE, 1, 1, 1)
    plant, _ = _plant(cfg)
    pidx, pairs = es.columns(cfg)
    assert pidx.tolist() == list(range(2 * plant.num_positions()))
    assert pairs == run_loop._second_order_pairs(plant, pidx)


def _assert_step_for_step(runs, logs, steps):
    drake, compiled = runs
    assert compiled.stats["steps"] == drake.stats["steps"]
    assert drake.stats["steps"] == steps or drake.status != "ok"
    assert logs[0].shape == logs[1].shape
    assert compiled.message == drake.message
    np.testing.assert_allclose(logs[1], logs[0], rtol=0, atol=1e-9)
    assert_same_record(drake, compiled)


def test_engine_equals_drake_step_for_step_fast(monkeypatch):
    """Every joint on, guide wheels on, from a lateral start: 0.25 s (50 steps of 5 ms)."""
    runs, logs = _pair(monkeypatch, _susp(BASE, 1, 1, 1), LATERAL0, 0.25)
    _assert_step_for_step(runs, logs, 50)
    assert float(np.abs(runs[0].dataset.y).max()) > 1e-3


@pytest.mark.slow    # 1 s on both engines, ~4 s each
@pytest.mark.parametrize("cfg, scenario", [
    (BASE, "lateral_offsets"),
    (_susp(BASE, 1, 0, 1).replace(ground={"cross_connected": True}), "offsets"),
    (_susp(BASE, 0, 1, 0).replace(guide_wheels={"enabled": False}), "none")],
    ids=["default-wheels-lateral-offsets", "sway-pitch-cross-offsets", "roll-no-wheels"])
def test_engine_equals_drake_step_for_step_over_1s(monkeypatch, cfg, scenario):
    extra = {"offsets": {"offsets": _offsets(cfg, 5)[0]},
             "lateral_offsets": {"lateral_offsets": _offsets(cfg, 3),
                                 "offsets": _offsets(cfg, 7)[0]}}.get(scenario, {})
    runs, logs = _pair(monkeypatch, cfg, LATERAL0, 1.0, **extra)
    _assert_step_for_step(runs, logs, 200)
    # without guide wheels this start rolls onto the touchdown height (~0.46 s): the stopped
    # run's crossing search on the bogies' SCM heights is compared too
    assert runs[0].status == ("ok" if cfg.guide_wheels.enabled else "touchdown")
