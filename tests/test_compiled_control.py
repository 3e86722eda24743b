"""The skyhook controller of ``[control]`` on the compiled engine against the Drake diagram
(the LQG's: tests/test_compiled_lqg.py),
and the closed loop in ``sweep`` and ``design`` (dynamics/compiled_control.py, issues 23 and 26).

The engine claims the Drake systems' equations (``ControlSystem`` on the rigid body's SCMs,
``BogieControlSystem`` between the suspended vehicle's bogies and body: one lag, the command
and the output clipped), their tableau and steps, so a run's record equals the Drake run's as
the open-loop engine's does (tests/test_compiled_engine_suspended.py): body and bogie states to
1e-9 (m, rad, m/s, rad/s: the issue's bound; measured ~1e-15 over 1 s), every other variable,
the actuators' power and peak force among them, to 1e-9 of its largest value. Independent of
the Drake route: a zero-gain controller never moves its states off zero, so the body's
arithmetic is the open-loop engine's bit for bit; a saturated actuator never applies more than
its limit. ``sweep`` runs the closed loop on either engine with the same metrics; ``design``
evaluates the moving-frame closed loop of ``stability``.
"""

from dataclasses import replace

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import combinations, describe, scenario_of

from test_compiled_engine_suspended import assert_same_record

STEP_RATE = {"numerics": {"sample_rate": 200.0}}     # one record sample per 5 ms step
BASE = load_config().replace(**STEP_RATE)
MMF = 310.0
BODIES = {"rigid": {}, "suspended": {"suspension": {"enabled": True}}}


def _ctrl(body, **keys):
    return BASE.replace(control={"enabled": True, **keys}, **BODIES[body])


def _pair(cfg, duration, profile=None, z0=40.0):
    """The Drake and the compiled run of ``cfg``'s vehicle at 14 m/s (or on ``profile``)."""
    p = None if profile is None else SpeedProfile.parse("p", profile, cfg)
    return [run_vehicle(describe(cfg, "coupled", 3, v=14.0, profile=p, engine=e), MMF,
                        None if p else z0, duration) for e in ("drake", "compiled")]


def _same_control(drake, compiled):
    """The ``control`` reports agree (1e-9 relative: sums of the same samples)."""
    a, b = drake.report["control"], compiled.report["control"]
    assert a.keys() == b.keys()
    for k, v in a.items():
        assert b[k] == (pytest.approx(v, rel=1e-9, abs=1e-9) if isinstance(v, float) else v), k


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_engine_equals_drake_over_one_second_at_constant_speed(body):
    """1 s at 14 m/s from 40 mm (the controller acting, ~170 N, far from its 3 kN limit)."""
    drake, compiled = _pair(_ctrl(body), 1.0)
    assert_same_record(drake, compiled)
    _same_control(drake, compiled)
    assert compiled.stats["steps"] == drake.stats["steps"] == 200
    assert compiled.report["control"]["where"] == ("scm" if body == "rigid" else "bogie")
    assert compiled.report["control"]["peak_force_n"] > 100.0     # it acted
    assert compiled.report["control"]["mean_power_w"] < 0         # a damper absorbs


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_engine_equals_drake_saturating_on_a_profile_from_rest(body):
    """From rest on the landing wheels to 5 m/s in 1 s with a 20 N limit (the unlimited
    command peaks near 105 N there): both engines saturate alike, and the applied force, what
    the record and ``peak_force_n`` report, stays within the limit while the actuator's state
    reaches it."""
    limit = 20.0
    drake, compiled = _pair(_ctrl(body, force_limit=limit), 1.0, profile="0:0,1:5")
    assert_same_record(drake, compiled)
    _same_control(drake, compiled)
    rep = compiled.report["control"]
    assert 0.99 * limit < rep["peak_force_n"] <= limit == rep["force_limit_n"]
    assert float(compiled.dataset["control_force_max"].max()) <= limit


@pytest.mark.parametrize("body", ["rigid", "suspended"])
def test_zero_gains_give_the_open_loop_engine_bit_for_bit(body):
    """c_s = c_g = 0: every command is 0, the actuator states stay 0 and add +-0.0 to the
    generalized force, so every variable of the open-loop record is the same to the bit."""
    zero = _ctrl(body, sky_gain=0.0, ground_gain=0.0)
    runs = [run_vehicle(describe(c, "coupled", 3, v=14.0, engine="compiled"), MMF, 40.0, 0.5)
            for c in (BASE.replace(**BODIES[body]), zero)]
    a, b = runs[0].dataset, runs[1].dataset
    assert set(b.data_vars) - set(a.data_vars) == {"control_power", "control_force_max"}
    for name in a.data_vars:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    assert float(np.abs(b["control_force_max"]).max()) == 0.0
    assert runs[1].report["control"]["energy_j"] == 0.0


def _served():
    """Every combination of the capability matrix with the controller on that ``simulate
    --engine compiled`` serves (the declaration decides, not this test)."""
    out = []
    for m in combinations(BASE):
        mc = replace(m, cfg=m.cfg.replace(control={"enabled": True}))
        if m.engine == "compiled" and mc.applies("simulate") and mc.refusal("simulate") is None:
            out.append(mc)
    return out


SERVED = _served()


def test_the_matrix_serves_the_controller_on_the_engine():
    """Both bodies, both drives and the scenarios of the open-loop engine, with the controller;
    the LQG too (tests/test_compiled_lqg.py); simulated sensors stay refused on the engine, in
    one line naming control.sensors."""
    assert {m.body for m in SERVED} == {"rigid", "suspended"}
    assert {m.drive for m in SERVED} == {"constant", "profile"}
    assert {scenario_of(m) for m in SERVED} == {"none", "quench", "offsets", "damping"}
    lqg = BASE.replace(control={"enabled": True, "kind": "lqg"})
    assert describe(lqg, engine="compiled").require("simulate")
    noisy = describe(lqg.replace(control={"sensors": "simulated"}), engine="compiled")
    with pytest.raises(ConfigError, match=r"^invalid value control\.sensors = 'simulated'"):
        noisy.require("simulate")


@pytest.mark.slow     # 14 combinations x 2 engines x 20 steps, ~40 s
@pytest.mark.parametrize("m", SERVED, ids=lambda m: f"{m.body}-{m.drive}-{scenario_of(m)}")
def test_engine_equals_drake_for_every_served_controlled_combination(m):
    from test_compiled_engine_matrix import _run

    drake, compiled = _run(m, "drake"), _run(m, "compiled")
    assert_same_record(drake, compiled)
    _same_control(drake, compiled)


@pytest.mark.slow     # two 1 s cases on each engine, one through the sweep's worker pool
@pytest.mark.parametrize("kind", ["skyhook", "lqg"])
def test_sweep_runs_the_closed_loop_on_both_engines(tmp_path, kind):
    """Two sweep cases with [control], either law: the compiled sweep (its default engine, its
    worker pool) and Drake's cases (in this process) give the same metrics (1e-9 relative: the
    records agree to 1e-9; the spectral peaks are the same bins), and the results say the
    controller was on."""
    from maglev_drake.studies.sweep import Case, run_sweep, run_task

    cfg = _ctrl("rigid", kind=kind)
    ds = run_sweep(cfg, tmp_path / "s", "coupled", z0_mm=[40.0, 45.0], speeds=[14.0],
                   mmfs=[MMF], duration=1.0, workers=1, progress=False)
    assert ds.attrs["engine"] == "compiled"
    assert ds.attrs["control"] == f"{kind}, control.where = auto"
    cases = (Case(40.0, 14.0, MMF), Case(45.0, 14.0, MMF))
    for c, (drake, _) in zip(cases, run_task(None, cfg, "coupled", cases, 1.0, False, "drake")):
        got = ds.sel(z0=c.z0_mm, v=c.v, mmf=c.mmf)
        assert drake["status"] == str(got.status.values) == "ok"
        for k in ("z_mean", "z_amp", "pitch_mean", "pitch_amp", "steps"):
            assert float(got[k]) == pytest.approx(drake[k], rel=1e-9, abs=1e-12), k
    off = run_task(None, BASE, "coupled", cases[:1], 1.0, False, "compiled")[0][0]
    assert off["z_amp"] != pytest.approx(float(ds.z_amp.sel(z0=40.0).item()), rel=1e-3)


def test_design_evaluates_the_closed_loop_of_stability():
    """A design point of the suspended vehicle with the active suspension instead of its
    dampers (suspension.c_z = 0, the bogie actuators of [control]): the map's worst sigma per
    speed and its smallest zeta are those of ``stability`` with the same config at the same
    speeds (the same code: 1e-12), every mode zeta >= 5 % (issue 26), the open loop's not."""
    from maglev_drake.studies import design as de
    from maglev_drake.studies import stability as st

    base = load_config()      # the default record rate: the speeds up to 30 m/s
    ctrl = base.replace(control={"enabled": True})
    speeds, point = [10.0, 30.0], {"suspension.c_z": 0.0}
    ds, _ = de.design_map(ctrl, {"suspension.c_z": [0.0]}, speeds, MMF, de.Constraints())
    assert ds.attrs["control"] == "skyhook, control.where = auto"
    cfg, _ = de.design_config(ctrl, point)
    ref = st.stability_map(cfg, speeds, [MMF]).isel(mmf=0)
    worst = np.nanmax(ref.sigma_per_s.values, axis=1)
    np.testing.assert_allclose(ds.sigma_per_s.isel(**{"suspension.c_z": 0}).values, worst,
                               rtol=1e-12)
    assert float(ds.min_zeta.squeeze()) == pytest.approx(float(np.nanmin(ref.zeta)), rel=1e-12)
    assert float(ds.min_zeta.squeeze()) >= 0.05
    open_loop = de.evaluate_point(base, point, speeds, MMF)
    assert open_loop["min_zeta"] < 0.05


@pytest.mark.slow     # the moving-frame design point and the engine's orbit and free vibration
def test_design_verification_runs_the_closed_loop():
    """The optimiser's time-domain check of a design with [control], on the compiled engine (the
    default): the free vibration of the closed loop (its actuator states loaded with the
    orbit's) decays as the moving-frame closed loop predicts (within its 10 %; measured 0.05 %
    and 0.3 %), where the open loop grows (sigma > 0 at 14 m/s)."""
    from maglev_drake.studies import design as de
    from maglev_drake.studies import optimize as op

    ctrl = load_config().replace(control={"enabled": True})
    rec = de.evaluate_point(ctrl, {}, [14.0], MMF)
    out = op.verify(ctrl, rec, MMF, 20.0)
    assert out["engine"] == "compiled" and out["agrees"], out
    assert all(m["sigma_fitted"] < -3.0 for m in out["modes"])
    assert de.evaluate_point(load_config(), {}, [14.0], MMF)["max_sigma_per_s"] > 0
