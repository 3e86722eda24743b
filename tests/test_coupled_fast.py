"""The coupled model's fast paths: compiled kernel = numpy reference, fast recording = direct
evaluation of the diagram at the sampled states, batched runs = single runs, the closed-form
planar accelerations = the plant."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from scipy.interpolate import CubicHermiteSpline
from test_coupled import CFG, MMF, V, Z, system  # noqa: F401 (fixture)

from maglev_drake.dynamics.builders import build_coupled_diagram
from maglev_drake.dynamics.systems.coil_current_system import CoilCurrentSystem
from maglev_drake.dynamics.planar_body import planar_accelerations
from maglev_drake.dynamics.vehicle import add_vehicle, paper_state
from maglev_drake.studies.batch_simulate import simulate_batch_coupled
from maglev_drake.studies.run_loop import StepLog, build, interpolant, plant_index, record
from maglev_drake.vehicle_model import describe
from maglev_drake.studies.simulate import run_summary, simulate
from maglev_drake.studies.sweep import KILL_SHARE, Case, _tasks


@pytest.mark.parametrize("offsets", [False, True])
def test_compiled_kernel_equals_numpy_reference(offsets):
    """evaluate_fast (numba) = evaluate (numpy) to 1e-12 of each quantity's peak, on random
    states, currents and SCM current inputs, with and without coil offsets (same table, same
    weights: only the summation order differs)."""
    rng = np.random.default_rng(20)
    n = CoilCurrentSystem(CFG, MMF, 3).model.line.n_coils
    sys = CoilCurrentSystem(CFG, MMF, 3,
                            coil_offsets=rng.normal(size=n) * 2e-3 if offsets else None)
    m = sys.model
    for _ in range(10):
        state = paper_state(3, rng.uniform(0.02, 0.07), rng.normal() * 3e-3,
                            rng.uniform(-2, 200), V, rng.normal() * 0.05, rng.normal() * 0.02)
        i = rng.normal(size=n) * 5.0
        u = np.concatenate([m.scm_inputs[:4] * rng.uniform(0.7, 1.3, 4), rng.normal(size=4) * 50])
        a, b = sys.evaluate(state, i, u, fast=False), sys.evaluate(state, i, u, fast=True)
        for k in ("fx", "fz", "x_dot", "z_dot", "rate"):
            ref = np.asarray(getattr(a, k))
            np.testing.assert_allclose(getattr(b, k), ref, rtol=0,
                                       atol=1e-12 * max(np.abs(ref).max(), 1e-300))
        assert b.scm_power == pytest.approx(a.scm_power, rel=1e-12)


def test_compiled_derivative_equals_numpy_reference():
    """The whole diagram's time derivative and the coils' generalized force through the
    compiled 3-DOF path (each computed by its own kernel call) = the same through the numpy
    reference (fast=False), to 1e-12 of each part's peak, at random poses and currents; at a
    height outside the coupling table both take the reference (bitwise equal); a standalone
    system with its scm_currents input left unconnected reads [polarity * MMF, 0]."""
    diagram, h = build_coupled_diagram(CFG, V, MMF)
    ctx = diagram.CreateDefaultContext()
    h.initialize(ctx, Z)
    pc, cc = (s.GetMyMutableContextFromRoot(ctx) for s in (h.plant, h.coils))
    rng = np.random.default_rng(22)
    n = h.coils.model.line.n_coils
    gf = h.coils.GetOutputPort("generalized_force")
    for k in range(6):
        z = 0.5 if k == 5 else rng.uniform(0.02, 0.07)     # k = 5: below the table
        h.plant.SetPositionsAndVelocities(pc, paper_state(
            3, z, rng.normal() * 3e-3, rng.uniform(0, 100), V, rng.normal() * 0.05,
            rng.normal() * 0.02))
        cc.SetContinuousState(rng.normal(size=n) * 5.0)
        got = []
        for fast in (True, False):
            h.coils.fast = fast
            x = ctx.get_continuous_state_vector().CopyToVector()
            ctx.SetContinuousState(x)   # invalidate the caches
            got.append((diagram.EvalTimeDerivatives(ctx).CopyToVector(), gf.Eval(cc).copy()))
        for a, b in zip(*got):
            if k == 5:
                np.testing.assert_array_equal(a, b)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
    lone = CoilCurrentSystem(CFG, MMF, 3)
    lc = lone.CreateDefaultContext()
    lone.get_input_port(0).FixValue(lc, paper_state(3, Z, x_dot=V))
    lc.SetContinuousState(rng.normal(size=n))
    ref = lone.evaluate(paper_state(3, Z, x_dot=V), lc.get_continuous_state_vector().CopyToVector(),
                        lone.model.scm_inputs, fast=False)
    np.testing.assert_allclose(lone.EvalTimeDerivatives(lc).CopyToVector(), ref.rate, rtol=0,
                               atol=1e-12 * np.abs(ref.rate).max())
    np.testing.assert_allclose(lone.GetOutputPort("generalized_force").Eval(lc)[1],
                               -2.0 * ref.fz.sum(), rtol=1e-12)


def test_planar_accelerations_equal_the_plant():
    """The closed-form 3-DOF dynamics = the MultibodyPlant's, at random states and forces
    (1e-12 relative: round-off)."""
    plant, _ = add_vehicle(DiagramBuilder(), CFG, 3)
    ctx = plant.CreateDefaultContext()
    port = plant.get_applied_generalized_force_input_port()
    rng = np.random.default_rng(21)
    states = rng.normal(size=(8, 6)) * [1, 0.05, 0.3, 10, 0.1, 0.5]
    taus = rng.normal(size=(8, 3)) * [1e3, 3e4, 1e4]
    ref = []
    for s, t in zip(states, taus):
        plant.SetPositionsAndVelocities(ctx, s)
        port.FixValue(ctx, t)
        ref.append(plant.EvalTimeDerivatives(ctx).CopyToVector()[3:])
    got = planar_accelerations(CFG.vehicle, states, taus)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("damping", [0.0, 2e4])
def test_recording_equals_direct_evaluation(damping):
    """The fast record of a coupled run (forces, drag, Joule power and accelerations at every
    sample, from the step log) equals the diagram evaluated at the sampled full state (plant
    state from the run's interpolant, coil currents from a cubic Hermite spline of the logged
    states): 1e-9 of each quantity's peak (the compiled kernel vs the diagram's own call);
    with skyhook dampers also their absorbed power and their share of the accelerations."""
    cfg = CFG
    m = build(describe(cfg, "coupled", 3, v=V, damping=damping), MMF)
    pidx = plant_index(m)
    sim = Simulator(m.diagram)
    ctx = sim.get_mutable_context()
    m.initialize(ctx, Z, 1e-3)
    sim.get_mutable_integrator().set_fixed_step_mode(True)
    sim.get_mutable_integrator().set_maximum_step_size(5e-3)
    log = StepLog(m.diagram)
    sim.set_monitor(lambda c: (log.record(c), EventStatus.Succeeded())[1])
    sim.Initialize()
    sim.AdvanceTo(0.2)
    t_log, x_log, xd_log = log.arrays()
    local = np.arange(len(pidx))
    spline = interpolant(t_log, x_log[:, pidx], xd_log[:, pidx],
                          ((0, 3), (1, 4), (2, 5)))
    t = np.arange(0, 401) / 2000.0
    ds = record(m, spline(t), t, cfg, 3, (t_log, x_log, xd_log))
    full = CubicHermiteSpline(t_log, x_log, xd_log, axis=0)(t[::37])
    full[:, pidx] = spline(t[::37])[:, local]
    names = ("scm_forces", "drag", "joule_power") + (("damper_power",) if damping else ())
    direct = {k: [] for k in names}
    acc = []
    ev = m.diagram.CreateDefaultContext()
    pctx = m.plant.GetMyContextFromRoot(ev)
    for x in full:
        ev.SetContinuousState(x)
        for k in direct:
            direct[k].append(m.diagram.GetOutputPort(k).Eval(ev).copy())
        acc.append(m.plant.EvalTimeDerivatives(pctx).CopyToVector()[3:])
    acc = np.array(acc)
    pairs = (("fz_scm", np.array(direct["scm_forces"])), ("drag", np.array(direct["drag"])[:, 0]),
             ("joule_power", np.array(direct["joule_power"])[:, 0]),
             ("z_ddot", -acc[:, 1]), ("pitch_ddot", -acc[:, 2]))
    if damping:
        pairs += (("damper_power", np.array(direct["damper_power"])[:, 0]),)
    for name, ref in pairs:
        np.testing.assert_allclose(ds[name].values[::37], ref, rtol=0,
                                   atol=1e-9 * np.abs(ref).max(), err_msg=name)


@pytest.mark.slow
def test_batched_coupled_equals_single_runs():
    """N vehicles of different speed, MMF and z(0) in one diagram: per-case status, message and
    the sweep metrics equal the single runs' within 1e-6 relative (they are the same fixed RK5
    steps: measured bitwise); a case touching down at 1.89 s lands on its wheels and goes on,
    its contact the single run's."""
    cases = [(13.0, 300.0, 30.0), (14.0, 310.0, 40.0), (15.0, 320.0, 44.0)]
    batch = simulate_batch_coupled(CFG, *np.array(cases).T, duration=2.5)
    assert batch[0]["wheels"]["touchdowns"] >= 1 and batch[1]["wheels"]["touchdowns"] == 0
    for c, b in zip(cases, batch):
        s = run_summary(simulate(CFG, "coupled", *c, duration=2.5))
        assert (b["status"], b["message"]) == (s["status"], s["message"])
        assert b["wheels"]["contact_intervals"] == s["wheels"]["contact_intervals"]
        for k in ("z_mean", "z_amp", "pitch_mean", "pitch_amp", "z_amp_5s"):
            if k in s:
                assert b[k] == pytest.approx(s[k], rel=1e-6), k
        assert b["batch_size"] == 3
        # each case's own integrator steps, as its single run (an early stop: test_sweep.py)
        assert (b["steps"], b["derivative_evaluations"]) == (s["steps"],
                                                              s["derivative_evaluations"])


def test_coupled_tasks_lose_at_most_a_tenth():
    """The paper's 189 cases on 2 slots: the batches in flight (one per slot) hold at most
    ~1/KILL_SHARE of the cases; every case is in exactly one batch."""
    todo = [Case(float(z), v, m) for z in range(30, 51) for v in (13.0, 14.0, 15.0)
            for m in (300.0, 310.0, 320.0)]
    for slots in (1, 2, 8):
        tasks = _tasks(todo, "coupled", True, slots)
        assert [c for t in tasks for c in t] == todo
        in_flight = slots * max(len(t) for t in tasks)
        assert in_flight <= len(todo) / KILL_SHARE + slots


def test_coupled_step_resolves_the_coil_period(ref_cfg):
    """The fixed step is 5 ms up to p / (4 * 5 ms) = 18 m/s, then a quarter coil period, so that
    every coil passage spans at least four RK5 steps (the Floquet exponents of bench_floquet
    lose their sign at 100 m/s with 5 ms steps)."""
    from maglev_drake.studies.simulate import coupled_step, integrator_for

    p = ref_cfg.ground.pitch
    assert coupled_step(ref_cfg, 14.0) == 0.005
    assert coupled_step(ref_cfg, p / 0.02) == 0.005
    assert coupled_step(ref_cfg, 60.0) == pytest.approx(p / 240.0, rel=1e-15)
    assert coupled_step(ref_cfg, [13.0, 100.0]) == pytest.approx(p / 400.0, rel=1e-15)
    assert integrator_for(ref_cfg, "table", 100.0)[1] == 0.008
    res = simulate(ref_cfg, "coupled", 60.0, 310.0, 40.0, duration=0.05)
    assert res.stats["max_step_s"] == pytest.approx(p / 240.0, rel=1e-15)
    assert res.stats["steps"] >= 0.05 / (p / 240.0) - 1


@pytest.mark.slow
@pytest.mark.parametrize("offsets", [False, True])
def test_cut_coil_line_is_the_same_run(monkeypatch, offsets):
    """simulate() keeps only the coils a run can reach (coils_reached: 76 of 556 for 1 s at
    14 m/s); the coils beyond never carry current, so the run equals the one on the whole line
    bit for bit (record and integrator statistics), with and without coil offsets."""
    from maglev_drake.em import coupled_model as ccs

    n_full = CoilCurrentSystem(CFG, MMF, 3).model.line.n_coils
    assert ccs.coils_reached(CFG, V, 1.0) < n_full / 5
    assert ccs.coils_reached(CFG, V, 100.0) == n_full
    off = np.random.default_rng(23).normal(size=n_full) * 1e-3 if offsets else None
    cut = simulate(CFG, "coupled", V, MMF, 40.0, duration=1.0, coil_offsets=off)
    monkeypatch.setattr(ccs, "coils_reached",
                        lambda cfg, v, duration, margin=0, x_first=None: n_full)
    whole = simulate(CFG, "coupled", V, MMF, 40.0, duration=1.0, coil_offsets=off)
    for name in ("z", "pitch", "z_ddot", "pitch_ddot", "fz_scm", "drag", "joule_power"):
        np.testing.assert_array_equal(cut.dataset[name].values, whole.dataset[name].values,
                                      err_msg=name)
    assert cut.stats["steps"] == whole.stats["steps"]
