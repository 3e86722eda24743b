"""Two sides, eight SCMs (em/two_side_circuit.py): the closed form with the gap per SCM, the
symmetric case against the one-side model, and the cross-connected guidance current."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.em.circuit import coil_parameters
from maglev_drake.em.coil_window import coupling_terms
from maglev_drake.em.two_side_circuit import (evaluate, loop_coupling, loop_coupling_reference,
                                              mesh_constants)


def test_loop_coupling_equals_rect_mutual(ref_cfg):
    """Regrouped Psi_8, Psi_S and their (x, n, z) gradients = inductance.rect_mutual of the two
    loops (the unregrouped closed form) on random geometries; 1e-12 of each quantity's peak
    (round-off of the regrouped sums, measured ~1e-14)."""
    par = coil_parameters(ref_cfg)
    rng = np.random.default_rng(1)
    dx = rng.uniform(-1.0, 1.0, (8, 9))
    gap = rng.uniform(0.04, 0.14, 8)
    z = rng.uniform(-0.05, 0.12, (8, 9))
    a = loop_coupling(coupling_terms(par), par.turns, dx, gap, z)
    b = loop_coupling_reference(par, dx, gap[:, None], z)
    assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
    # the same per SCM height (broadcast)
    a1 = loop_coupling(coupling_terms(par), par.turns, dx, gap, z[:, 0])
    assert_allclose(a1, loop_coupling_reference(par, dx, gap[:, None], z[:, :1]), rtol=0,
                    atol=1e-12 * np.abs(b).max())


def test_mesh_constants(ref_cfg):
    """L_a, R_a are the one-side coil's; the guidance mesh has 4 R_1 = 2 R_8 and
    L_g = 4 (L_1 + M_ud), with L_8 = 2 L_1 - 2 M_ud: L_g = 2 L_8 (L_1 + M)/(L_1 - M)."""
    from maglev_drake.em.inductance import rect_mutual, rect_self_inductance

    par = coil_parameters(ref_cfg)
    m = mesh_constants(ref_cfg, par.L, par.R)
    g = ref_cfg.ground
    L1 = rect_self_inductance(g.loop_length, g.loop_height, g.wire_radius)
    M = float(rect_mutual(0, 0, 2 * g.loop_zc, g.loop_length, g.loop_height, g.loop_length,
                          g.loop_height, grad=False))
    assert_allclose(m.L8, 2 * L1 - 2 * M, rtol=1e-12)
    assert_allclose(m.Lg, 2 * m.L8 * (L1 + M) / (L1 - M), rtol=1e-12)
    assert m.Rg == 2 * m.R8 and m.R8 == par.R


@pytest.fixture(scope="module")
def systems(ref_cfg):
    """The two-side and one-side models of the reference vehicle at 310 kAt, 40 coils."""
    from maglev_drake.dynamics.systems.two_side_coil_current_system import two_side_model

    out = {}
    for cross in (False, True):
        cfg = ref_cfg.replace(ground={"cross_connected": cross})
        out[cross] = two_side_model(cfg, 310.0, n_coils=40)
    return out


class _ExactTable:
    """Stand-in for the one-side CouplingTable: the exact tapered closed form (no spline)."""

    def __init__(self, table):
        self.t = table

    def __call__(self, delta, z):
        return self.t.exact(delta, z)

    def per_slot(self, delta, z):
        return self.t.exact_per_slot(delta, z)


def _random_symmetric(rng, nc):
    x = rng.uniform(2.0, 6.0)
    pose = np.array([x, 0.0, rng.uniform(0.02, 0.06), 0.0, rng.uniform(-3e-3, 3e-3), 0.0])
    twist = np.array([rng.uniform(5, 20), 0.0, rng.uniform(-0.05, 0.05), 0.0,
                      rng.uniform(-0.02, 0.02), 0.0])
    return pose, twist, rng.normal(0.0, 5.0, nc)


@pytest.mark.parametrize("cross", [False, True])
def test_symmetric_equals_one_side_model(systems, cross):
    """With y = roll = yaw = 0, equal currents on both walls and no guidance current, every
    figure-eight mesh rate and every SCM's F_x, F_z equal the one-side model's reference
    ``coupled_model.evaluate`` (through the exact closed form, not its spline table) and
    F_y is mirror-antisymmetric; the guidance current stays at rest (rate 0). 1e-12 relative:
    two groupings of the same closed form. Random states and SCM current rates."""
    from maglev_drake.em.coupled_model import coupling_table, evaluate as ev1

    model, one = systems[cross]
    table = _ExactTable(coupling_table(one.par, one.cut, one.n_slots))
    nc = one.line.n_coils
    rng = np.random.default_rng(7)
    for _ in range(5):
        pose, twist, i1 = _random_symmetric(rng, nc)
        u = np.concatenate([one.scm_inputs[:4], rng.normal(0, 50.0, 4)])
        state = np.concatenate([i1, i1] + ([np.zeros(nc)] if cross else []))
        e2 = evaluate(model, state, pose, twist, u)
        e1 = ev1(one, table, i1, pose[0], pose[2], pose[4], twist[0], twist[2], twist[4], u)
        scale = np.abs(e1.rate).max()
        for side in (0, 1):
            assert_allclose(e2.rate[side * nc:(side + 1) * nc], e1.rate, rtol=0,
                            atol=1e-12 * scale)
            assert_allclose(e2.forces[side, :, 2], e1.fz, rtol=1e-12,
                            atol=1e-12 * np.abs(e1.fz).max())
            assert_allclose(e2.forces[side, :, 0], e1.fx, rtol=1e-12,
                            atol=1e-12 * np.abs(e1.fx).max())
        assert_allclose(e2.forces[0, :, 1], -e2.forces[1, :, 1], rtol=1e-12)
        assert_allclose(e2.scm_power, 2 * e1.scm_power, rtol=1e-12)
        if cross:
            assert np.abs(e2.rate[2 * nc:]).max() <= 1e-12 * scale


def test_offset_drives_guidance_current(systems):
    """Cross-connected, a sway offset y (left gap g + y, right g - y) drives the guidance mesh
    (its EMF is the left-right flux difference: antisymmetric in y), not connected it has none;
    the figure-eight meshes of the two walls then differ."""
    model, one = systems[True]
    nc = one.line.n_coils
    rng = np.random.default_rng(3)
    pose, twist, i1 = _random_symmetric(rng, nc)
    state = np.concatenate([i1, i1, np.zeros(nc)])
    rates = []
    for y in (5e-3, -5e-3):
        p = pose.copy()
        p[1] = y
        rates.append(evaluate(model, state, p, twist).rate[2 * nc:])
    centred = evaluate(model, state, pose, twist).rate[2 * nc:]
    # centred: zero to round-off (the two gaps g + scm_y -+ y_k round differently)
    assert np.abs(centred).max() <= 1e-9 * np.abs(rates[0]).max()
    assert_allclose(rates[0], -rates[1], rtol=1e-9, atol=1e-12 * np.abs(rates[0]).max())


@pytest.mark.parametrize("cross", [False, True])
def test_compiled_kernel_equals_reference(ref_cfg, cross):
    """em/two_side_kernel.py = the numpy reference at random asymmetric states (sway, roll, yaw,
    their rates, random mesh currents and SCM current rates, vertical and lateral coil offsets):
    rates, forces and P_scm to 1e-12 of their largest value (round-off of two summation
    orders)."""
    from dataclasses import replace

    from maglev_drake.dynamics.systems.two_side_coil_current_system import two_side_model
    from maglev_drake.em.two_side_circuit import evaluate_compiled, kernel_args

    cfg = ref_cfg.replace(ground={"cross_connected": cross})
    base, _ = two_side_model(cfg, 310.0, n_coils=40)
    rng = np.random.default_rng(11)
    with_offsets = replace(base, offsets=rng.normal(0, 2e-3, (2, 40)),
                           lateral=rng.normal(0, 2e-3, (2, 40)))
    for model in (base, with_offsets):
        args = kernel_args(model)
        for _ in range(4):
            pose = np.array([rng.uniform(2, 6), rng.uniform(-5e-3, 5e-3), rng.uniform(0.02, 0.06),
                             *rng.uniform(-5e-3, 5e-3, 3)])
            twist = np.array([rng.uniform(5, 30), *rng.uniform(-0.05, 0.05, 5)])
            i = rng.normal(0, 5, model.n_state)
            u = np.concatenate([model.scm_inputs[:4], rng.normal(0, 50, 4)])
            a, b = evaluate(model, i, pose, twist, u), evaluate_compiled(model, args, i, pose,
                                                                         twist, u)
            for x, y in ((a.rate, b.rate), (a.forces, b.forces), (a.arms, b.arms),
                         (a.gaps, b.gaps), (a.heights, b.heights)):
                assert_allclose(y, x, rtol=0, atol=1e-12 * np.abs(x).max())
            assert_allclose(b.scm_power, a.scm_power, rtol=1e-12, atol=1e-12 * abs(a.scm_power))


@pytest.mark.parametrize("cross", [False, True])
def test_power_balance(systems, cross):
    """sum_k F_k . v_k + sum_m R_m i_m^2 + d/dt(1/2 sum_m L_m i_m^2) = P_scm at random
    asymmetric states (sway, roll, yaw and their rates, changing SCM currents): the forces'
    gradients and the EMFs' are the same (tapered) couplings, so it holds to round-off (1e-10
    of the largest term) -- a check of every sign convention (F_y against n_dot, the guidance
    mesh's orientation)."""
    from maglev_drake.em.two_side_circuit import (KA, joule_power, magnetic_energy,
                                                  scm_kinematics)

    model, _ = systems[cross]
    rng = np.random.default_rng(5)
    nc = model.line.n_coils
    for _ in range(4):
        pose = np.array([rng.uniform(2, 6), rng.uniform(-5e-3, 5e-3), rng.uniform(0.02, 0.06),
                         *rng.uniform(-5e-3, 5e-3, 3)])
        twist = np.array([rng.uniform(5, 30), *rng.uniform(-0.05, 0.05, 5)])
        i = rng.normal(0, 5, model.n_state)
        u = np.concatenate([model.scm_inputs[:4], rng.normal(0, 50, 4)])
        e = evaluate(model, i, pose, twist, u)
        _, vel, _ = scm_kinematics(model.points, pose, twist)
        mech = float(np.sum(e.forces * vel))
        joule = joule_power(model, i)
        L = np.concatenate([np.full(2 * nc, model.mesh.L8),
                            np.full(model.n_state - 2 * nc, model.mesh.Lg)])
        dW = float(np.sum(L * (KA * i) * (KA * e.rate)))
        terms = [abs(mech), joule, abs(dW), abs(e.scm_power)]
        assert abs(mech + joule + dW - e.scm_power) < 1e-10 * max(terms)
        assert magnetic_energy(model, i) > 0


def test_guideway_shift_equals_body_shift(systems):
    """Lateral coil offsets (+d, -d) towards the SCMs (the guideway shifted right by d on
    both walls) act exactly as the body shifted left by d: the same rates and forces (1e-12)."""
    from dataclasses import replace

    model, _ = systems[True]
    nc = model.line.n_coils
    rng = np.random.default_rng(9)
    d = 3e-3
    shifted = replace(model, lateral=np.stack([np.full(nc, d), np.full(nc, -d)]))
    pose = np.array([4.0, 0.0, 0.04, 1e-3, -1e-3, 2e-3])
    twist = np.array([14.0, 0.01, 0.02, 0.01, 0.01, 0.01])
    i = rng.normal(0, 5, model.n_state)
    a = evaluate(shifted, i, pose, twist)
    moved = pose.copy()
    moved[1] -= d
    b = evaluate(model, i, moved, twist)
    assert_allclose(a.rate, b.rate, rtol=0, atol=1e-12 * np.abs(b.rate).max())
    assert_allclose(a.forces, b.forces, rtol=0, atol=1e-12 * np.abs(b.forces).max())
