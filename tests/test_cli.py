"""The command line end to end: JSON contracts, exit statuses, and the reproduction pipeline."""

import json
import subprocess
import sys

import pytest
import xarray as xr

from maglev_drake.config import load_config
from maglev_drake.dynamics.frames import scm_heights


from conftest import run_cli as cli


def process(*args):
    """The installed entry point in a process of its own (the exit status the shell sees)."""
    return subprocess.run([sys.executable, "-m", "maglev_drake.cli", *args],
                          capture_output=True, text=True)


def test_modes_json_contract():
    r = cli("modes", "--v", "14", "--mmf", "310", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["modes"]) == 2
    for m in out["modes"]:
        assert {"freq_hz", "damping_ratio", "heave", "pitch"} <= set(m)
    # the acceptance band: within 10 % of the paper's 2.0 and 2.4 Hz
    f = [m["freq_hz"] for m in out["modes"]]
    assert abs(f[0] - 2.0) <= 0.2 and abs(f[1] - 2.4) <= 0.24
    assert out["hand_2dof_freq_hz"] == pytest.approx(f, rel=1e-9)


@pytest.mark.slow
def test_simulate_json_and_netcdf(tmp_path):
    nc = tmp_path / "run.nc"
    r = cli("simulate", "--model", "table", "--v", "14", "--mmf", "310", "--z0-mm", "40",
            "--duration", "5", "--out", str(nc), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert {"z_mean", "z_amp", "pitch_mean", "pitch_amp", "modal_peaks", "harmonic_peaks",
            "beat_hz"} <= set(s)
    ds = xr.open_dataset(nc)
    assert {"z", "pitch", "z_ddot", "pitch_ddot", "fz_scm"} <= set(ds.data_vars)
    assert ds.sizes["time"] == 5 * 2000 + 1
    # ride comfort in the JSON: the index of the record the file holds (studies/comfort.py)
    from maglev_drake.studies.comfort import iso_aw
    assert s["comfort"]["centre"]["iso_aw_mps2"] == pytest.approx(
        iso_aw(ds.z_ddot.values, 2000.0), rel=1e-12)
    assert s["comfort"]["front"]["sperling_wz"] > 0


def test_simulate_out_checked_before_work(tmp_path, capsys):
    from maglev_drake.cli import main

    assert main(["simulate", "--duration", "5", "--out", str(tmp_path / "run.txt")]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["simulate", "--duration", "5", "--out",
                 str(tmp_path / "missing" / "run.mat")]) == 2
    assert "folder" in capsys.readouterr().err


@pytest.mark.slow
def test_simulate_touchdown_exits_1_and_keeps_data(tmp_path):
    """A vehicle that is too heavy for its magnets sinks onto its wheels: exit 1, message,
    and the record up to that moment on disk."""
    nc = tmp_path / "sink.nc"
    r = process("simulate", "--model", "table", "--mmf", "150", "--z0-mm", "60", "--duration", "5",
            "--out", str(nc))
    assert r.returncode == 1
    assert "touchdown" in r.stderr and "Traceback" not in r.stderr
    ds = xr.open_dataset(nc)
    assert ds.attrs["status"] == "touchdown"
    assert 0 < float(ds.time[-1]) < 5.0
    h = scm_heights(ds.z.values[-1], ds.pitch.values[-1], load_config().vehicle.scm_x)
    # the record ends at the last 2000 Hz sample before the crossing: within 0.5 ms of sinking
    # at well under 2 m/s, i.e. less than 1 mm short of the 95 mm touchdown height
    assert 0.094 < float(h.max()) <= 0.095


@pytest.mark.parametrize("args, field", [
    (("simulate", "--z0-mm", "150"), "--z0-mm"),
    (("simulate", "--duration", "-1"), "--duration"),
    (("modes", "--mmf", "0"), "--mmf"),
])
def test_bad_input_exits_2_naming_the_field(args, field):
    r = cli(*args)
    assert r.returncode == 2
    assert field in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_reproduce_quick_writes_the_report(tmp_path):
    r = process("reproduce", "--quick", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr[-2000:]
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert len(claims) >= 20 and all({"claim", "paper", "model", "holds"} <= set(c)
                                     for c in claims)
    for f in ("report.md", "fig09_time_response.png", "fig11_spectra.png",
              "compare_table_coupled.png", "fig12_mmf300.png", "forces/fig07_equilibrium.png",
              "diagrams/coupled_3dof.dot", "sweep/sweep.nc", "sweep/sweep.mat",
              "animation_coupled.html"):
        assert (tmp_path / f).exists(), f
    # the calibration targets hold in any mode
    assert claims[0]["holds"]


def test_animate_from_a_saved_run(tmp_path, capsys):
    from maglev_drake.cli import main

    nc = tmp_path / "run.nc"
    assert main(["simulate", "--model", "table", "--duration", "1", "--out", str(nc),
                 "--json"]) == 0
    page = tmp_path / "run.html"
    assert main(["animate", "--from", str(nc), "--scale", "20", "--out", str(page)]) == 0
    text = page.read_text()
    assert "exaggerated x20" in text and "table model" in text
    assert "MB" in capsys.readouterr().out
    assert main(["animate", "--from", str(nc), "--out", str(tmp_path / "x.png")]) == 2
    assert main(["animate", "--from", str(tmp_path / "none.nc"), "--out", str(page)]) == 2


def _listening_sockets():
    """Inodes of the TCP sockets this process holds in the LISTEN state (Linux /proc)."""
    import os
    from pathlib import Path

    mine = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            mine.add(link[8:-1])
    listening = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if Path(table).exists():
            for row in Path(table).read_text().splitlines()[1:]:
                f = row.split()
                if f[3] == "0A":  # TCP_LISTEN
                    listening.add(f[9])
    return mine & listening


@pytest.mark.skipif(not __import__("os").path.isdir("/proc/self/fd"), reason="needs Linux /proc")
def test_animate_prints_its_line_only_and_leaves_no_port_open(tmp_path, capfd):
    """Drake's Meshcat starts a server for the page: it is started without its log line and
    closed once the page is written (no socket of this process left listening)."""
    import numpy as np

    t = np.arange(401) / 2000.0
    xr.Dataset({"z": ("time", 0.04 + 0.001 * np.sin(12.6 * t)), "pitch": ("time", 0 * t)},
               coords={"time": t}, attrs={"v_mps": 14.0, "mmf_kat": 310.0, "model": "table",
                                          "z0_mm": 40.0}).to_netcdf(tmp_path / "r.nc")
    before = _listening_sockets()
    r = cli("animate", "--from", tmp_path / "r.nc", "--out", tmp_path / "r.html")
    out, err = capfd.readouterr()
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("wrote ") and len(r.stdout.splitlines()) == 1
    assert r.stderr == "" and "Meshcat" not in out + err
    assert _listening_sockets() <= before
