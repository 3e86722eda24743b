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
round-off.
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
