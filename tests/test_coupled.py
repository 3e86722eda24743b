"""Coupled electromechanical model: coupling kernels, power balance, steady state vs tables,
the motional-EMF switch and the null-flux zero."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.em.circuit import coil_parameters, coupling
from maglev_drake.em.coil_window import CouplingTable, coupling_terms, window_coupling
from maglev_drake.config import load_config
from maglev_drake.em.force_tables import steady_forces
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem, fast_generalized_force
from maglev_drake.em.coupled_model import KA, coils_reached, steady_currents
from maglev_drake.dynamics.vehicle import generalized_force_from_scm, paper_kinematics, paper_state

CFG = load_config(None)
V, MMF, Z = 14.0, 310.0, 0.040


@pytest.fixture(scope="module")
def system():
    return CoilCurrentSystem(CFG, MMF, 3)


def test_window_coupling_matches_circuit():
    par = coil_parameters(CFG)
    rng = np.random.default_rng(0)
    dx, z = rng.uniform(-1.6, 1.6, (4, 8)), rng.uniform(-0.05, 0.12, 4)
    M, ex, _, ez = coupling(par, dx, z[:, None])
    gx, gz = window_coupling(coupling_terms(par), par.turns, dx, z)
    np.testing.assert_allclose(gx, ex, rtol=0, atol=1e-12 * np.abs(ex).max())
    np.testing.assert_allclose(gz, ez, rtol=0, atol=1e-12 * np.abs(ez).max())
    gm = window_coupling(coupling_terms(par), par.turns, dx, z, mutual=True)[2]   # M as well
    np.testing.assert_allclose(gm, M, rtol=0, atol=1e-12 * np.abs(M).max())


def test_coupling_table_matches_exact(system):
    tab, m = system.table, system.model
    rng = np.random.default_rng(1)
    peak = np.abs(tab.exact([0.0], [0.05])).max()
    for _ in range(20):
        delta = rng.uniform(m.cut - m.par.pitch, m.cut, 4)
        z = rng.uniform(-0.02, 0.11, 4)
        np.testing.assert_allclose(tab(delta, z), tab.exact(delta, z), rtol=0, atol=1e-5 * peak)
    # outside the table's z range: the exact kernel
    np.testing.assert_array_equal(tab(delta, [0.2] * 4), tab.exact(delta, [0.2] * 4))


@pytest.mark.slow
def test_coupling_table_disk_cache(tmp_path, system):
    """CouplingTable.cached builds the table once and writes it; later calls read the same
    coefficients bit for bit; a damaged file is rebuilt."""
    m = system.model
    built = CouplingTable.cached(m.par, m.cut, m.n_slots, tmp_path)
    (path,) = tmp_path.glob("coupling-*.npy")
    np.testing.assert_array_equal(built.table, system.table.table)
    again = CouplingTable.cached(m.par, m.cut, m.n_slots, tmp_path)
    np.testing.assert_array_equal(again.table, built.table)
    assert (again.nz, again.x0, again.hx) == (built.nz, built.x0, built.hx)
    path.write_bytes(path.read_bytes()[:1000])
    np.testing.assert_array_equal(CouplingTable.cached(m.par, m.cut, m.n_slots, tmp_path).table,
                                  built.table)
    assert np.load(path).shape == built.table.shape


@pytest.mark.parametrize("dof", [3, 6])
def test_fast_generalized_force(dof):
    rng = np.random.default_rng(2)
    fz = rng.normal(size=4) * 3e3
    state = paper_state(dof, 0.04, pitch=0.01, x=3.0, x_dot=14.0)
    kin = paper_kinematics(state, dof)
    expect = generalized_force_from_scm(fz, kin, CFG.vehicle.scm_x, dof, CFG.vehicle.scm_y)
    got = fast_generalized_force(fz, np.asarray(CFG.vehicle.scm_x), float(kin.pitch), dof)
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-9)


def test_power_balance_instantaneous(system):
    """sum F.v = -sum R i^2 - d/dt(1/2 L i^2) exactly, for arbitrary states (motional EMF)."""
    m, par = system.model, system.model.par
    rng = np.random.default_rng(3)
    for _ in range(5):
        state = paper_state(3, rng.uniform(0.02, 0.06), rng.normal() * 2e-3, rng.uniform(0, 50),
                            V, rng.normal() * 0.05, rng.normal() * 0.02)
        i = rng.normal(size=m.line.n_coils) * 5.0
        e = system.evaluate(state, i)
        p_mech = np.sum(e.fx * e.x_dot + e.fz * e.z_dot)
        joule = par.R * np.sum((KA * i) ** 2)
        d_energy = par.L * KA * KA * np.sum(i * e.rate)
        assert abs(p_mech + joule + d_energy) < 1e-10 * joule


@pytest.mark.slow
@pytest.mark.parametrize("ramp", [False, True])
def test_power_balance_along_run(ramp):
    """Integrated over a 0.1 s run of the full diagram from a zero start (trapezoid rule on a
    0.1 ms log): int (sum F.v + joule - P_scm) dt = -(E(T) - E(0)) within 1e-3 of the Joule
    energy, with constant SCM currents (P_scm = 0) and with the SCM currents ramped down 20 %
    in the 0.1 s (a TrajectorySource with its derivative). (sum F_x,k x_dot_k is taken as
    drag * x_dot: the pitch-rate part is ~1e-7 of it.)"""
    source = None
    if ramp:
        u0 = np.asarray(CFG.vehicle.polarity, float) * MMF
        traj = PiecewisePolynomial.FirstOrderHold([0.0, 0.1], np.column_stack([u0, 0.8 * u0]))
        source = TrajectorySource(traj, 1)
    t, state, fz, drag, joule, energy, p_scm = _logged_coupled_run(0.1, 1e-4, source)
    kin = paper_kinematics(state, 3)
    X = np.asarray(CFG.vehicle.scm_x)
    z_dot_k = kin.z_dot[:, None] - np.cos(kin.pitch)[:, None] * kin.pitch_dot[:, None] * X
    p_mech = drag * kin.x_dot + 2 * np.sum(fz[:, :4] * z_dot_k, axis=1)
    work = np.trapezoid(p_mech + joule - p_scm, t)
    assert energy[-1] > 0 and np.trapezoid(joule, t) > 0
    assert abs(work + energy[-1] - energy[0]) < 1e-3 * np.trapezoid(joule, t)
    if ramp:   # the source term matters at this tolerance
        assert abs(np.trapezoid(p_scm, t)) > 0.05 * np.trapezoid(joule, t)
    else:
        np.testing.assert_array_equal(p_scm, 0.0)


def _logged_coupled_run(t_end, period, source=None):
    # on the coils the run can reach (coils_reached: the same run to the bit, and the energy
    # outputs the same: the coils beyond carry no current)
    diagram, h = build_coupled_diagram(CFG, V, MMF, scm_current_source=source,
                                       n_coils=coils_reached(CFG, V, t_end))
    builder = DiagramBuilder()
    sys = builder.AddSystem(diagram)
    logs = [LogVectorOutput(sys.GetOutputPort(n), builder, publish_period=period)
            for n in ("vehicle_state", "scm_forces", "drag", "joule_power", "magnetic_energy",
                      "scm_power")]
    root = builder.Build()
    sim = Simulator(root)
    ctx = sim.get_mutable_context()
    h.initialize(ctx, Z, pitch0=1e-3, start="zero")
    h.plant.SetVelocities(h.plant.GetMyMutableContextFromRoot(ctx), [V, z_paper(0.05), 0.0])
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    sim.AdvanceTo(t_end)
    out = [log.FindLog(ctx) for log in logs]
    return (out[0].sample_times(), *(o.data().T for o in out[:2]),
            *(o.data()[0] for o in out[2:]))


def _held_vehicle(coils, x0, z, v, source=None):
    """Diagram of ``coils`` fed by a vehicle held at height z, pitch 0, moving at speed v
    (``source``: a system feeding the ``scm_currents`` input; default unconnected)."""
    builder = DiagramBuilder()
    c = np.zeros((6, 1))
    c[0, 0] = 1.0
    y0 = paper_state(3, z, x_dot=v)
    src = builder.AddSystem(AffineSystem(np.zeros((1, 1)), np.zeros((1, 0)), [v], c,
                                         np.zeros((6, 0)), y0))
    sys = builder.AddSystem(coils)
    builder.Connect(src.get_output_port(), sys.get_input_port(0))
    if source is not None:
        builder.AddSystem(source)
        builder.Connect(source.get_output_port(0), sys.GetInputPort("scm_currents"))
    logs = [LogVectorOutput(sys.GetOutputPort(n), builder, publish_period=1e9)
            for n in ("scm_forces", "drag", "joule_power")]
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    src.GetMyMutableContextFromRoot(ctx).SetContinuousState([x0])
    return diagram, ctx, sys, logs


@pytest.mark.slow
def test_converges_to_steady_state_tables():
    """Vehicle held at z = 40 mm, zero start: after 12 tau the mean forces over one pitch match
    force_tables.steady_forces within 0.1 % (fz per SCM, total drag, Joule loss; brief: 1 %)."""
    coils = CoilCurrentSystem(CFG, MMF, 3)
    diagram, ctx, sys, logs = _held_vehicle(coils, 0.0, Z, V)
    sim = Simulator(diagram, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-7)
    t_settle = 12 * coils.model.par.tau
    sim.AdvanceTo(t_settle)
    period, n = CFG.ground.pitch / V, 45
    samples = []
    for t in t_settle + period * np.arange(n) / n:
        sim.AdvanceTo(t)
        samples.append(np.concatenate([sys.GetOutputPort(p).Eval(sys.GetMyContextFromRoot(ctx))
                                       for p in ("scm_forces", "drag", "joule_power")]))
    mean = np.mean(samples, axis=0)
    ref = steady_forces(CFG, V, Z)
    I2 = (MMF * KA) ** 2
    fz_ref = I2 * ref["fz"][0].mean(axis=-1)
    drag_ref = 2 * I2 * ref["fx"][0].mean(axis=-1).sum()
    np.testing.assert_allclose(mean[:4], fz_ref, rtol=1e-3)   # measured 1e-4
    np.testing.assert_allclose(mean[4:8], fz_ref, rtol=1e-3)
    np.testing.assert_allclose(mean[8], drag_ref, rtol=1e-3)
    np.testing.assert_allclose(mean[9], 2 * I2 * ref["joule"][0], rtol=1e-3)
    assert fz_ref.max() < 0 and drag_ref < 0


def test_steady_currents_are_periodic(system):
    """The steady start is the periodic state: after the vehicle advances one pitch, every coil
    carries what its rear neighbour carried (vehicle held at 40 mm)."""
    m = system.model
    coils = CoilCurrentSystem(CFG, MMF, 3)
    diagram, ctx, sys, _ = _held_vehicle(coils, 0.0, Z, V)
    i0 = steady_currents(m, CFG, V, Z)
    sys.GetMyMutableContextFromRoot(ctx).SetContinuousState(i0)
    sim = Simulator(diagram, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-8)
    sim.AdvanceTo(CFG.ground.pitch / V)
    i1 = sys.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    np.testing.assert_allclose(i1[1:], i0[:-1], rtol=0, atol=2e-3 * np.abs(i0).max())


def test_motional_switch(system):
    """motional=False drops exactly the -dM/dz z_dot I / L term; equal when z_dot_k = 0."""
    paper = CoilCurrentSystem(CFG, MMF, 3, motional=False)
    m = system.model
    rng = np.random.default_rng(4)
    i = rng.normal(size=m.line.n_coils)
    still = paper_state(3, Z, 2e-3, x=7.3, x_dot=V)
    np.testing.assert_array_equal(paper.evaluate(still, i).rate, system.evaluate(still, i).rate)
    heave = paper_state(3, Z, 2e-3, x=7.3, x_dot=V, z_dot=0.05, pitch_dot=0.01)
    e_full, e_paper = system.evaluate(heave, i), paper.evaluate(heave, i)
    diff = e_full.rate - e_paper.rate
    assert np.abs(diff).max() > 1e-3 * np.abs(e_full.rate).max()
    # expected: -sum_k w dM_jk/dz z_dot_k I_k / L over the SCMs' windows (taper weight w)
    c, s = np.cos(2e-3), np.sin(2e-3)
    X = m.scm_x
    xk, zk = 7.3 + c * X, Z - s * X
    expect = np.zeros(m.line.n_coils)
    for k in range(m.n_scm):
        dx = xk[k] - m.line.positions()
        near = (dx < m.cut) & (dx > m.cut - m.n_slots * m.par.pitch)   # the SCM's window
        _, _, _, dMz = coupling(m.par, dx[near], zk[k])
        w = system.table.taper(dx[near])
        expect[near] -= w * dMz * (0.05 - c * 0.01 * X[k]) * m.scm_current[k] / (m.par.L * KA)
    np.testing.assert_allclose(diff, expect, rtol=0, atol=1e-5 * np.abs(expect).max())


def test_null_flux_zero_force(system):
    """On the null plane (z = 0, pitch 0) idle coils stay idle: no EMF, no force; the steady
    currents there vanish."""
    m = system.model
    state = paper_state(3, 0.0, x=5.0, x_dot=V)
    e = system.evaluate(state, np.zeros(m.line.n_coils))
    assert np.abs(e.rate).max() == pytest.approx(0.0, abs=1e-12)
    i_ss = steady_currents(m, CFG, V, 0.0, 0.0, 5.0)
    assert np.abs(i_ss).max() < 1e-12
    e = system.evaluate(state, i_ss)
    assert np.abs(e.fz).max() < 1e-6 and np.abs(e.fx).max() < 1e-6
    # away from the null plane the same state levitates
    assert system.evaluate(paper_state(3, Z, x=5.0, x_dot=V),
                           steady_currents(m, CFG, V, Z, 0.0, 5.0)).fz.sum() < -1e3


def test_diagram_outputs_consistent():
    diagram, h = build_coupled_diagram(CFG, V, MMF)
    ctx = diagram.CreateDefaultContext()
    h.initialize(ctx, Z, pitch0=1e-3)
    fz = diagram.GetOutputPort("scm_forces").Eval(ctx)
    np.testing.assert_array_equal(fz[:4], fz[4:])
    pc = h.plant.GetMyContextFromRoot(ctx)
    kin = paper_kinematics(h.plant.GetPositionsAndVelocities(pc), 3)
    gf = h.coils.GetOutputPort("generalized_force").Eval(h.coils.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(gf, generalized_force_from_scm(fz[:4], kin, CFG.vehicle.scm_x, 3),
                               rtol=1e-12)
    # steady start: total lift close to the weight at 40 mm (calibrated reference vehicle)
    assert -fz.sum() == pytest.approx(CFG.vehicle.mass * CFG.vehicle.gravity, rel=0.2)
    i = h.coils.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    par = h.coils.model.par
    assert diagram.GetOutputPort("joule_power").Eval(ctx)[0] == pytest.approx(
        2 * par.R * np.sum((KA * i) ** 2))
    assert diagram.GetOutputPort("magnetic_energy").Eval(ctx)[0] == pytest.approx(
        par.L * np.sum((KA * i) ** 2))
    assert pitch_paper(h.plant.GetPositions(pc)[2]) == pytest.approx(1e-3)


def test_line_ends():
    """A window running off the end of the line sees only the coils there are: the same rates
    and forces as a longer line whose extra coils carry no current."""
    short = CoilCurrentSystem(CFG.replace(ground={"track_length": 20.0}), MMF, 3)
    long = CoilCurrentSystem(CFG.replace(ground={"track_length": 40.0}), MMF, 3)
    n = short.model.line.n_coils
    rng = np.random.default_rng(5)
    i_long = np.zeros(long.model.line.n_coils)
    i_long[:n] = rng.normal(size=n)
    for x in (17.0, 18.5, 19.5):
        state = paper_state(3, Z, 1e-3, x=x, x_dot=V, z_dot=0.02)
        e_s, e_l = short.evaluate(state, i_long[:n]), long.evaluate(state, i_long)
        np.testing.assert_allclose(e_s.rate, e_l.rate[:n], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(e_s.fz, e_l.fz, rtol=1e-12)
    far = short.evaluate(paper_state(3, Z, x=40.0, x_dot=V), i_long[:n])
    np.testing.assert_array_equal(far.fz, 0.0)
    np.testing.assert_allclose(far.rate, -i_long[:n] / short.model.par.tau)


def test_dof6_matches_dof3():
    """The 6-DOF body (guide-wheel bushings) follows the same heave and pitch as the 3-DOF one
    under the symmetric coupled forces."""
    result = []
    for dof in (3, 6):
        diagram, h = build_coupled_diagram(CFG, V, MMF, dof=dof)
        sim = Simulator(diagram)
        h.initialize(sim.get_mutable_context(), Z, 1e-3)
        sim.get_mutable_integrator().set_target_accuracy(1e-7)
        sim.AdvanceTo(0.03)
        kin = paper_kinematics(diagram.GetOutputPort("vehicle_state").Eval(sim.get_context()), dof)
        result.append([float(kin.z), float(kin.pitch), float(kin.x)])
    np.testing.assert_allclose(result[1], result[0], rtol=1e-7, atol=1e-10)


def test_fast_path_matches_the_reference_circuit_equations(system):
    """The hand-regrouped evaluation equals circuit.py's equations over the whole line:
    e = -(dM/dx x_dot_k + dM/dz z_dot_k) I_k, di/dt = (e - R i)/L, F_k = I_k sum_j i_j dM_jk."""
    from maglev_drake.em.circuit import coil_emf, current_rate, scm_forces
    from maglev_drake.em.coupled_model import scm_motion

    m, par = system.model, system.model.par
    rng = np.random.default_rng(7)
    x, z, pitch, zd, pd = 20.0, 0.038, -2e-3, 0.05, 0.02
    state = paper_state(3, z, pitch, x, V, zd, pd)
    i_ka = rng.normal(size=m.line.n_coils) * 5.0
    fast = system.evaluate(state, i_ka)
    xk, zk, xdk, zdk = scm_motion(m, x, z, pitch, V, zd, pd)
    _, dMx, _, dMz = coupling(par, xk[None, :] - m.line.positions()[:, None], zk[None, :])
    emf = coil_emf(dMx, dMz, m.scm_current, xdk, zdk)
    rate = current_rate(KA * i_ka, emf, par.R, par.L) / KA
    fz = scm_forces(KA * i_ka, m.scm_current, dMz)
    fx = scm_forces(KA * i_ka, m.scm_current, dMx)
    # the fast path keeps coils within reach + 1 m, tapered over its last 0.5 m, and tabulates
    # the closed form (~1e-7 of the peak): what it leaves out is the coupling's far tail,
    # measured 1.5e-4 of the peak force and 6e-5 of the peak rate
    scale_f, scale_r = np.abs(fz).max(), np.abs(rate).max()
    np.testing.assert_allclose(fast.fz, fz, rtol=0, atol=5e-4 * scale_f)
    np.testing.assert_allclose(fast.fx, fx, rtol=0, atol=5e-4 * scale_f)
    np.testing.assert_allclose(fast.rate, rate, rtol=0, atol=5e-4 * scale_r)
