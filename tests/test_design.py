"""Design variables, maps and the optimiser (studies/design.py, studies/optimize.py, cli design).

The map's point of the reference layout is the `stability` command's worst sigma (the same
trim and mode solve, so equal to rounding); overlays round-trip through TOML and --config;
a map resumes from its point files; constraints are applied to the records; every new option
refuses bad values with exit 2 and one line.
"""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.cli import main
from maglev_drake.config import ConfigError, load_config
from maglev_drake.studies import design as de


def _json(capsys):
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_map_point_equals_stability_worst_sigma(tmp_path, capsys):
    """Issue 16's check: the 0.54 m point of the spacing map = stability's worst sigma (the
    issue's map is 0.30:1.20:16, whose fifth point this is; the first five here)."""
    assert main(["design", "--vary", "bogie_spacing=0.30:0.54:5", "--v", "10:30:4",
                 "--mmf", "310", "--out", str(tmp_path / "d"), "--json", "--workers", "1"]) == 0
    summ = _json(capsys)
    pt = next(p for p in summ["points"] if p["values"]["bogie_spacing"] == 0.54)
    assert main(["stability", "--v", "10:30:4", "--mmf", "310", "--json"]) == 0
    worst = max(m["sigma_per_s"] for m in _json(capsys)["modes"] if m["levitates"])
    assert_allclose(pt["max_sigma_per_s"], worst, rtol=1e-12)
    # 0.30 m: the SCMs (0.30 m long) would touch: an invalid, infeasible point, not an error
    first = summ["points"][0]
    assert not first["valid"] and first["max_sigma_per_s"] is None
    assert "scm.length" in first["reason"]
    for name in ("design_map.nc", "design_map.csv", "design_map.json", "design_map.png"):
        assert (tmp_path / "d" / name).stat().st_size > 0


def test_spacing_keeps_bogie_centres_and_rounds_to_the_grid(ref_cfg):
    X = np.array(de.spacing_positions(ref_cfg, 0.9))
    assert_allclose(X, [1.53, 0.63, -0.63, -1.53], atol=1e-12)
    X = np.array(de.spacing_positions(ref_cfg, 0.9123))        # off the 0.5 mm grid
    h = ref_cfg.numerics.kernel_step
    assert_allclose(X / h, np.round(X / h), atol=1e-9)
    assert_allclose(0.5 * (X[0] + X[1]), 1.08, atol=h)
    X = np.array(de.distance_positions(ref_cfg, 2.5))
    assert_allclose(X, [1.52, 0.98, -0.98, -1.52], atol=1e-12)


def test_overlay_round_trips_through_toml(ref_cfg, tmp_path):
    values = {"bogie_spacing": 0.72, "ground.time_constant": 0.03, "suspension.c_z": 2e3}
    cfg, mmf = de.design_config(ref_cfg, values)
    assert mmf is None and cfg.suspension.enabled
    ov, _ = de.overlay(ref_cfg, values)
    p = tmp_path / "design.toml"
    p.write_text(de.toml_text(ov, "a comment\nover two lines"))
    assert load_config(p) == cfg
    assert de.realised(cfg, values, 310.0) == {"bogie_spacing": 0.72,
                                                 "ground.time_constant": 0.03,
                                                 "suspension.c_z": 2e3}


def test_map_resumes_from_its_points(ref_cfg, tmp_path, monkeypatch):
    """A second run reads every point back (evaluate_point would raise if called)."""
    axes = {"ground.time_constant": [0.02, 0.03]}
    con = de.Constraints()
    ds1, s1 = de.design_map(ref_cfg, axes, [14.0, 20.0], 310.0, con, tmp_path)
    assert len(list((tmp_path / "points").glob("*.json"))) == 2

    def boom(*a, **k):
        raise AssertionError("recomputed a finished point")

    monkeypatch.setattr(de, "evaluate_point", boom)
    ds2, s2 = de.design_map(ref_cfg, axes, [14.0, 20.0], 310.0, con, tmp_path)
    assert s1 == s2
    # the records hold the stability map's own numbers
    from maglev_drake.studies.stability import stability_map

    ds = stability_map(ref_cfg.replace(ground={"time_constant": 0.03}), [14.0, 20.0], [310.0])
    assert_allclose(ds2.max_sigma_per_s.sel({"ground.time_constant": 0.03}),
                    float(ds.sigma_per_s.max()), rtol=1e-12)
    assert_allclose(ds2.z_14_mm.sel({"ground.time_constant": 0.03}),
                    float(ds.z_mm.sel(v=14.0).item()), rtol=1e-12)


def test_constraints_flag_each_limit():
    rec = {"valid": True, "z_14_mm": 52.0, "drag_14_n": 3500.0, "scm_extent_m": 1.9,
           "stroke_m": 0.05, "deflection_14_mm": 60.0}
    c = de.check_constraints(rec, de.Constraints())
    assert c == {"geometry": True, "height": False, "drag": True, "stroke": False, "ok": False}
    c = de.check_constraints({**rec, "z_14_mm": 40.0, "deflection_14_mm": 40.0},
                             de.Constraints(drag_max_n=3000.0, car_length_m=3.6))
    assert c == {"geometry": False, "height": True, "drag": False, "stroke": True, "ok": False}


@pytest.mark.parametrize("argv, option", [
    (["--vary", "nonsense=1:2:3"], "--vary"),
    (["--vary", "bogie_spacing=0.5:0.4:3"], "--vary"),
    (["--vary", "bogie_spacing=0.4:0.5:0"], "--vary"),
    (["--vary", "bogie_spacing=0.4:0.5"], "--vary"),
    (["--vary", "ground.time_constant=-1:0.02:3"], "--vary"),
    (["--vary", "suspension.c_z=nan:1:2"], "--vary"),
    (["--vary", "bogie_spacing=0.4:0.4001:5"], "--vary"),
    (["--vary", "ground.time_constant=0.02:0.03:2", "--vary", "ground.time_constant=0.02:0.03:2"],
     "--vary"),
    ([], "--vary"),
    (["--vary", "scm_length=0.2:0.3:2", "--height-mm", "50:30"], "--height-mm"),
    (["--vary", "scm_length=0.2:0.3:2", "--height-mm", "x"], "--height-mm"),
    (["--vary", "scm_length=0.2:0.3:2", "--drag-max", "-1"], "--drag-max"),
    (["--vary", "scm_length=0.2:0.3:2", "--car-length", "inf"], "--car-length"),
    (["--vary", "scm_length=0.2:0.3:2", "--workers", "0"], "--workers"),
    (["--vary", "scm_length=0.2:0.3:2", "--v", "10:30:0"], "--v"),
    (["--vary", "scm_length=0.2:0.3:2", "--mmf", "-3"], "--mmf"),
    (["--vary", "scm_length=0.2:0.3:2", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler"),
    (["--optimize", "--maxiter", "0"], "--maxiter"),
    (["--optimize", "--seed", "-1"], "--seed"),
    (["--optimize", "--popsize", "1"], "--popsize"),
    (["--optimize", "--zeta-target", "1.5"], "--zeta-target"),
    (["--optimize", "--verify-duration", "2"], "--verify-duration"),
    (["--optimize", "--vary", "mmf_kat=300:320"], "--vary"),
    (["--optimize", "--vary", "bogie_spacing=0.5:0.5"], "--vary"),
])
def test_bad_design_options_exit_2_naming_the_option(tmp_path, capsys, argv, option):
    assert main(["design", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0], err
    assert not (tmp_path / "o").exists()


def test_map_over_the_time_budget_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MAGLEV_DRAKE_MAX_WALL_S", "60")
    assert main(["design", "--vary", "scm_length=0.2:0.3:50", "--vary",
                 "ground.time_constant=0.01:0.05:50", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--vary" in err and "limit" in err and not (tmp_path / "o").exists()


def test_bad_out_exits_2(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert main(["design", "--vary", "scm_length=0.2:0.3:2", "--out", str(tmp_path / "f")]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_small_optimisation_is_confirmed_by_stability(tmp_path, capsys):
    """The optimiser's design.toml through `stability --config`: the same worst sigma (to
    1e-3, the issue's check; the same code, so to rounding) and the height at 14 m/s."""
    out = tmp_path / "opt"
    assert main(["design", "--optimize", "--v", "10:30:10", "--mmf", "310", "--maxiter", "1",
                 "--popsize", "2", "--verify-duration", "0", "--workers", "1",
                 "--vary", "bogie_spacing=0.5:1.0", "--vary", "bogie_distance=2.0:2.4",
                 "--vary", "ground.time_constant=0.02:0.03", "--out", str(out), "--json"]) == 0
    res = _json(capsys)
    saved = json.loads((out / "design.json").read_text())
    assert saved["best"]["values"] == res["best"]["values"]
    assert main(["stability", "--config", str(out / "design.toml"), "--v", "10:30:10",
                 "--mmf", "310", "--json"]) == 0
    st = _json(capsys)
    worst = max(m["sigma_per_s"] for m in st["modes"] if m["levitates"])
    assert abs(worst - saved["best"]["max_sigma_per_s"]) < 1e-3
    z14 = next(t["z_mm"] for t in st["trim"] if t["v_mps"] == 14.0) if any(
        t["v_mps"] == 14.0 for t in st["trim"]) else None
    assert z14 is None or abs(z14 - saved["best"]["z_14_mm"]) < 1e-6
    assert res["evaluations"] >= 6 and res["verification"]["done"] is False


@pytest.mark.slow
def test_dask_points_equal_local(ref_cfg, tmp_path):
    """A map's points as Dask tasks: the same records as in-process (same code, bitwise)."""
    from distributed import LocalCluster

    pts = [{"ground.time_constant": 0.02}, {"ground.time_constant": 0.03}]
    local = de.evaluate_many(ref_cfg, pts, [14.0, 20.0], 310.0, workers=1)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        remote = de.evaluate_many(ref_cfg, pts, [14.0, 20.0], 310.0,
                                  scheduler=cluster.scheduler_address)
    for a, b in zip(local, remote):
        assert a["max_sigma_per_s"] == b["max_sigma_per_s"] and a["z_14_mm"] == b["z_14_mm"]
