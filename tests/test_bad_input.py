"""The bad inputs of issue 17, each refused before any work with exit status 2 and one line
naming the option: animate's --scale and --from, the coil-offsets CSV format, the damping's
range, and output folders where nothing can be created (checked by creating, not by
``os.access``, which says yes to root)."""

import os
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from maglev_drake.config import DAMPING_MAX, ConfigError
from maglev_drake.inputs import check_out_dir, check_out_file
from maglev_drake.studies import scenarios


def _one_line(r, option):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1 and lines[0].startswith("maglev-drake: error:") and option in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""
    return lines[0]


@pytest.mark.parametrize("scale", ["inf", "-inf", "nan", "0", "-1", "1e9"])
def test_animate_scale_must_be_a_finite_factor(scale, tmp_path):
    _one_line(run_cli("animate", f"--scale={scale}", "--out", tmp_path / "a.html"), "--scale")
    assert not (tmp_path / "a.html").exists()


@pytest.mark.parametrize("content", [b"z,pitch\n1,2\n", bytes(range(256)) * 8,
                                     b"\x89HDF\r\n\x1a\n" + b"\x00" * 64, b""])
def test_animate_from_a_file_that_is_not_a_run_record(content, tmp_path):
    f = tmp_path / "run.nc"
    f.write_bytes(content)
    line = _one_line(run_cli("animate", "--from", f, "--out", tmp_path / "a.html"), "--from")
    assert "NetCDF" in line


def test_animate_from_a_netcdf_file_of_another_kind(tmp_path):
    import xarray as xr

    f = tmp_path / "other.nc"
    xr.Dataset({"a": ("t", np.arange(3.0))}).to_netcdf(f, engine="h5netcdf")
    _one_line(run_cli("animate", "--from", f, "--out", tmp_path / "a.html"), "--from")
    t = np.array([0.0, 0.0, 1.0])  # time not increasing
    xr.Dataset({"z": ("time", t), "pitch": ("time", t)}, coords={"time": t},
               attrs={"v_mps": 14.0, "mmf_kat": 310.0}).to_netcdf(f, engine="h5netcdf")
    _one_line(run_cli("animate", "--from", f, "--out", tmp_path / "a.html"), "--from")
    # a speed no run has (the replay of 1e9 m/s did not end), an MMF of the wrong sign
    t = np.arange(3) / 2000.0
    for attrs, words in (({"v_mps": 1e9, "mmf_kat": 310.0}, "v_mps"),
                         ({"v_mps": 14.0, "mmf_kat": -5.0}, "mmf_kat")):
        xr.Dataset({"z": ("time", 0.04 + t), "pitch": ("time", t)}, coords={"time": t},
                   attrs=attrs).to_netcdf(f, engine="h5netcdf")
        line = _one_line(run_cli("animate", "--from", f, "--out", tmp_path / "a.html"), "--from")
        assert words in line


def _csv(tmp_path, text):
    p = tmp_path / "off.csv"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def test_offsets_csv_columns_by_name_and_coil_index(tmp_path):
    """The coil column is honoured (rows in any order, unlisted coils 0), columns are found
    by name whatever their order, and without a coil column the rows are coils 0, 1, ..."""
    off = scenarios.read_offsets(_csv(tmp_path, "coil,offset_mm\n3,-2.5\n0,1\n"), 5)
    np.testing.assert_array_equal(off, [1e-3, 0, 0, -2.5e-3, 0])
    swapped = scenarios.read_offsets(_csv(tmp_path, "offset_mm,coil\n-2.5,3\n1,0\n"), 5)
    np.testing.assert_array_equal(swapped, off)
    plain = scenarios.read_offsets(_csv(tmp_path, "# measured\noffset_mm\n1\n\n-2\n"), 4)
    np.testing.assert_array_equal(plain, [1e-3, -2e-3, 0, 0])


@pytest.mark.parametrize("text, words", [
    ("a,b,c\n1,2,3\n", "header"),                  # the issue: no named offset column
    ("1.0\n2.0\n", "header"),                      # no header at all
    ("coil,offset_mm\n-5,1\n", "coil -5"),         # the issue: a coil index out of range
    ("coil,offset_mm\n5,1\n", "coil 5"),
    ("coil,offset_mm\n1,1\n1,2\n", "twice"),
    ("coil,offset_mm\n1.5,1\n", "integer"),
    ("coil,offset_mm\n1\n", "fields"),
    ("offset_mm\n60\n", "50 mm"),
    ("offset_mm\nnan\n", "50 mm"),
    ("offset_mm\n", "1..5"),
    ("offset_mm,offset_mm\n1,2\n", "header"),
    (b"\xff\xfe\x00\x01binary\x00", "text"),        # the issue: binary (UnicodeDecodeError)
    (b"offset_mm\n1\x00\n", "text"),
])
def test_offsets_csv_refused(tmp_path, text, words):
    with pytest.raises(ConfigError) as e:
        scenarios.read_offsets(_csv(tmp_path, text), 5)
    assert e.value.key == "--coil-offsets" and words in str(e.value)


def test_cli_offsets_binary_exits_2(tmp_path):
    p = _csv(tmp_path, bytes(range(256)))
    _one_line(run_cli("simulate", "--model", "coupled", "--duration", "0.1", "--coil-offsets",
                      p), "--coil-offsets")


@pytest.mark.parametrize("argv", [["stability", "--v", "14"], ["modes", "--model", "coupled"],
                                  ["simulate", "--model", "coupled", "--duration", "0.1"]])
@pytest.mark.parametrize("c", ["1e12", f"{DAMPING_MAX * 1.001:g}", "-1", "inf"])
def test_damping_out_of_range(argv, c):
    line = _one_line(run_cli(*argv, f"--damping={c}"), "--damping")
    assert f"{DAMPING_MAX:g}" in line


NOWHERE = "/proc/maglev-drake-test"  # /proc takes no new entry, even from root


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs Linux /proc")
@pytest.mark.parametrize("argv", [["forces"], ["stability", "--v", "14"],
                                  ["sweep", "--v", "14", "--mmf", "310", "--z0-mm", "40:40:1"]])
def test_out_where_nothing_can_be_created(argv):
    _one_line(run_cli(*argv, "--out", NOWHERE), "--out")
    _one_line(run_cli(*argv, "--out", NOWHERE + "/deeper"), "--out")


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs Linux /proc")
def test_writability_is_tried_not_asked(tmp_path):
    """The check creates and removes a probe: it leaves nothing behind where it succeeds, and
    refuses a read-only folder for every user it is tried as (root too: /proc)."""
    assert check_out_dir("--out", tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert check_out_file("--out", tmp_path / "r.nc").name == "r.nc"
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="nothing can be created"):
        check_out_file("--out", NOWHERE + ".nc")


def test_animate_needs_two_samples(tmp_path):
    """A run shorter than one sample interval (the fuzz found 2.2e-16 s) has no page to show."""
    line = _one_line(run_cli("animate", "--duration", "2.2e-16", "--out", tmp_path / "a.html"),
                     "--duration")
    assert "1/2000 s" in line


# ---------------------------------------------------------------- issue 28: bad input, round 3

def _toml(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_optimize_has_the_cost_check_of_a_map(tmp_path, monkeypatch):
    """Finding 1: refused in one line with its estimate, nothing written; the budget variable
    is honoured (a 1 s budget refuses the default optimisation of ~10 min)."""
    out = tmp_path / "D"
    line = _one_line(run_cli("design", "--optimize", "--maxiter", "1000", "--popsize", "100",
                             "--v", "10:180:0.5", "--out", out, "--json"), "--maxiter = 1000")
    assert "days" in line and "MAGLEV_DRAKE_MAX_WALL_S" in line and not out.exists()
    monkeypatch.setenv("MAGLEV_DRAKE_MAX_WALL_S", "1")
    _one_line(run_cli("design", "--optimize", "--out", out), "--maxiter")
    assert not out.exists()


@pytest.mark.parametrize("opt", ["--maxiter=-5", "--popsize=1", "--zeta-target=nan",
                                 "--verify-duration=2"])
def test_map_checks_the_optimiser_options(opt, tmp_path):
    """Finding 3 for design: the optimiser's options are checked for a map too (unused)."""
    _one_line(run_cli("design", "--vary", "scm_length=0.2:0.3:2", opt, "--out",
                      tmp_path / "m"), opt.split("=")[0])
    assert not (tmp_path / "m").exists()


def test_optimize_evaluations_bound_scipy():
    """The estimate's count of designs is scipy's: a vectorised, deferred differential
    evolution that cannot converge (tol 0) evaluates (maxiter + 1) x popsize x N members
    (the + 1 of :func:`evaluations` is the best design's final evaluation)."""
    import scipy.optimize

    from maglev_drake.studies.optimize import evaluations

    calls = []

    def fun(xs):
        calls.append(xs.shape[1])
        return np.random.default_rng(len(calls)).random(xs.shape[1])

    settings = {"maxiter": 3, "popsize": 5}
    scipy.optimize.differential_evolution(fun, [(0, 1)] * 3, maxiter=3, popsize=5, seed=1,
                                          polish=False, vectorized=True, updating="deferred",
                                          tol=0, atol=0)
    assert sum(calls) == evaluations(3, settings) - 1


def test_modes_compose_the_suspension(tmp_path):
    """Finding 2 (composed on main): the mean-force modes of the suspended vehicle have the
    bogies' modes (the rigid vehicle's have two), and --dof 6 is refused naming the key."""
    import json

    cfg = _toml(tmp_path, "[suspension]\nenabled = true\n")
    r = run_cli("modes", "--config", cfg, "--json")
    assert r.returncode == 0, r.stderr
    rigid = json.loads(run_cli("modes", "--json").stdout)
    susp = json.loads(r.stdout)
    assert len(susp["modes"]) > len(rigid["modes"]) == 2
    _one_line(run_cli("modes", "--config", cfg, "--dof", "6"), "suspension.enabled")


PROFILE = ["--model", "coupled", "--profile", "0:0,0.3:2", "--duration", "0.3"]


@pytest.mark.parametrize("v", ["nan", "0", "-14", "1e9"])
def test_unused_speed_is_checked(v, tmp_path):
    """Finding 3: --v is checked although the profile sets the speed (simulate, animate)."""
    _one_line(run_cli("simulate", *PROFILE, f"--v={v}"), "--v")
    _one_line(run_cli("animate", *PROFILE, f"--v={v}", "--out", tmp_path / "a.html"), "--v")
    assert not (tmp_path / "a.html").exists()


@pytest.mark.parametrize("extra, option", [(["--v=nan"], "--v"),
                                           (["--profile", "junk"], "--profile"),
                                           (["--profile", "0:0,1:1"], "--profile"),
                                           (["--z0-mm", "40"], "--z0-mm"),
                                           (["--duration", "1"], "--duration")])
def test_animate_from_refuses_what_it_does_not_use(extra, option, tmp_path):
    """Finding 3: a replay checks --v and refuses the run options it ignores."""
    import xarray as xr

    t = np.arange(5) / 2000.0
    f = tmp_path / "run.nc"
    xr.Dataset({"z": ("time", 0.04 + t), "pitch": ("time", t)}, coords={"time": t},
               attrs={"v_mps": 14.0, "mmf_kat": 310.0}).to_netcdf(f, engine="h5netcdf")
    _one_line(run_cli("animate", "--from", f, *extra, "--out", tmp_path / "a.html"), option)


def test_config_profile_under_the_table_model_is_warned(tmp_path):
    """Finding 3: profile.points serves the coupled runs; a table run says it ignores it."""
    cfg = _toml(tmp_path, "[profile]\npoints = [[0.0, 0.0], [6.0, 14.0]]\n")
    r = run_cli("simulate", "--config", cfg, "--duration", "0.05", "--json")
    assert r.returncode == 0, r.stderr
    assert "warning: profile.points is ignored by --model table" in r.stderr


def test_lateral_offsets_within_half_the_gap(tmp_path):
    """Finding 4: a 50 mm alignment with a 30 mm gap is refused (the coil wall would pass the
    magnets), naming the file option and the gap; within the gap it passes this check."""
    from maglev_drake.config import load_config
    from maglev_drake.inputs import check_lateral_offsets

    cfg = _toml(tmp_path, "[ground]\nlateral_gap = 0.03\n")
    csv = _csv(tmp_path, "offset_mm\n" + "50\n" * 5)
    line = _one_line(run_cli("simulate", "--config", cfg, "--model", "coupled", "--dof", "6",
                             "--duration", "0.1", "--lateral-offsets", csv), "--lateral-offsets")
    assert "ground.lateral_gap" in line and "15 mm" in line
    narrow = load_config(cfg)
    check_lateral_offsets("--lateral-offsets-mm", "14", np.full(3, 0.0149), narrow)
    with pytest.raises(ConfigError, match="--y0-mm"):   # the sway adds to the offsets
        check_lateral_offsets("--lateral-offsets-mm", "10", np.full(3, 0.010), narrow, 6.0)


@pytest.mark.parametrize("text, key", [
    ("[landing_wheels]\ndamping = 1.0e6\n", "landing_wheels.damping = 1000000.0"),
    ("[landing_wheels]\ndamping = 1.0e8\n", "landing_wheels.damping"),
    ("[landing_wheels]\nx = [100.0, -100.0]\n", "landing_wheels.x[0] = 100.0"),
    ("[profile]\npoints = [[0.0, 0.0], [0.02, 180.0]]\n", "profile.points"),
    ("[vehicle]\ntouchdown_z = 0.2\n", "vehicle.touchdown_z = 0.2"),
    ("[vehicle]\ntouchdown_z = 0.49\n", "vehicle.touchdown_z = 0.49"),
    ("[landing_wheels]\nstiffness = 1.0\n", "landing_wheels.stiffness = 1.0"),
])
def test_limits_the_step_and_the_stroke_hold(text, key, tmp_path):
    """Findings 5 and 6: check and a coupled profile run refuse, naming the key given (not
    --z0-mm), with the reason."""
    cfg = _toml(tmp_path, text)
    for argv in (["check"], ["simulate", *PROFILE]):
        line = _one_line(run_cli(*argv, "--config", cfg), key)
        assert "--z0-mm" not in line
    _one_line(run_cli("simulate", "--profile", "0:0,0.02:180", "--model", "coupled",
                      "--duration", "0.1"), "--profile")


@pytest.mark.parametrize("c, stable", [(1.6e4, True), (None, True), (1.0e6, False)])
def test_wheel_rule_against_drakes_rk5(c, stable):
    """Oracle of the wheel rule: the body's heave and pitch on its wheels (m z'' + 2n (c z' +
    k z) = 0, J th'' + 2 sum x^2 (c th' + k th) = 0) under Drake's RK5 at the coupled model's
    fixed 5 ms step decay at the reference damping and at the largest the rule accepts
    (h |lambda| = 1), and blow up at issue 28's 1e6 N s/m (h |lambda| = 8): the rule's margin
    is real. Decay: the state after 2 s below its start (the modes' envelopes fall by > e^-40)."""
    import dataclasses

    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
    from pydrake.systems.primitives import LinearSystem
    from scipy.linalg import block_diag
    from scipy.optimize import brentq

    from maglev_drake.config import WHEEL_STEP_S, load_config, wheel_step_load

    cfg = load_config()
    lw = cfg.landing_wheels

    def with_c(cc):   # unvalidated: the rule's own function, beyond the rule
        return dataclasses.replace(cfg, landing_wheels=dataclasses.replace(lw, damping=cc))
    if c is None:     # the largest accepted damping
        c = brentq(lambda cc: wheel_step_load(with_c(cc)) - 1.0, lw.damping, 1e6)
    k, x2 = lw.stiffness, float(np.sum(np.square(lw.x)))
    blocks = [np.array([[0.0, 1.0], [-g * k / m, -g * c / m]])
              for m, g in ((cfg.vehicle.mass, 2 * len(lw.x)), (cfg.vehicle.inertia[1], 2 * x2))]
    sys_ = LinearSystem(block_diag(*blocks), np.zeros((4, 0)), np.eye(4), np.zeros((4, 0)))
    sim = Simulator(sys_)
    ctx = sim.get_mutable_context()
    ctx.SetContinuousState([0.01, 0.0, 0.01, 0.0])
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5",
                                         max_step_size=WHEEL_STEP_S, use_error_control=False),
                         sim)   # the coupled model's integrator (run_settings.INTEGRATOR)
    sim.AdvanceTo(2.0)
    end = np.abs(ctx.get_continuous_state_vector().CopyToVector()).max()
    assert (end < 1e-3 * 0.01) == stable, end


def test_numerical_status(monkeypatch):
    """Finding 5, what slips through: a record whose heave acceleration passes BLOW_UP_G is a
    numerical failure (status, record, JSON, exit 1 with the suggestion), not ok; here forced
    by lowering the bound below a quiet 50 ms run's acceleration."""
    import json

    from maglev_drake.studies import run_loop

    monkeypatch.setattr(run_loop, "BLOW_UP_G", 1e-9)
    r = run_cli("simulate", "--duration", "0.05", "--json")
    assert r.returncode == 1 and json.loads(r.stdout)["status"] == "numerical"
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("maglev-drake: run stopped: numerical") and "landing_wheels" in last


def test_numerical_failure_rules(ref_cfg):
    """The judge's two rules on synthetic records: a non-finite or > 50 g heave, and an
    energy residual over 5 % (issue 28 measured -2.22); a quiet record passes."""
    import xarray as xr

    from maglev_drake.studies.run_loop import numerical_failure

    t = np.arange(10) / 2000.0

    def rec(zdd):
        return xr.Dataset({"z": ("time", 0.04 + 0 * t), "z_ddot": ("time", zdd)},
                          coords={"time": t})
    quiet = rec(np.full(10, 0.5))
    assert numerical_failure(quiet, ref_cfg) is None
    assert numerical_failure(quiet, ref_cfg, {"residual_rel": 4e-4}) is None
    assert "energy" in numerical_failure(quiet, ref_cfg, {"residual_rel": -2.22})
    assert "m/s^2" in numerical_failure(rec(np.full(10, 51 * 9.81)), ref_cfg)
    assert "finite" in numerical_failure(rec(np.full(10, np.nan)), ref_cfg)


def test_messages_name_the_key_and_value(tmp_path):
    """Finding 7: profile.points with --dof 6 names the key and its value; a profile off the
    line names --profile and the text given."""
    cfg = _toml(tmp_path, "[profile]\npoints = [[0.0, 0.0], [6.0, 14.0]]\n")
    line = _one_line(run_cli("simulate", "--config", cfg, "--model", "coupled", "--dof", "6",
                             "--duration", "0.1"), "profile.points = ((0.0, 0.0), (6.0, 14.0))")
    assert "--dof 3" in line
    line = _one_line(run_cli("simulate", "--model", "coupled", "--profile", "0:0,9:9,60:9",
                             "--duration", "60"), "--profile = '0:0,9:9,60:9'")
    assert "ground.track_length" in line


def _refused_key(r) -> str | None:
    last = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""
    if r.returncode != 2 or "invalid value " not in last:
        return None
    return last.split("invalid value ", 1)[1].split(" = ")[0]


class _Checked(Exception):
    """simulate got past every check (raised instead of building the run)."""


def test_check_refuses_what_simulate_refuses(tmp_path, monkeypatch):
    """A draw of configurations (the fuzz's mutations and its physical classes): whenever a
    simulate command line (table, coupled, coupled profile) refuses the configuration, naming
    a config key, ``check`` refuses it too (exit 2), or, for a combination a route refuses
    (``ground.endless`` without ``--engine compiled``), lists that refusal for simulate. The
    runs stop after their checks (no build)."""
    import json
    import tempfile

    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import strategies as st

    from test_input_contract import fuzz
    from maglev_drake.studies import simulate as sim

    def checked_only(vehicle, mmf, z0, duration, options=sim.RunOptions()):
        vehicle.require("simulate")
        sim._check_case(vehicle, mmf, z0, duration, options)
        raise _Checked

    monkeypatch.setattr(sim, "run_vehicle", checked_only)
    lines = (["--duration", "0.1"], ["--model", "coupled", "--duration", "0.1"], PROFILE)
    seen = {"refused": 0}

    @settings(max_examples=40, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def compare(data):
        folder = Path(tempfile.mkdtemp(dir=tmp_path))
        path, _ = data.draw(fuzz.config_file(folder))
        if path is None or not str(path).endswith("c.toml") or not Path(path).is_file():
            return
        keys = [_refused_key(run_cli("simulate", "--config", path, *a)) for a in lines]
        refused = [k for k in keys if k is not None and not k.startswith("--")]
        if refused:
            seen["refused"] += 1
            r = run_cli("check", "--config", path, "--json")
            if r.returncode == 0:   # a refused combination: check names it for simulate
                listed = json.loads(r.stdout)["refused"].get("simulate", "")
                assert all(f"invalid value {k} = " in listed for k in refused), (refused, listed)
            else:
                assert r.returncode == 2, (refused, Path(path).read_text()[:500], r.stdout)

    compare()
    assert seen["refused"] > 0   # the draw holds configurations simulate refuses


def test_wheel_rule_of_a_vanishing_mass_is_a_refusal(tmp_path):
    """A subnormal ``vehicle.mass`` (found by the contract fuzz) makes the wheel contact's
    root overflow: a one-line refusal naming the mass, not an eigenvalue solver's failure. The
    closed-form root against numpy's polynomial roots (the oracle) to 1e-12."""
    import numpy as np

    from maglev_drake.config import _fastest_root

    for m, c, k in ((2935.0, 8e4, 4e6), (2935.0, 1e6, 4e6), (4581.0, 2e5, 1e7), (1.0, 0.0, 4.0)):
        assert _fastest_root(m, c, k) == pytest.approx(np.max(np.abs(np.roots([m, c, k]))),
                                                       rel=1e-12)
    path = tmp_path / "c.toml"
    path.write_text('[vehicle]\nmass = 5e-324\n')
    r = run_cli("check", "--config", str(path))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "vehicle.mass = 5e-324" in r.stderr
