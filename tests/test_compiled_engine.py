"""The compiled engine against the Drake diagram, its moving coil window against the whole line,
the endless line against the 200 m line (dynamics/compiled_engine.py, studies/engine_run.py).

The engine claims the same equations, tableau and steps as the Drake run, so the records must
agree to round-off: body states to 1e-9 m and rad (the issue's bound; measured ~1e-15 over 1 s),
forces, drag, Joule power and magnetic energy to 1e-9 of their largest value (the window holds
the coils in reach, the retired coils' energy decays in closed form: the same sums).
"""

import numpy as np
import pytest

from conftest import run_cli
from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.scenarios import Quench, random_offsets, line_coils
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.studies.run_settings import run_cost
from maglev_drake.vehicle_model import describe

CFG = load_config()
BODY = ("z", "pitch", "x", "v", "z_dot", "pitch_dot")
COILS = ("fz_scm", "drag", "joule_power", "magnetic_energy", "wheel_force")


def _scenario(name):
    if name == "quench":
        return {"quench": Quench(2, 0.3, 0.2)}
    if name == "offsets":
        return {"offsets": 1e-3 * random_offsets(1.0, 3, line_coils(CFG)[1])}
    if name == "damping":
        return {"damping": 500.0}
    return {}


def _pair(cfg, duration, drive, scenario, z0_mm=40.0):
    profile = SpeedProfile.parse("p", "0:10,1:12.5", cfg) if drive == "profile" else None
    runs = []
    for engine in ("drake", "compiled"):
        m = describe(cfg, "coupled", 3, v=14.0, profile=profile, engine=engine,
                     **_scenario(scenario))
        runs.append(run_vehicle(m, 310.0, z0_mm, duration))
    return runs


def _assert_same(a, b, body_atol=1e-9, rel=1e-9):
    assert a.status == b.status == "ok", (a.message, b.message)
    da, db = a.dataset, b.dataset
    np.testing.assert_array_equal(da.time, db.time)
    for name in BODY:
        np.testing.assert_allclose(db[name], da[name], rtol=0, atol=body_atol, err_msg=name)
    for name in COILS:
        scale = float(np.abs(da[name]).max()) or 1.0
        np.testing.assert_allclose(db[name], da[name], rtol=0, atol=rel * scale, err_msg=name)
    assert db.attrs["engine"] == "compiled" and da.attrs["engine"] == "drake"


@pytest.mark.parametrize("drive", ["constant", "profile"])
@pytest.mark.parametrize("scenario", ["none", "quench", "offsets", "damping"])
def test_engine_equals_drake_for_every_served_combination(drive, scenario):
    """Every combination the engine serves (RULES: coupled, rigid, 3 DOF; constant speed or a
    profile; quench, coil offsets, skyhook dampers; the landing wheels always) over 1 s."""
    drake, compiled = _pair(CFG, 1.0, drive, scenario)
    _assert_same(drake, compiled)
    if scenario == "damping":
        np.testing.assert_allclose(compiled.dataset.damper_power, drake.dataset.damper_power,
                                   rtol=0, atol=1e-9 * float(drake.dataset.damper_power.max()))
    # 1 s of 5 ms steps in both (over longer runs Drake's accumulated t + h can add a last
    # sliver step of ~1e-13 s: the coupled floor's docstring)
    assert compiled.stats["steps"] == drake.stats["steps"] == 200


@pytest.mark.slow
def test_whole_run_lifts_off_lands_and_balances_energy_as_drake():
    """The reference whole run (20 s profile from rest on the wheels): lift-off, landing and
    every touchdown at the same sample (within one step, the issue's bound: measured equal),
    the energy balance's terms to 1e-9 relative."""
    from maglev_drake.studies.simulate import run_summary

    profile = SpeedProfile.parse("p", "0:0,6:14,14:14,20:0", CFG)
    out = [run_summary(run_vehicle(describe(CFG, "coupled", 3, v=14.0, profile=profile,
                                            engine=e), 310.0, None, 20.0))
           for e in ("drake", "compiled")]
    h = 0.005
    for key in ("liftoff", "landing"):
        assert abs(out[1][key]["t_s"] - out[0][key]["t_s"]) <= h
    assert out[1]["wheels"]["touchdowns"] == out[0]["wheels"]["touchdowns"] > 0
    for k, v in out[0]["energy_balance"].items():
        assert out[1]["energy_balance"][k] == pytest.approx(v, rel=1e-9, abs=1e-9), k


@pytest.mark.slow
def test_window_equals_the_whole_line_over_the_test_line():
    """13 s at 14 m/s (182 m of the 200 m line, 500 coils as Drake state) against the window of
    a few dozen coils, through the growing beat."""
    drake, compiled = _pair(CFG, 13.0, "constant", "none")
    _assert_same(drake, compiled)
    assert compiled.stats["window_coils"] < 60 < 500


def test_endless_line_equals_the_test_line_while_on_it():
    """The endless line is the 200 m line repeated: on the first 150 m the two are the same run
    (bit for bit: the same window, the same coils); past the line's end it goes on."""
    endless = CFG.replace(ground={"endless": True})
    runs = [run_vehicle(describe(c, "coupled", 3, v=14.0, engine="compiled"), 310.0, 40.0, 10.0)
            for c in (CFG, endless)]
    for name in BODY + COILS:
        np.testing.assert_array_equal(runs[1].dataset[name], runs[0].dataset[name])
    long = run_vehicle(describe(endless, "coupled", 3, v=14.0, engine="compiled"), 310.0, 40.0,
                       25.0)
    assert long.status == "ok" and float(long.dataset.x[-1]) > 1.5 * CFG.ground.track_length


def test_endless_offsets_repeat_with_the_line():
    """Coil offsets on the endless line repeat with the line's period: the vertical force of a
    run that has passed the line once sees the same pattern again (the window's offsets are
    offsets[j mod n])."""
    from maglev_drake.dynamics import compiled_engine as ce
    from maglev_drake.em.coupled_model import coupled_model

    n = line_coils(CFG)[1]
    off = 1e-3 * random_offsets(1.0, 5, n)
    model = coupled_model(CFG, 310.0, coil_offsets=off)
    d = ce.pack(CFG, model, endless=True)
    wgeo, woff = d.geo.copy(), np.zeros(int(d.line[3]))
    ce.place_window(d, n + 7, wgeo, woff)
    np.testing.assert_array_equal(woff, off[7:7 + woff.size])
    assert wgeo[0] == pytest.approx(model.line.x_first + (n + 7) * model.par.pitch)


def test_routes_the_engine_does_not_serve_exit_2(tmp_path):
    """The engine's refusals come from RULES, one line naming the option."""
    r = run_cli("simulate", "--model", "table", "--engine", "compiled", "--duration", "0.1")
    assert r.returncode == 2 and "--engine" in r.stderr and len(r.stderr.splitlines()) == 1
    cfg = tmp_path / "e.toml"
    cfg.write_text("[ground]\nendless = true\n")
    r = run_cli("simulate", "--model", "coupled", "--config", str(cfg), "--duration", "0.1")
    assert r.returncode == 2 and "ground.endless" in r.stderr and "--engine compiled" in r.stderr


def test_cost_grows_with_the_duration_not_its_square():
    """The compiled engine's memory estimate is linear in the duration (the window, not the
    line, is state): a 1000 s run at 10.3 m/s fits 2 GiB, the Drake record would not."""
    small = run_cost(CFG, "coupled", 100.0, 3, 10.3, "compiled")[0]
    large = run_cost(CFG, "coupled", 1000.0, 3, 10.3, "compiled")[0]
    assert large == pytest.approx(10 * small, rel=1e-3)
    assert large < 2 * 2**30 < run_cost(CFG, "coupled", 1000.0, 3, 10.3)[0]
