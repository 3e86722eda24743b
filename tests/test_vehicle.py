"""Car body in MultibodyPlant, paper kinematics, SCM generalized forces, mean-force model."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from maglev_drake.dynamics.builders import build_mean_force_diagram
from maglev_drake.config import load_config
from maglev_drake.dynamics.frames import paper_to_drake, scm_heights
from maglev_drake.dynamics.mean_levitation import MeanForceCurves, mean_force_model
from maglev_drake.dynamics.vehicle import (
    N_STATE,
    generalized_force_from_scm,
    gravity_generalized_force,
    paper_kinematics,
    paper_state,
    set_initial_state,
)
from maglev_drake.dynamics.vehicle import add_vehicle as _add_vehicle

CFG = load_config()
VEH = CFG.vehicle
Z = np.linspace(0.0, 0.1, 51)


def plant_alone(dof, cfg=CFG):
    builder = DiagramBuilder()
    plant, handles = _add_vehicle(builder, cfg, dof)
    return plant, handles, plant.CreateDefaultContext()


def random_state(dof, rng):
    """A state with every coordinate nonzero (small angles)."""
    return rng.uniform(-0.2, 0.2, N_STATE[dof])


def linear_curves(k=(5.5e4, 5.8e4, 6.4e4, 6.8e4)):
    return MeanForceCurves(Z, -np.asarray(k)[:, None] * Z)


@pytest.mark.parametrize("dof", [3, 6])
def test_free_fall_accelerates_down_at_g(dof):
    plant, _, ctx = plant_alone(dof)
    set_initial_state(plant, ctx, dof, z0=0.04, pitch0=0.02, v=14.0)
    xdot = plant.EvalTimeDerivatives(ctx).CopyToVector()
    acc = paper_kinematics(np.concatenate([xdot[N_STATE[dof] // 2:], xdot[N_STATE[dof] // 2:]]),
                           dof)
    # Uniform gravity on a non-rotating body: pure translation; rounding level only.
    assert_allclose([acc.x_dot, acc.z_dot, acc.pitch_dot], [0.0, VEH.gravity, 0.0], atol=1e-12)


@pytest.mark.parametrize("dof", [3, 6])
def test_paper_state_round_trip_and_plant_pose(dof):
    plant, h, ctx = plant_alone(dof)
    set_initial_state(plant, ctx, dof, z0=0.041, pitch0=-0.003, v=13.7, z_dot0=0.02,
                      pitch_dot0=-0.05)
    x = plant.GetPositionsAndVelocities(ctx)
    kin = paper_kinematics(x, dof)
    assert_allclose([kin.x, kin.z, kin.pitch, kin.x_dot, kin.z_dot, kin.pitch_dot],
                    [0.0, 0.041, -0.003, 13.7, 0.02, -0.05], rtol=1e-15)
    # Independently from the plant: body origin height and pitch, and their rates.
    pose = h.body.EvalPoseInWorld(ctx)
    vel = h.body.EvalSpatialVelocityInWorld(ctx)
    assert_allclose(paper_to_drake(pose.translation())[2], 0.041, rtol=1e-15)
    assert_allclose(-RollPitchYaw(pose.rotation()).pitch_angle(), -0.003, rtol=1e-12)
    assert_allclose(paper_to_drake(vel.translational()), [13.7, 0.0, 0.02], atol=1e-15)
    assert_allclose(paper_to_drake(vel.rotational())[1], -0.05, rtol=1e-15)


def test_rpy_rates_match_plant():
    plant, _, ctx = plant_alone(6)
    x = random_state(6, np.random.default_rng(1))
    plant.SetPositionsAndVelocities(ctx, x)
    qdot = plant.MapVelocityToQDot(ctx, x[6:])
    kin = paper_kinematics(x, 6)
    # Drake's own N(q) v against the hand inverse; paper roll = Drake roll, pitch flips sign.
    assert_allclose([kin.roll_dot, kin.pitch_dot], [qdot[0], -qdot[1]], rtol=1e-13)
    assert_allclose([kin.roll, kin.pitch, kin.yaw], [x[0], -x[1], -x[2]], rtol=1e-15)


@pytest.mark.parametrize("dof", [3, 6])
def test_batch_and_autodiff_kinematics_agree_with_float(dof):
    rng = np.random.default_rng(2)
    xs = rng.uniform(-0.2, 0.2, (5, N_STATE[dof]))
    f = rng.uniform(-4e3, -1e3, (5, 8))
    batch = generalized_force_from_scm(f, paper_kinematics(xs, dof), VEH.scm_x, dof, VEH.scm_y)
    for x, fi, b in zip(xs, f, batch):
        one = generalized_force_from_scm(fi, paper_kinematics(x, dof), VEH.scm_x, dof, VEH.scm_y)
        ad = generalized_force_from_scm(fi, paper_kinematics(InitializeAutoDiff(x).ravel(), dof),
                                        VEH.scm_x, dof, VEH.scm_y)
        # Same arithmetic on every path: equal to rounding.
        assert_allclose(b, one, rtol=1e-13, atol=1e-9)
        assert_allclose(ExtractValue(ad).ravel(), one, rtol=1e-13, atol=1e-9)


def test_equal_forces_give_pure_heave_and_rear_lift_gives_nose_down_moment():
    kin = paper_kinematics(paper_state(3, 0.04), 3)
    tau = generalized_force_from_scm(np.full(4, -1000.0), kin, VEH.scm_x, 3)
    # 8 SCMs x 1 kN upward = +8 kN along Drake z, no pitch moment (symmetric lever arms).
    assert_allclose(tau, [0.0, 8000.0, 0.0], atol=1e-9)
    f = np.array([-1000.0, -1000.0, -2000.0, -2000.0])  # rear SCMs (X < 0) lift harder
    tau = generalized_force_from_scm(f, kin, VEH.scm_x, 3)
    # Paper moment M = -2 sum X_i f_i (= -4320 N m for the reference layout): nose down.
    paper_moment = -tau[2]
    assert_allclose(paper_moment, -2 * np.dot(VEH.scm_x, f), rtol=1e-14)
    assert paper_moment < 0


@pytest.mark.parametrize("dof", [3, 6])
def test_generalized_force_is_plant_jacobian_transpose(dof):
    plant, h, ctx = plant_alone(dof)
    rng = np.random.default_rng(3)
    x = random_state(dof, rng)
    plant.SetPositionsAndVelocities(ctx, x)
    f = rng.uniform(-5e3, -1e3, 8)
    points = np.column_stack([np.tile(VEH.scm_x, 2), np.repeat([-VEH.scm_y, VEH.scm_y], 4),
                              np.zeros(8)])
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        ctx, JacobianWrtVariable.kV, h.body.body_frame(), paper_to_drake(points).T, world, world)
    forces = np.zeros((8, 3))
    forces[:, 2] = -f  # world-vertical, Drake z up
    expected = J.T @ forces.ravel()
    got = generalized_force_from_scm(f, paper_kinematics(x, dof), VEH.scm_x, dof, VEH.scm_y)
    # Exact kinematics both ways: rounding only.
    assert_allclose(got, expected, rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize("dof", [3, 6])
def test_gravity_generalized_force_matches_plant(dof):
    plant, _, ctx = plant_alone(dof)
    x = random_state(dof, np.random.default_rng(4))
    plant.SetPositionsAndVelocities(ctx, x)
    got = gravity_generalized_force(paper_kinematics(x, dof), VEH, dof)
    assert_allclose(got, plant.CalcGravityGeneralizedForces(ctx), rtol=1e-12, atol=1e-9)


def test_curves_reproduce_cubic_and_its_stiffness():
    k = np.array([5e4, 6e4, 7e4, 8e4])
    curves = MeanForceCurves(Z, -k[:, None] * Z - 2e6 * Z**3)
    zi = np.array([0.0, 0.0313, 0.077, 0.1])
    # A not-a-knot cubic spline reproduces a cubic exactly (rounding only).
    assert_allclose(curves.force(zi), -k * zi - 2e6 * zi**3, rtol=1e-12, atol=1e-9)
    assert_allclose(curves.stiffness(zi), k + 6e6 * zi**2, rtol=1e-12)
    ad = curves.force(InitializeAutoDiff(zi).ravel())
    assert_allclose(np.diag(ExtractGradient(ad)), -curves.stiffness(zi), rtol=1e-13)


def test_curves_raise_when_z_leaves_grid():
    curves = linear_curves()
    with pytest.raises(ValueError, match=r"SCM 3 at z = 100\.500 mm .*\[0, 100\] mm"):
        curves.force(np.array([0.04, 0.04, 0.1005, 0.04]))
    with pytest.raises(ValueError, match="SCM 1 at z = -1.000 mm"):
        curves.stiffness(np.array([-0.001, 0.04, 0.04, 0.04]))
    d, h = build_mean_force_diagram(CFG, curves)
    ctx = d.CreateDefaultContext()
    set_initial_state(h.plant, h.plant.GetMyMutableContextFromRoot(ctx), 3, z0=0.099,
                      pitch0=0.01)
    # SCMs 3 and 4 are both above the grid; the first is named: 99 + 810 sin(0.01) mm.
    with pytest.raises(ValueError, match=r"left SCM 3 at z = 107\.100 mm"):
        d.GetOutputPort("scm_forces").Eval(ctx)


def test_system_outputs_per_scm_forces_at_own_heights():
    curves = MeanForceCurves(Z, -np.array([5.5e4, 5.8e4, 6.4e4, 6.8e4])[:, None] * Z - 3e6 * Z**3)
    d, h = build_mean_force_diagram(CFG, curves)
    ctx = d.CreateDefaultContext()
    set_initial_state(h.plant, h.plant.GetMyMutableContextFromRoot(ctx), 3, 0.04, 0.005)
    f = d.GetOutputPort("scm_forces").Eval(ctx)
    one_side = curves.force(scm_heights(0.04, 0.005, VEH.scm_x))
    assert_allclose(f, np.tile(one_side, 2), rtol=1e-14)  # same function, same heights
    tau = h.force.GetOutputPort("generalized_force").Eval(
        h.force.GetMyContextFromRoot(ctx))
    kin = paper_kinematics(h.plant.GetPositionsAndVelocities(
        h.plant.GetMyContextFromRoot(ctx)), 3)
    assert_allclose(tau, generalized_force_from_scm(one_side, kin, VEH.scm_x, 3), rtol=1e-14)


def test_roll_of_6dof_body_meets_restoring_magnet_moment():
    k = 6e4
    curves = MeanForceCurves(Z, -k * np.ones((4, 1)) * Z)
    phi = 0.01
    x = paper_state(6, 0.04)
    x[0] = phi  # Drake roll = paper roll (right side down for phi > 0)
    f, tau = mean_force_model(x, VEH, curves, 6)
    assert np.all(f[4:] < f[:4])  # the deeper right SCMs lift more
    # M_x = sum Y cos(phi) f, f = -k (z + Y sin(phi))  =>  -8 k Y^2 sin cos (exact for springs).
    assert_allclose(tau[0], -8 * k * VEH.scm_y**2 * np.sin(phi) * np.cos(phi), rtol=1e-12)


def test_heave_oscillation_of_linear_springs_is_a_cosine():
    k = 6e4
    cfg = CFG.replace(vehicle={"cg_z": 0.0})
    curves = MeanForceCurves(Z, -k * np.ones((4, 1)) * Z)
    d, h = build_mean_force_diagram(cfg, curves)
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    z_eq = cfg.vehicle.mass * cfg.vehicle.gravity / (8 * k)
    set_initial_state(h.plant, h.plant.GetMyMutableContextFromRoot(ctx), 3, z_eq + 1e-3, v=14.0)
    sim.get_mutable_integrator().set_target_accuracy(1e-9)
    sim.AdvanceTo(0.7)
    kin = paper_kinematics(d.GetOutputPort("vehicle_state").Eval(ctx), 3)
    w = np.sqrt(8 * k / cfg.vehicle.mass)
    # Linear springs, no pitch coupling: z = z_eq + 1 mm cos(w t) exactly; integrator error
    # at accuracy 1e-9 is far below 1e-8 m.
    assert_allclose(kin.z, z_eq + 1e-3 * np.cos(w * 0.7), atol=1e-8)
    assert_allclose(kin.pitch, 0.0, atol=1e-12)
    assert_allclose(kin.x, 14.0 * 0.7, rtol=1e-12)
