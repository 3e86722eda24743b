"""Coupled model hooks: SCM currents as an input (transformer EMF, SCM source power) and
vertical coil offsets (guideway irregularity)."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial
from test_coupled import CFG, MMF, V, Z, _held_vehicle, system  # noqa: F401 (fixture)

from maglev_drake.config import ConfigError
from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem
from maglev_drake.em.coupled_model import KA, coils_reached, steady_currents
from maglev_drake.dynamics.vehicle import paper_kinematics, paper_state
from maglev_drake.em.circuit import coupling
from maglev_drake.studies.run_settings import integrator_for

def test_table_mutual_and_per_slot(system):
    """The table's M channel matches the exact kernel (1e-5 of its peak, as the gradients);
    per-slot heights equal to the SCM's reproduce the shared-height lookup to 1e-12."""
    tab, m = system.table, system.model
    rng = np.random.default_rng(11)
    peak = np.abs(tab.exact([0.0], [0.05])).max(axis=(0, 1))
    for _ in range(10):
        delta = rng.uniform(m.cut - m.par.pitch, m.cut, 4)
        z = rng.uniform(-0.02, 0.11, 4)
        g = tab(delta, z)
        zs = np.broadcast_to(z[:, None], (4, m.n_slots))
        zr = z[:, None] + rng.uniform(-5e-3, 5e-3, (4, m.n_slots))
        gs, gr, er = tab.per_slot(delta, zs), tab.per_slot(delta, zr), tab.exact_per_slot(delta, zr)
        for c in range(3):
            np.testing.assert_allclose(g[..., c], tab.exact(delta, z)[..., c], rtol=0,
                                       atol=1e-5 * peak[c])
            np.testing.assert_allclose(gs[..., c], g[..., c], rtol=0, atol=1e-12 * peak[c])
            np.testing.assert_allclose(gr[..., c], er[..., c], rtol=0, atol=1e-5 * peak[c])


def test_power_balance_with_scm_source(system):
    """With changing SCM currents: sum F.v + R sum i^2 + d/dt(1/2 L sum i^2) = P_scm exactly,
    and P_scm = -sum_jk i_j M_jk dI_k/dt with M from circuit.py (tapered window; 1e-4: the
    table's interpolation)."""
    m, par = system.model, system.model.par
    rng = np.random.default_rng(12)
    for _ in range(5):
        x = rng.uniform(5, 50)
        state = paper_state(3, rng.uniform(0.02, 0.06), rng.normal() * 2e-3, x, V,
                            rng.normal() * 0.05, rng.normal() * 0.02)
        i = rng.normal(size=m.line.n_coils) * 5.0
        u = np.concatenate([m.scm_inputs[:4] * rng.uniform(0.8, 1.2, 4),
                            rng.normal(size=4) * 300.0])
        e = system.evaluate(state, i, u)
        p_mech = np.sum(e.fx * e.x_dot + e.fz * e.z_dot)
        joule = par.R * np.sum((KA * i) ** 2)
        d_energy = par.L * KA * KA * np.sum(i * e.rate)
        assert abs(p_mech + joule + d_energy - e.scm_power) < 1e-10 * joule
        kin = paper_kinematics(state, 3)
        X = m.scm_x
        xk = float(kin.x) + np.cos(float(kin.pitch)) * X
        zk = float(kin.z) - np.sin(float(kin.pitch)) * X
        dx = xk[None, :] - m.line.positions()[:, None]
        near = (dx < m.cut) & (dx > m.cut - m.n_slots * par.pitch)
        M = np.where(near, coupling(par, dx, zk[None, :], grad=False)
                     * system.table.taper(dx), 0.0)
        expect = -np.sum((KA * i)[:, None] * M * (KA * u[4:]))
        assert e.scm_power == pytest.approx(expect, rel=1e-4)


def test_current_ramp_transformer_emf():
    """Vehicle at rest over the coils, SCM currents ramped 0 -> MMF in 0.1 s (TrajectorySource
    with its derivative): L di/dt + R i = -sum_k M_jk c_k gives
    i_j(t) = -(sum_k M_jk c_k / R) (1 - exp(-t/tau)); the forces use the instantaneous I_k.
    Tolerance 1e-3 of the peak (table interpolation 1e-5, integrator accuracy 1e-8)."""
    coils = CoilCurrentSystem(CFG, MMF, 3)
    m, par = coils.model, coils.model.par
    T = 0.1
    target = m.scm_inputs[:4]
    traj = PiecewisePolynomial.FirstOrderHold([0.0, T], np.column_stack([0 * target, target]))
    x0 = 20.0
    diagram, ctx, sys, _ = _held_vehicle(coils, x0, Z, 0.0, TrajectorySource(traj, 1))
    sim = Simulator(diagram, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    t = 0.06
    sim.AdvanceTo(t)
    sctx = sys.GetMyContextFromRoot(ctx)
    i = KA * sctx.get_continuous_state_vector().CopyToVector()
    xk, zk = x0 + m.scm_x, np.full(4, Z)
    dx = xk[None, :] - m.line.positions()[:, None]
    _, dMx, _, dMz = coupling(par, dx, zk[None, :])
    M = coupling(par, dx, zk[None, :], grad=False)
    c = KA * target / T                                         # A/s
    expect = -(M @ c) / par.R * (1 - np.exp(-t / par.tau))
    np.testing.assert_allclose(i, expect, rtol=0, atol=1e-3 * np.abs(expect).max())
    fz = sys.GetOutputPort("scm_forces").Eval(sctx)[:4]
    I_now = KA * target * t / T
    np.testing.assert_allclose(fz, I_now * (i @ dMz), rtol=0, atol=1e-3 * np.abs(fz).max())
    assert np.abs(fz).max() > 10.0   # a real force, not a vacuous comparison


def test_offsets_zero_equal_none(system):
    """All-zero offsets (the per-slot path) reproduce the default evaluation within 1e-12."""
    zero = CoilCurrentSystem(CFG, MMF, 3, coil_offsets=np.zeros(system.model.line.n_coils))
    rng = np.random.default_rng(13)
    state = paper_state(3, 0.041, 1.5e-3, 33.3, V, 0.03, -0.01)
    i = rng.normal(size=system.model.line.n_coils)
    a, b = system.evaluate(state, i), zero.evaluate(state, i)
    for k in ("fx", "fz", "rate"):
        ref = getattr(a, k)
        np.testing.assert_allclose(getattr(b, k), ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(steady_currents(zero.model, CFG, V, Z, 1e-3, 3.0),
                               steady_currents(system.model, CFG, V, Z, 1e-3, 3.0),
                               rtol=0, atol=1e-12)


@pytest.mark.slow
def test_uniform_offset_is_a_shifted_vehicle(system):
    """Coils all raised by delta (paper z down: delta < 0 is up) act on the vehicle at z as the
    plain line on the vehicle at z - delta: evaluation, steady currents and a 0.2 s run of the
    diagram (z(t) - delta, to 1e-9 m)."""
    d = -3e-3
    n = system.model.line.n_coils
    shifted = CoilCurrentSystem(CFG, MMF, 3, coil_offsets=np.full(n, d))
    rng = np.random.default_rng(14)
    i = rng.normal(size=n)
    a = shifted.evaluate(paper_state(3, Z, 1e-3, 12.0, V, 0.02, 0.01), i)
    b = system.evaluate(paper_state(3, Z - d, 1e-3, 12.0, V, 0.02, 0.01), i)
    for k in ("fx", "fz", "rate"):
        ref = getattr(b, k)
        np.testing.assert_allclose(getattr(a, k), ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    ss_a = steady_currents(shifted.model, CFG, V, Z, 1e-3)
    np.testing.assert_allclose(ss_a, steady_currents(system.model, CFG, V, Z - d, 1e-3),
                               rtol=0, atol=1e-12 * np.abs(ss_a).max())
    z_end = []
    reach = coils_reached(CFG, V, 0.2)  # the coils a 0.2 s run can reach: the same run
    for offsets, z0 in ((np.full(n, d), Z), (None, Z - d)):
        diagram, h = build_coupled_diagram(CFG, V, MMF, coil_offsets=offsets, n_coils=reach)
        sim = Simulator(diagram)
        h.initialize(sim.get_mutable_context(), z0, 1e-3)
        # the coupled run's integrator (fixed RK5 steps): both runs take the same steps, so
        # they differ only by the rounding of the shift, not by an error controller's choices
        scheme, step, acc, control = integrator_for(CFG, "coupled", V)
        ApplySimulatorConfig(SimulatorConfig(integration_scheme=scheme, max_step_size=step,
                                             accuracy=acc, use_error_control=control), sim)
        sim.AdvanceTo(0.2)
        kin = paper_kinematics(diagram.GetOutputPort("vehicle_state").Eval(sim.get_context()), 3)
        z_end.append((float(kin.z), float(kin.pitch)))
    assert z_end[0][0] - d == pytest.approx(z_end[1][0], abs=1e-9)
    assert z_end[0][1] == pytest.approx(z_end[1][1], abs=1e-9)


@pytest.mark.slow
def test_steady_currents_with_irregular_offsets():
    """Random per-coil offsets (1 mm rms): the held-pose steady state is exact, so a vehicle held
    at 40 mm and started from it stays on it: after 0.05 s the currents equal
    steady_currents at the new position (2e-3 of the peak: integrator and table errors)."""
    rng = np.random.default_rng(15)
    n = CoilCurrentSystem(CFG, MMF, 3).model.line.n_coils
    coils = CoilCurrentSystem(CFG, MMF, 3, coil_offsets=rng.normal(size=n) * 1e-3)
    diagram, ctx, sys, _ = _held_vehicle(coils, 0.0, Z, V,
                                         ConstantVectorSource(coils.model.scm_inputs))
    i0 = steady_currents(coils.model, CFG, V, Z)
    sys.GetMyMutableContextFromRoot(ctx).SetContinuousState(i0)
    sim = Simulator(diagram, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    t = 0.05
    sim.AdvanceTo(t)
    i1 = sys.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    expect = steady_currents(coils.model, CFG, V, Z, x=V * t)
    np.testing.assert_allclose(i1, expect, rtol=0, atol=2e-3 * np.abs(expect).max())
    # and it differs from the regular line's state by much more than that tolerance
    plain = steady_currents(CoilCurrentSystem(CFG, MMF, 3).model, CFG, V, Z, x=V * t)
    assert np.abs(plain - expect).max() > 2e-2 * np.abs(expect).max()


def test_bad_offsets():
    with pytest.raises(ConfigError):
        CoilCurrentSystem(CFG, MMF, 3, coil_offsets=np.zeros(3))
