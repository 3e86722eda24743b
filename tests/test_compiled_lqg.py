"""The LQG controller of ``[control]`` (ideal sensors) on the compiled engine against the Drake
diagram's :class:`LqgSystem` (dynamics/compiled_lqg.py, dynamics/compiled_control.py).

The engine claims the Drake system's law (r = -P(v) (q - q0(v)) - D(v) q_dot, the schedule
interpolated in the measured speed as :class:`GainSchedule`, the skyhook's lag and clips) on
the same tableau and steps, with the Drake route's schedule (the same function and arguments),
so a run's record equals the Drake run's as the skyhook's does (tests/test_compiled_control.py):
body and bogie states to 1e-9 over 1 s (measured ~1e-16), every other variable to 1e-9 of its
largest value, the ``control`` report to 1e-9 relative. Zero gains give the open-loop engine
bit for bit; the packed interpolation equals :meth:`GainSchedule.command` on and off the grid
and clamps below and above it.
"""

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.dynamics import compiled_control as cc
from maglev_drake.dynamics import compiled_lqg as cl
from maglev_drake.dynamics import compiled_suspended as cs
from maglev_drake.dynamics.gain_schedule import GainSchedule
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import describe

from test_compiled_control import _same_control
from test_compiled_engine_suspended import assert_same_record

MMF = 310.0
BASE = load_config()      # the default record rate: the schedule's grid up to 30 m/s
BODIES = {"rigid": {}, "suspended": {"suspension": {"enabled": True, "c_z": 0.0}}}


def _lqg(body="rigid", **keys):
    return BASE.replace(control={"enabled": True, "kind": "lqg", **keys}, **BODIES[body])


def _run(cfg, engine, duration=1.0, z0=40.0):
    return run_vehicle(describe(cfg, "coupled", 3, v=14.0, engine=engine), MMF, z0, duration)


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_engine_equals_drake_over_one_second(body):
    """1 s at 14 m/s (between grid speeds) from 40 mm: the LQG acting (~175 N rigid, ~200 N
    suspended, far from its limit), the same record and report on both engines."""
    cfg = _lqg(body)
    drake, compiled = _run(cfg, "drake"), _run(cfg, "compiled")
    assert_same_record(drake, compiled)
    _same_control(drake, compiled)
    assert compiled.stats["steps"] == drake.stats["steps"]
    rep = compiled.report["control"]
    assert rep["kind"] == "lqg" and rep["where"] == ("scm" if body == "rigid" else "bogie")
    assert rep["schedule"] == drake.report["control"]["schedule"]
    assert rep["peak_force_n"] > 100.0 and rep["mean_power_w"] < 0


def test_engine_equals_drake_saturating():
    """A 40 N limit against a start 5 mm below the trim: both engines clip alike, the applied
    force stays within the limit."""
    cfg = _lqg(force_limit=40.0)
    drake, compiled = _run(cfg, "drake", 0.5, 45.0), _run(cfg, "compiled", 0.5, 45.0)
    assert_same_record(drake, compiled)
    _same_control(drake, compiled)
    assert 0.99 * 40.0 < compiled.report["control"]["peak_force_n"] <= 40.0


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_zero_gains_give_the_open_loop_engine_bit_for_bit(body, monkeypatch):
    """Zero P and D: every command is 0, the actuators stay at 0 and add +-0.0 to the forces,
    so the open-loop compiled record to the bit."""
    from maglev_drake.studies import control_run
    from maglev_drake.studies.stability import lqg_schedule

    s = lqg_schedule(_lqg(body), MMF)
    zero = GainSchedule(s.speeds, 0 * s.P, 0 * s.D, s.q0, s.mmf_kat)
    monkeypatch.setattr(control_run, "control_schedule", lambda cfg, mmf: zero)
    a = _run(BASE.replace(**BODIES[body]), "compiled", 0.5).dataset
    b = _run(_lqg(body), "compiled", 0.5).dataset
    assert set(b.data_vars) - set(a.data_vars) == {"control_power", "control_force_max"}
    for name in a.data_vars:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    assert float(b["control_force_max"].max()) == 0.0


def _schedule(speeds, m, n, seed=1):
    rng = np.random.default_rng(seed)
    ns = len(speeds)
    return GainSchedule(speeds, rng.normal(0, 1e5, (ns, m, n)), rng.normal(0, 1e3, (ns, m, n)),
                        rng.normal(0, 1e-2, (ns, n)), MMF)


SPEEDS = [0.5, 3.0, 10.0, 11.0, 12.0, 13.7, 15.0, 21.0, 24.9, 25.0, 30.0, 45.0]


@pytest.mark.parametrize("grid", [[10.0, 12.0, 15.0, 25.0], [18.0]])
def test_packed_interpolation_equals_the_schedule(grid):
    """At grid speeds, between them, below and above the grid (clamped) and on a one-speed
    grid: the packed weights are GainSchedule's exactly, the command its to round-off."""
    m = len(BASE.vehicle.scm_x)
    sched = _schedule(grid, m, 2)
    c = cc.pack(_lqg(), cs.rigid(), sched)
    assert c.size == cl.HEADER + len(grid) * (1 + 2 * 2 * m + 2)
    rng = np.random.default_rng(2)
    for v in SPEEDS:
        assert tuple(cl.weights(c[cl.HEADER:cl.HEADER + len(grid)], v)) == sched.weights(v)
        q, qd = rng.normal(0, 1e-2, 2), rng.normal(0, 1e-1, 2)
        r = np.empty(m)
        cl.command(c, v, q, qd, r, 0)
        np.testing.assert_allclose(r, sched.command(v, q, qd), rtol=1e-13, atol=1e-9)


def test_rigid_coordinates_are_the_drake_systems():
    """The rigid body's command at a Drake-axes state equals LqgSystem.command (paper axes:
    z = -z_d, pitch = -theta_d), the speed from x_dot."""
    from maglev_drake.dynamics.systems.lqg_system import LqgSystem
    from maglev_drake.dynamics.vehicle import paper_state

    cfg = _lqg()
    m = len(cfg.vehicle.scm_x)
    sched = _schedule([10.0, 14.0, 20.0], m, 2)
    system, c = LqgSystem(cfg, sched), cc.pack(cfg, cs.rigid(), sched)
    for v in (9.0, 13.0, 17.5, 22.0):
        state = paper_state(3, 0.041, -2e-3, x_dot=v, z_dot=0.02, pitch_dot=-0.01)
        r = np.full(m + 3, np.nan)
        cl.scm_command(c, np.asarray(state, float), r, 3)
        np.testing.assert_allclose(r[3:], system.command(state), rtol=1e-13, atol=1e-9)


def test_pack_refuses_a_missing_or_misshapen_schedule():
    with pytest.raises(ValueError, match="gain schedule"):
        cc.pack(_lqg(), cs.rigid())
    with pytest.raises(ValueError, match="gains are"):
        cc.pack(_lqg(), cs.rigid(), _schedule([10.0, 12.0], 2, 3))


@pytest.mark.parametrize("route", ["simulate", "sweep", "montecarlo"])
def test_lqg_with_ideal_sensors_is_served_on_the_compiled_engine(route):
    """The time routes serve the LQG on the compiled engine as the skyhook; simulated sensors
    stay Drake systems (control.sensors)."""
    assert describe(_lqg(), engine="compiled").require(route)
    with pytest.raises(ConfigError, match=r"^invalid value control\.sensors"):
        describe(_lqg(sensors="simulated"), engine="compiled").require(route)
