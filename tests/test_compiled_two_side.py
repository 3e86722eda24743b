"""The compiled engine of the rigid 6-DOF vehicle between both walls against the Drake diagram
(dynamics/compiled_two_side.py, studies/engine_two_side.py; the suspended one's:
tests/test_compiled_two_side_suspended.py).

The engine claims the two-wall Drake run's equations, tableau and steps, so:

- its body equations equal the MultibodyPlant's with the RpyFloatingJoint (q_dot = N(q) v, the
  gyroscopic term, gravity at the C.G.) at random states and forces to round-off (1e-12 of the
  largest rate; measured ~1e-16), and its kinetic and potential energy the plant's (1e-12): an
  independent oracle, Drake's own multibody algorithms;
- a run equals the Drake run step for step: every one of the 12 body states at every step to
  1e-9 (m, rad, m/s, rad/s: the issue's bound; measured ~1e-15 over 1 s), the records (sampled
  at the step rate) as tests/test_compiled_engine_suspended.py compares them, from a lateral
  start (y0, roll0, yaw0), with guide wheels on and off, with lateral and vertical coil offsets,
  cross-connected or not;
- the record's accelerations are the run's own (the step log's derivative at the step times,
  exactly: the same equations, the guide wheels included);
- its power balance closes at every step of a run: d/dt (kinetic + potential + wheel spring +
  magnetic energy of the window) = -(Joule + drag power + wheel damping) at constant SCM
  currents, from independent numpy kinematics (tolerance below);
- the endless line equals the line while on it (bit for bit: the same window).
"""

import numpy as np
import pytest

from conftest import run_cli
from maglev_drake.config import ConfigError, load_config
from maglev_drake.dynamics import compiled_two_side as ct
from maglev_drake.em.two_side_circuit import rotation
from maglev_drake.studies import engine_two_side, run_loop
from maglev_drake.studies.run_settings import integrator_for
from maglev_drake.studies.scenarios import line_coils, random_offsets
from maglev_drake.studies.simulate import RunOptions, run_vehicle
from maglev_drake.vehicle_model import describe

from test_compiled_engine_suspended import assert_same_record

BASE = load_config().replace(numerics={"sample_rate": 200.0})   # one sample per 5 ms step
CROSS = BASE.replace(ground={"cross_connected": True}, guide_wheels={"enabled": False})
LATERAL0 = (2e-3, 3e-3, 2e-3)      # y0 (m), roll0, yaw0 (rad): a lateral transient


def _offsets(cfg, seed):
    """1 mm rms offsets per coil of both walls (2, n_coils), m."""
    n = line_coils(cfg)[1]
    return 1e-3 * np.stack([random_offsets(1.0, seed, n), random_offsets(1.0, seed + 1, n)])


def _pair(monkeypatch, cfg, lateral0, duration=1.0, **scenario):
    """The Drake and the compiled run of one vehicle, with their step logs' body states."""
    logs, real = [], run_loop.resample

    def spy(m, ran, pidx, *a, **k):
        logs.append(ran.x_log[:, pidx])
        return real(m, ran, pidx, *a, **k)

    monkeypatch.setattr(run_loop, "resample", spy)
    runs = [run_vehicle(describe(cfg, "coupled", 6, v=14.0, engine=e, **scenario), 310.0, 40.0,
                        duration, RunOptions(lateral0=lateral0)) for e in ("drake", "compiled")]
    return runs, logs


def _assert_step_for_step(runs, logs):
    drake, compiled = runs
    steps = drake.stats["steps"]
    assert compiled.stats["steps"] == steps and (steps == 200 or drake.status != "ok")
    assert logs[0].shape == logs[1].shape == (steps + 1, 12)
    assert compiled.message == drake.message      # a stop's SCM, limit and time (1e-6 s)
    np.testing.assert_allclose(logs[1], logs[0], rtol=0, atol=1e-9)
    assert_same_record(drake, compiled)


def test_body_equations_equal_the_multibody_plant():
    from pydrake.systems.framework import DiagramBuilder

    from maglev_drake.dynamics.vehicle import add_vehicle

    cfg = BASE.replace(guide_wheels={"enabled": False})
    plant, _ = add_vehicle(DiagramBuilder(), cfg, 6)
    ctx = plant.CreateDefaultContext()
    port = plant.get_applied_generalized_force_input_port()
    coils, d = engine_two_side.prepare(describe(cfg, "coupled", 6, v=14.0), 310.0, 0.1)
    rng = np.random.default_rng(5)
    for _ in range(5):
        y = np.concatenate([rng.uniform(-0.4, 0.4, 12), np.zeros(int(d.line[4] * d.line[3]))])
        tau = rng.uniform(-3e4, 3e4, 6)
        plant.SetPositionsAndVelocities(ctx, y[:12])
        port.FixValue(ctx, tau)
        ref = plant.EvalTimeDerivatives(ctx).CopyToVector()
        yd = np.empty(12)
        ct.body_rates(d, y, tau, yd)
        np.testing.assert_allclose(yd, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        ke, pe, spring = ct.energies(d, y)
        assert spring == 0.0
        assert ke == pytest.approx(plant.CalcKineticEnergy(ctx), rel=1e-12)
        assert pe == pytest.approx(plant.CalcPotentialEnergy(ctx), rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("cfg, scenario", [
    (BASE, "lateral_offsets"), (CROSS, "none")],
    ids=["wheels-lateral-offsets", "cross-connected-no-wheels"])
def test_engine_equals_drake_step_for_step_from_a_lateral_start(monkeypatch, cfg, scenario):
    """1 s (200 steps of 5 ms in both, or up to the same stop) from (y0, roll0, yaw0): every
    body state at every step, the records at every step time."""
    extra = {"lateral_offsets": {"lateral_offsets": _offsets(cfg, 3),
                                 "offsets": _offsets(cfg, 7)[0]}}.get(scenario, {})
    runs, logs = _pair(monkeypatch, cfg, LATERAL0, **extra)
    _assert_step_for_step(runs, logs)
    assert float(np.abs(runs[0].dataset.y).max()) > 1e-3    # a real lateral motion
    # magnetic guidance alone does not hold this start at 14 m/s: it rolls onto the touchdown
    # height (~0.64 s), so the stopped run's crossing search is compared too
    assert runs[0].status == ("ok" if cfg.guide_wheels.enabled else "touchdown")


@pytest.mark.slow
@pytest.mark.parametrize("cfg, lateral0, scenario", [
    (BASE, (0.0, 0.0, 0.0), "offsets"),
    (BASE.replace(ground={"cross_connected": True}), LATERAL0, "lateral_offsets"),
    (BASE.replace(guide_wheels={"enabled": False}), LATERAL0, "none")],
    ids=["centred-wheels-offsets", "cross-wheels-lateral-offsets", "two-wall-no-wheels"])
def test_engine_equals_drake_step_for_step_slow(monkeypatch, cfg, lateral0, scenario):
    extra = {"offsets": {"offsets": _offsets(cfg, 5)[0]},
             "lateral_offsets": {"lateral_offsets": _offsets(cfg, 9)}}.get(scenario, {})
    runs, logs = _pair(monkeypatch, cfg, lateral0, **extra)
    _assert_step_for_step(runs, logs)


def test_record_accelerations_are_the_runs_own():
    """At the step times the record's state rates (from the coils' and guide wheels'
    generalized force) equal the integrated derivative exactly (the same arithmetic)."""
    cfg = BASE.replace(ground={"cross_connected": True})
    m, ran = engine_two_side.run(describe(cfg, "coupled", 6, v=14.0, engine="compiled"), 310.0,
                                 0.04, 0.0, 14.0, 0.5, integrator_for(cfg, "coupled", 14.0),
                                 LATERAL0)
    _, tau, _ = m.record(ran.t_log, ran.x_log)
    np.testing.assert_array_equal(m.rates(ran.x_log, tau), ran.xd_log)


def _power_residual(d, y, wgeo, woff, wlat):
    """(d/dt E + dissipation, Joule power) at state y (module docstring): dE/dt by a central
    difference along the state's derivative, the dissipation from numpy kinematics."""
    yd, forces, arms, tau = np.empty_like(y), np.empty((8, 3)), np.empty((8, 3)), np.empty(6)
    p_scm = ct.derivative(d, wgeo, woff, wlat, y, yd, forces, arms, tau)
    W = int(d.line[3])
    kind = np.repeat([0, 0, 1][:int(d.line[4])], W)

    def energy(s):
        cur = 1e3 * s[ct.NB:]
        return sum(ct.energies(d, s)) + float(d.half_l[kind] @ (cur * cur))

    eps = 1e-7
    de = (energy(y + eps * yd) - energy(y - eps * yd)) / (2 * eps)
    cur = 1e3 * y[ct.NB:]
    joule = float((2 * d.half_l * d.rl)[kind] @ (cur * cur))
    w = np.array([y[6], -y[7], -y[8]])                        # paper
    v_scm = np.array([y[9], -y[10], -y[11]]) + np.cross(w, arms)
    drag_power = float(forces[:, 0] @ v_scm[:, 0])
    rr = d.wheels @ rotation(y[0], -y[1], -y[2]).T
    dyd = -y[10] + np.cross(w, rr)[:, 1]
    damping = d.wheel_kc[1] * float(dyd @ dyd)
    return de + joule + drag_power + damping - p_scm, joule


def test_power_balance_closes_at_every_step():
    """Cross-connected, guide wheels on, from a lateral start: the residual of the power balance
    is below 1e-6 of the Joule power at every 10th logged step. Measured: at most 2.5e-8 of it,
    the central difference's round-off (E ~ 3e5 J, eps = 1e-7 s: ~1e-8 of the ~5e4 W); the
    coupling taper at the window's cut, whose slope the kernel's EMF and force leave out, is
    below that. The terms it weighs: the wheels' damping up to 5e-2 of the Joule power, the drag
    power 1.6 times it (measured)."""
    cfg = BASE.replace(ground={"cross_connected": True})
    vehicle = describe(cfg, "coupled", 6, v=14.0, engine="compiled")
    coils, d = engine_two_side.prepare(vehicle, 310.0, 1.0)
    body0, i0, base = ct.start(d, coils, 0.04, 0.0, 14.0, LATERAL0)
    er = ct.run(d, body0, i0, base, 0.005, 1.0)
    work = ct.work_arrays(d)
    for q in range(0, er.steps + 1, 10):
        ct.place_window(d, er.base[q], work[6], work[4], work[5])
        res, joule = _power_residual(d, er.x[q].copy(), work[6], work[4], work[5])
        assert abs(res) < 1e-6 * joule, (q, res, joule)


def test_endless_line_equals_the_line_while_on_it():
    """The 6-DOF vehicle on the endless line and on the 200 m line, with lateral coil offsets:
    the same run bit for bit over 2 s (28 m, the same window and coils)."""
    cfg = BASE.replace(ground={"cross_connected": True})
    lat = _offsets(cfg, 11)
    runs = [run_vehicle(describe(c, "coupled", 6, v=14.0, engine="compiled",
                                 lateral_offsets=lat), 310.0, 40.0, 2.0,
                        RunOptions(lateral0=LATERAL0))
            for c in (cfg, cfg.replace(ground={"endless": True}))]
    for name in runs[0].dataset.data_vars:
        np.testing.assert_array_equal(runs[1].dataset[name], runs[0].dataset[name])


def test_both_6dof_bodies_are_served_on_the_engine():
    """The rule is lifted: the rigid and the suspended 6-DOF vehicle run on the engine
    (the suspended one's comparisons: tests/test_compiled_two_side_suspended.py)."""
    susp = BASE.replace(suspension={"enabled": True})
    for cfg in (BASE, susp):
        describe(cfg, "coupled", 6, v=14.0, engine="compiled").require("simulate")


@pytest.mark.slow
def test_cli_simulate_dof6_compiled(tmp_path):
    """``simulate --dof 6 --engine compiled`` from a lateral start exits 0 with the engine named
    in its record, the suspended one too (its bogies in the record)."""
    r = run_cli("simulate", "--model", "coupled", "--dof", "6", "--engine", "compiled", "--v",
                "14", "--mmf", "310", "--z0-mm", "40", "--y0-mm", "2", "--duration", "0.5",
                "--out", tmp_path / "r.nc", "--json")
    assert r.returncode == 0, r.stderr[-800:]
    import xarray as xr

    with xr.open_dataset(tmp_path / "r.nc") as ds:
        assert ds.attrs["engine"] == "compiled" and float(ds.y.max()) > 1e-3
    (tmp_path / "s.toml").write_text("[suspension]\nenabled = true\n")
    r = run_cli("simulate", "--config", tmp_path / "s.toml", "--model", "coupled", "--dof", "6",
                "--engine", "compiled", "--duration", "0.1", "--out", tmp_path / "s.nc")
    assert r.returncode == 0, r.stderr[-800:]
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert ds.attrs["engine"] == "compiled" and "bogie_z" in ds
