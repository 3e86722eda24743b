"""The 6-DOF coupled model with both walls end to end: the run against the 3-DOF run, the named
modes of ``stability --dof 6``, and every new option's validation (exit 2, one line)."""

import json
import subprocess
import sys

import numpy as np
import pytest


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "maglev_drake.cli", *args],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def run3(ref_cfg):
    from maglev_drake.studies.simulate import simulate

    return simulate(ref_cfg, "coupled", 14.0, 310.0, 40.0, duration=0.5, dof=3)


@pytest.mark.parametrize("cross", [False, True])
def test_six_dof_run_equals_three_dof(ref_cfg, run3, cross):
    """Symmetric start (y = roll = yaw = 0): heave and pitch equal the 3-DOF coupled run to
    1e-6 (m, rad; the two paths differ by the one-side model's spline table, ~1e-7 of the
    coupling), roll, yaw and y stay at round-off, the guide wheels carry no load; the record
    holds y, roll, yaw and the wheel loads. Cross-connected the same: centred, no guidance
    current flows. 0.5 s at 14 m/s, 310 kAt, z0 = 40 mm."""
    from maglev_drake.studies.simulate import simulate

    cfg = ref_cfg.replace(ground={"cross_connected": cross})
    r6 = simulate(cfg, "coupled", 14.0, 310.0, 40.0, duration=0.5, dof=6)
    r3 = run3
    d6, d3 = r6.dataset, r3.dataset
    assert r6.status == "ok"
    assert np.abs(d6.z - d3.z).max() < 1e-6 and np.abs(d6.pitch - d3.pitch).max() < 1e-6
    assert np.abs(d6["roll"]).max() < 1e-9 and np.abs(d6["yaw"]).max() < 1e-9
    assert np.abs(d6["y"]).max() < 1e-9
    loads = [k for k in d6.data_vars if k.startswith("wheel_load_")]
    assert len(loads) == 4 and max(float(np.abs(d6[k]).max()) for k in loads) < 1e-3


@pytest.mark.slow
def test_stability_dof6_named_modes():
    """``stability --dof 6 --json`` lists heave, pitch, sway, roll, yaw with f and sigma (the
    cross-connected vehicle without guide wheels, whose sway at 30 m/s has a real stiffness:
    tests/test_lateral_three_way.py)."""
    r = cli("stability", "--dof", "6", "--v", "14", "--mmf", "310", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert sorted(m["name"] for m in out["modes"]) == sorted(
        ["heave", "pitch", "sway", "roll", "yaw"])
    assert all(m["f_hz"] > 0 and m["sigma_per_s"] is not None for m in out["modes"])


@pytest.mark.parametrize("args, name", [
    (["simulate", "--y0-mm", "50"], "--y0-mm"),
    (["simulate", "--y0-mm", "nan"], "--y0-mm"),
    (["simulate", "--roll0-mrad", "30", "--model", "coupled", "--dof", "6"], "--roll0-mrad"),
    (["simulate", "--yaw0-mrad", "1", "--model", "coupled", "--dof", "3"], "--yaw0-mrad"),
    (["simulate", "--lateral-offsets-mm", "x", "--model", "coupled", "--dof", "6"],
     "--lateral-offsets-mm"),
    (["simulate", "--lateral-offsets-mm", "1"], "--lateral-offsets-mm"),
    (["simulate", "--lateral-offsets", "missing.csv", "--model", "coupled", "--dof", "6"],
     "--lateral-offsets"),
    (["simulate", "--lateral-offsets", "x.csv", "--lateral-offsets-mm", "1", "--model",
      "coupled", "--dof", "6"], "--lateral-offsets"),
    (["stability", "--dof", "6", "--v", "14", "--damping", "10"], "--damping"),
])
def test_new_options_validated(args, name, capsys):
    """In process (``cli.main``): exit 2 and one line naming the option, before any work."""
    from maglev_drake.cli import main

    assert main(args + (["--duration", "0.1"] if args[0] == "simulate" else [])) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]


@pytest.mark.parametrize("text, key", [
    ("[ground]\ncross_connected = 1\n", "ground.cross_connected"),
    ("[guide_wheels]\nenabled = \"no\"\n", "guide_wheels.enabled"),
])
def test_new_config_keys_validated(tmp_path, text, key, capsys):
    from maglev_drake.cli import main

    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["check", "--config", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert key in err and len(err.splitlines()) == 1


def test_wheel_loads_of_a_lateral_start(ref_cfg):
    """Released at rest at y0 = 1 mm on the guide wheels: each wheel's recorded load at t = 0 is
    -k y0 (the spring alone, exact to round-off: no velocity yet), and the stiff, damped wheel
    sway (26 Hz, sigma -14 1/s by the moving-frame route) takes y below 2 % of y0 after 0.5 s
    (e^-7 of the start, the slowly growing 2.5 Hz roll keeping a few um)."""
    from maglev_drake.studies.simulate import simulate

    y0 = 1e-3
    ds = simulate(ref_cfg, "coupled", 14.0, 310.0, 40.0, duration=0.6, dof=6,
                  lateral0=(y0, 0.0, 0.0)).dataset
    k = ref_cfg.guide_wheels.lateral_stiffness
    for w in range(1, 5):
        assert float(ds[f"wheel_load_{w}"][0]) == pytest.approx(-k * y0, rel=1e-9)
    assert float(ds["y"][0]) == pytest.approx(y0, rel=1e-12)
    assert float(np.abs(ds["y"][ds.time > 0.5]).max()) < 0.02 * y0
