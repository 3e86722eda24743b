"""The design's time-domain verification on either engine (studies/free_vibration.py,
studies/optimize.py ``verify``/``verify_best``, ``design --engine``, ``design --vary --verify``).

Oracle: the Drake diagram's free vibration and periodic orbit. Both engines start from the one
kicked reduced state of the Floquet orbit (:func:`kicked_orbit`) and integrate the same
equations with the same RK5 tableau and steps T / N, so the once-per-period samples agree to
round-off: measured 1.5e-11 of the motion's amplitude at 14 m/s (the step times k T sum
differently, and the window adds its coils in another order). The engine's own shooting
(:func:`engine_orbit`, the default start on the compiled engine) finds the Drake orbit to
1.6e-9 finite-difference steps, and its fit agrees to 2e-11. Tolerance 1e-9 of the amplitude
for the samples and 1e-8 for the fitted f and sigma (the matrix pencil's SVD amplifies a
sample's round-off by ~10): far below any physics (a sigma error of 1e-8 1/s), far above
round-off. With ``[control]`` (skyhook or LQG, rigid SCM or suspended bogie actuators) the
reduced state's last entries are the controller's states on both engines: the compiled period
map equals the Drake one to 1e-9 (measured 2.3e-11), the free vibration as above.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from maglev_drake.config import ConfigError
from maglev_drake.studies.floquet import floquet_modes
from maglev_drake.studies.free_vibration import free_vibration
from maglev_drake.studies.suspension_checks import (suspended_floquet_modes,
                                                    suspended_free_vibration)

from conftest import run_cli

V, MMF = 14.0, 310.0


def _same_run(drake, compiled):
    assert compiled.engine == "compiled" and drake.engine == "drake"
    assert compiled.to_dict()["engine"] == "compiled"
    assert len(compiled.t) == len(drake.t) > 100
    amp = np.abs(drake.dz).max()
    assert amp > 5e-5                       # the kick (0.1 mm) and its motion are there
    np.testing.assert_allclose(compiled.dz, drake.dz, rtol=0, atol=1e-9 * amp)
    np.testing.assert_allclose(compiled.dpitch, drake.dpitch, rtol=0,
                               atol=1e-9 * np.abs(drake.dpitch).max())
    assert len(compiled.modes) == len(drake.modes) == 2
    for a, b in zip(compiled.modes, drake.modes):
        assert a["f_hz"] == pytest.approx(b["f_hz"], rel=1e-8)
        assert a["sigma_per_s"] == pytest.approx(b["sigma_per_s"], rel=1e-8, abs=1e-8)


def _same_orbit(drake_fl, engine_fl):
    """The engine's shooting lands on the Drake diagram's orbit: the same map to round-off and
    the same Newton iterations from the same guess (measured 1.6e-9 finite-difference steps;
    tolerance 1e-6 of them, the shooting's own tolerance is 1e-2)."""
    pmap = drake_fl.period_map
    assert engine_fl.modes == [] and engine_fl.period_map is not None
    np.testing.assert_allclose(engine_fl.orbit / pmap.fd_step, drake_fl.orbit / pmap.fd_step,
                               rtol=0, atol=1e-6)


def _same_modes(a, b):
    for x, y in zip(a.modes, b.modes, strict=True):
        assert x["f_hz"] == pytest.approx(y["f_hz"], rel=1e-8)
        assert x["sigma_per_s"] == pytest.approx(y["sigma_per_s"], rel=1e-8, abs=1e-8)


@pytest.mark.slow
def test_compiled_free_vibration_equals_drake_rigid(ref_cfg):
    fl = floquet_modes(ref_cfg, V, MMF)
    runs = [free_vibration(ref_cfg, V, MMF, duration=4.0, floquet=fl, engine=e)
            for e in ("drake", "compiled")]
    _same_run(*runs)
    # and the fit is the Floquet mode's (the physics both engines integrate): sigma within 5 %
    worst = max(fl.modes, key=lambda m: m["sigma_per_s"])
    fitted = max(runs[1].modes, key=lambda m: m["sigma_per_s"])
    assert fitted["sigma_per_s"] == pytest.approx(worst["sigma_per_s"], rel=0.05)
    # the whole check on the engine (its own shooting: the default of design --engine compiled)
    alone = free_vibration(ref_cfg, V, MMF, duration=4.0, engine="compiled")
    _same_orbit(fl, alone.floquet)
    _same_modes(alone, runs[0])


@pytest.mark.slow
def test_compiled_free_vibration_equals_drake_suspended(ref_cfg):
    cfg = ref_cfg.replace(suspension={"enabled": True})
    fl = suspended_floquet_modes(cfg, V, MMF)
    runs = [suspended_free_vibration(cfg, V, MMF, duration=5.5, floquet=fl, engine=e)
            for e in ("drake", "compiled")]
    _same_run(*runs)
    alone = suspended_free_vibration(cfg, V, MMF, duration=5.5, engine="compiled")
    _same_orbit(fl, alone.floquet)
    _same_modes(alone, runs[0])


def test_an_unknown_engine_is_refused_before_any_work(ref_cfg):
    with pytest.raises(ConfigError, match="engine"):
        free_vibration(ref_cfg, V, MMF, engine="fast")


def test_map_verify_needs_a_duration(tmp_path):
    r = run_cli("design", "--vary", "ground.time_constant=0.02:0.03:2", "--verify",
                "--verify-duration", "0", "--out", tmp_path / "m")
    assert r.returncode == 2 and "--verify" in r.stderr and len(r.stderr.splitlines()) == 1


@pytest.mark.slow
def test_map_verifies_its_best_point_on_the_compiled_engine(tmp_path):
    """``design --vary ... --verify``: the best point's free vibration (compiled, default)
    against the moving-frame prediction; the JSON and design_map.json say which engine."""
    out = tmp_path / "m"
    r = run_cli("design", "--vary", "ground.time_constant=0.0256:0.0256:1", "--v", "14",
                "--verify", "--verify-duration", "4", "--workers", "1", "--out", out, "--json")
    assert r.returncode == 0, r.stderr
    ver = json.loads(r.stdout)["verification"]
    assert ver["done"] and ver["engine"] == "compiled" and ver["v_mps"] == 14.0
    assert ver["values"] == {"ground.time_constant": 0.0256}
    assert len(ver["modes"]) == 2 and ver["agrees"], ver
    assert json.loads((out / "design_map.json").read_text())["verification"] == ver


# ------------------------------------------------------------------ with [control]

BODY = {"rigid": {}, "suspended": {"suspension": {"enabled": True, "c_z": 0.0}}}


def _controlled(ref_cfg, kind, body):
    """The skyhook or LQG of [control] on the rigid body's SCMs or (``suspension.c_z = 0``, the
    active suspension) between the suspended vehicle's bogies and body."""
    return ref_cfg.replace(control={"enabled": True, "kind": kind}, **BODY[body])


def _shooting_start(cfg, body):
    """(Drake period map, reduced state) the check's shooting starts from."""
    from maglev_drake.studies.floquet import PeriodMap, start_guess
    from maglev_drake.studies.suspension_checks import shooting_start

    if body == "suspended":
        return shooting_start(cfg, V, MMF)
    pmap = PeriodMap(cfg, V, MMF)
    return pmap, pmap.initial_guess(*start_guess(cfg, V, MMF, 3))


@pytest.mark.parametrize("body", ["rigid", "suspended"])
@pytest.mark.parametrize("kind", ["skyhook", "lqg"])
def test_compiled_period_map_carries_the_actuator_states(ref_cfg, kind, body):
    """The compiled period map equals the Drake one on a reduced state off the orbit with
    distinct actuator forces (the last n_control entries: one per SCM or bogie, the Drake
    controller's order; measured <= 2.3e-11 of max(|S(X(T))|, its FD step)); the forces taken in
    reversed order give another map (the order is checked, not assumed)."""
    from maglev_drake.studies.free_vibration import CompiledPeriodMap

    pmap, s = _shooting_start(_controlled(ref_cfg, kind, body), body)
    nc = pmap.n_control
    assert nc == (4 if body == "rigid" else 2)
    rng = np.random.default_rng(1)
    s = s + 100.0 * pmap.fd_step * rng.standard_normal(pmap.size)
    s[-nc:] = 200.0 * rng.standard_normal(nc)
    cmap = CompiledPeriodMap(pmap)
    drake, compiled = pmap(s), cmap(s)
    scale = np.maximum(np.abs(drake), pmap.fd_step)
    assert np.max(np.abs(compiled - drake) / scale) <= 1e-9
    assert np.max(np.abs(compiled[-nc:] - drake[-nc:]) / np.abs(drake[-nc:])) <= 1e-9
    flipped = s.copy()
    flipped[-nc:] = s[-nc:][::-1]
    assert np.max(np.abs(cmap(flipped) - drake) / scale) > 1e-3


@pytest.mark.parametrize("body", ["rigid", "suspended"])
@pytest.mark.parametrize("kind", ["skyhook", "lqg"])
def test_controlled_free_vibration_equals_drake(ref_cfg, kind, body):
    """The controlled check on the compiled engine (its own shooting with the actuator states,
    ``design --engine compiled``'s default) and the Drake diagram's free vibration from that
    orbit: the same samples (1e-9 of the amplitude; measured ~1e-11) and fitted f and sigma
    (1e-8; measured <= 4e-10), both modes decaying. The rigid vehicle's engine orbit is the Drake
    shooting's (same guess, same Newton iterations)."""
    from maglev_drake.studies.floquet import periodic_orbit
    from maglev_drake.studies.free_vibration import engine_orbit

    cfg = _controlled(ref_cfg, kind, body)
    pmap, guess = _shooting_start(cfg, body)
    fl = engine_orbit(pmap, guess)
    fv = free_vibration if body == "rigid" else suspended_free_vibration
    duration = 4.0 if body == "rigid" else 5.5
    runs = [fv(cfg, V, MMF, duration=duration, floquet=fl, engine=e) for e in ("drake", "compiled")]
    _same_run(*runs)
    assert all(m["sigma_per_s"] < -0.5 for m in runs[1].modes)
    if body == "rigid":
        orbit, _, _ = periodic_orbit(pmap, guess, fl.monodromy)
        np.testing.assert_allclose(fl.orbit / pmap.fd_step, orbit / pmap.fd_step, rtol=0,
                                   atol=1e-6)


def test_design_serves_the_compiled_check_of_a_controlled_vehicle(tmp_path):
    """``design --engine compiled`` with [control] is served (it was refused while the compiled
    free vibration carried no actuator states): no refusal, the budget's estimate on the
    engine."""
    from maglev_drake.config import load_config
    from maglev_drake.vehicle_model import describe

    for kind in ("skyhook", "lqg"):
        cfg = load_config().replace(control={"enabled": True, "kind": kind})
        assert describe(cfg, engine="compiled").require("design")
    path = tmp_path / "c.toml"
    path.write_text("[control]\nenabled = true\n")
    r = run_cli("design", "--config", path, "--vary", "ground.time_constant=0.02:0.03:2",
                "--verify", "--verify-duration", "0", "--engine", "compiled", "--out",
                tmp_path / "m")
    assert r.returncode == 2 and "--verify" in r.stderr and "--engine" not in r.stderr
