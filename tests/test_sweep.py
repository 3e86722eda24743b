"""The traversing-method sweep: complete results, resume after SIGKILL, failures, Dask, CLI input.

Small grids and short runs (table model, 3-DOF); every run goes through the real
:func:`maglev_drake.studies.simulate.run_case` in worker processes.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import xarray as xr

from maglev_drake.cli import main
from maglev_drake.config import ConfigError
from maglev_drake.studies.sweep import parse_list, parse_range, run_sweep

METRICS = ("z_mean", "z_amp", "pitch_mean", "pitch_amp")
GRID = dict(z0_mm=[38.0, 99.0], speeds=[14.0], mmfs=[300.0, 320.0], duration=0.5)


def failing_case(cfg, model, v, mmf_kat, z0_mm, duration=None, dof=3):
    """Stands in for run_case in a worker and raises."""
    raise RuntimeError(f"injected failure at z0 = {z0_mm} mm")


def pid_case(cfg, model, v, mmf_kat, z0_mm, duration=None, dof=3):
    """Stands in for run_case: reports the worker's process id."""
    return {"status": "ok", "message": str(os.getpid()), "z_mean": z0_mm * 1e-3}


@pytest.fixture(scope="module")
def local(ref_cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_local")
    return out, run_sweep(ref_cfg, out, workers=2, keep_series=True, progress=False, **GRID)


@pytest.mark.slow
def test_results_complete_and_failure_recorded(local, ref_cfg):
    out, ds = local
    assert dict(ds.sizes) == {"z0": 2, "v": 1, "mmf": 2}
    ok = ds.sel(z0=38.0)
    assert (ok.status == "ok").all()
    # a 38 mm start stays near the equilibrium: mean height within a few mm of z(0)
    assert np.all(np.abs(ok.z_mean.values - 0.038) < 0.006)
    assert np.all(ok.z_amp.values > 0) and np.all(ok.pitch_amp.values > 0)
    assert np.all(ok.pitch_mean.values < 0)          # rear SCMs carry more (paper §5.2)
    # higher MMF: lower theory equilibrium, lower mean height
    zt = ds.z0_theory.sel(v=14.0).values
    assert 0.030 < zt[1] < zt[0] < 0.045
    assert ok.z_mean.sel(mmf=320.0) < ok.z_mean.sel(mmf=300.0)
    bad = ds.sel(z0=99.0)
    assert set(bad.status.values.ravel()) <= {"out_of_range", "touchdown"}
    assert all(len(m) > 0 for m in bad.message.values.ravel())
    assert ds.attrs["cases_ok"] == 2 and ds.attrs["cases_failed"] == 2

    cases = sorted((out / "cases").glob("*.json"))
    assert len(cases) == 4
    recs = [json.loads(p.read_text()) for p in cases]
    assert {(r["case"]["z0_mm"], r["case"]["mmf"]) for r in recs} == \
        {(38.0, 300.0), (38.0, 320.0), (99.0, 300.0), (99.0, 320.0)}
    assert not list(out.glob("**/*.part"))
    on_disk = xr.open_dataset(out / "sweep.nc", engine="h5netcdf").load()
    xr.testing.assert_identical(on_disk[list(METRICS)], ds[list(METRICS)])
    assert list(on_disk.status.values.ravel()) == list(ds.status.values.ravel())
    mat = scipy.io.loadmat(out / "sweep.mat", simplify_cells=True)
    for k in METRICS + ("aw_centre", "wz_front"):
        np.testing.assert_array_equal(np.reshape(mat[k], ds[k].shape), ds[k].values)
        assert mat["units"][k] == ds[k].attrs["units"]
    assert mat["dims"]["z_mean"] == "z0,v,mmf"
    # comfort metrics of the cases that ran: ISO a_w and Sperling Wz positive and finite
    assert np.all(ok.aw_centre.values > 0) and np.all(np.isfinite(ok.wz_rear.values))
    lines = (out / "sweep.csv").read_text().splitlines()
    assert len(lines) == 1 + 4 and lines[0].startswith("z0_mm,v_mps,mmf_kat,")
    series = sorted((out / "series").glob("*.nc"))
    assert {p.stem for p in series} == {p.stem for p in cases}
    with xr.open_dataset(series[0], engine="h5netcdf") as s:
        assert "z" in s and s.sizes["time"] > 10


@pytest.mark.slow
def test_rerun_computes_nothing(local, ref_cfg):
    out, ds = local
    before = {p: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    again = run_sweep(ref_cfg, out, workers=2, keep_series=True, progress=False, **GRID)
    assert again.attrs["cases_reused"] == 4 and again.attrs["cases_computed"] == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")} == before
    xr.testing.assert_equal(again[list(METRICS)], ds[list(METRICS)])


@pytest.mark.slow
def test_worker_exception_recorded_then_retried(ref_cfg, tmp_path):
    grid = {**GRID, "z0_mm": [38.0], "mmfs": [300.0]}
    ds = run_sweep(ref_cfg, tmp_path, workers=1, case_fn=failing_case, progress=False, **grid)
    assert ds.status.item() == "error" and ds.attrs["cases_failed"] == 1
    assert "RuntimeError: injected failure at z0 = 38.0 mm" in ds.message.item()
    assert np.isnan(ds.z_mean.item())
    # an exception is not a physical outcome: the next run computes the case again
    again = run_sweep(ref_cfg, tmp_path, workers=1, progress=False, **grid)
    assert again.attrs["cases_computed"] == 1 and again.status.item() == "ok"


@pytest.mark.slow
def test_workers_recycled(ref_cfg, tmp_path, monkeypatch):
    """8 cases, 1 worker replaced every 2 cases: 4 processes, and no hang (CPython #115634)."""
    import maglev_drake.studies.sweep as sweep

    monkeypatch.setattr(sweep, "MAX_TASKS_PER_CHILD", 2)
    ds = run_sweep(ref_cfg, tmp_path, workers=1, case_fn=pid_case, progress=False,
                   **{**GRID, "z0_mm": [30.0, 31.0, 32.0, 33.0], "speeds": [13.0, 14.0],
                      "mmfs": [300.0]})
    assert (ds.status == "ok").all()
    assert len(set(ds.message.values.ravel())) == 4


@pytest.mark.slow
def test_plots(local, tmp_path):
    from maglev_drake.output.plots_sweep import plot_sweep

    _, ds = local
    paths = plot_sweep(ds, tmp_path)
    assert [p.name for p in paths] == ["fig12_mmf300.png", "fig13_mmf320.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.slow
def test_resume_after_sigkill(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "maglev_drake.cli", "sweep", "--z0-mm", "36:41:1",
           "--v", "14", "--mmf", "310", "--duration", "1", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not list((out / "cases").glob("*.json")):
            assert proc.poll() is None and time.monotonic() < deadline, "no case finished"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {p: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    assert 1 <= len(done) < 6 and not (out / "sweep.nc").exists()

    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"6 cases, {len(done)} cases done, {6 - len(done)} to run" in rerun.stderr
    assert all(p.stat().st_mtime_ns == t for p, t in done.items())   # nothing recomputed
    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf").load()
    assert ds.sizes["z0"] == 6 and (ds.status == "ok").all()
    assert np.isfinite(ds.z_mean).all()
    assert ds.attrs["cases_reused"] == len(done)
    assert len(list((out / "cases").glob("*.json"))) == 6
    assert sorted(p.name for p in out.glob("fig*.png")) == ["fig12_mmf310.png"]


@pytest.mark.slow
def test_dask_equals_local(ref_cfg, tmp_path):
    """A Dask task is the local worker's batch: the same results, bitwise."""
    from distributed import LocalCluster

    grid = {**GRID, "z0_mm": [38.0]}
    ds = run_sweep(ref_cfg, tmp_path / "local", workers=1, progress=False, **grid)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        dd = run_sweep(ref_cfg, tmp_path / "dask", scheduler=cluster.scheduler_address,
                       progress=False, **grid)
    assert (dd.status == "ok").all()
    for k in METRICS:
        np.testing.assert_array_equal(dd[k].values, ds[k].values)


@pytest.mark.parametrize("text", ["50:30:1", "30:50:0", "30:50:0.7", "30:50", "0:10:1",
                                  "90:101:1", "a:b:c"])
def test_bad_z0_range(text):
    with pytest.raises(ConfigError, match="--z0-mm") as e:
        parse_range(text, "--z0-mm", 0.0, 100.0)
    assert "START:STOP:STEP" in str(e.value)


def test_range_includes_stop():
    np.testing.assert_array_equal(parse_range("30:50:1", "--z0-mm", 0, 100), np.arange(30, 51))
    np.testing.assert_allclose(parse_range("30:31:0.1", "--z0-mm", 0, 100),
                               np.linspace(30, 31, 11), rtol=0, atol=1e-9)


@pytest.mark.parametrize("text", ["", "14,x", "-3", "14,14", "0"])
def test_bad_lists(text):
    with pytest.raises(ConfigError, match="--v"):
        parse_list(text, "--v", (13.0,), 0.0, 1000.0)


@pytest.mark.parametrize("argv, option", [(["--z0-mm", "50:30:1"], "--z0-mm"),
                                          (["--v", "-14"], "--v"),
                                          (["--mmf", "300,abc"], "--mmf"),
                                          (["--duration", "0"], "--duration"),
                                          (["--workers", "0"], "--workers")])
def test_cli_bad_input_exits_2(argv, option, tmp_path, capsys):
    assert main(["sweep", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert option in err and "invalid" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_coupled_resume_equals_uninterrupted(ref_cfg, tmp_path):
    """A coupled sweep resumed from the cases a killed run kept equals the uninterrupted sweep
    bitwise in every metric, the integrator steps of its early-stopped cases included (each
    case records its own steps, not its batch's). The kill is emulated by the state it leaves:
    a folder holding some finished cases (here: every other case, run as their own sweep), so
    the resumed sweep batches the rest differently from the uninterrupted one. 12 cases on one
    worker make batches of 2; at 8000 kAt the vehicle is thrown past the coupling's z limit
    within ~0.01 s (out_of_range; a sinking one lands on its wheels and goes on), while its
    batch partner runs the whole 0.2 s."""
    grid = dict(model="coupled", speeds=[14.0], duration=0.2, workers=1, progress=False)
    z0, mmfs = [40.0, 50.0, 60.0], [150.0, 310.0, 320.0, 8000.0]
    whole = run_sweep(ref_cfg, tmp_path / "whole", z0_mm=z0, mmfs=mmfs, **grid)
    run_sweep(ref_cfg, tmp_path / "resumed", z0_mm=z0[::2], mmfs=mmfs[::2], **grid)
    resumed = run_sweep(ref_cfg, tmp_path / "resumed", z0_mm=z0, mmfs=mmfs, **grid)
    assert resumed.attrs["cases_reused"] == 4
    stopped = whole.status.values != "ok"
    assert stopped.any() and (whole.status.values == "ok").any()
    assert (whole.steps.values[stopped] < whole.steps.values.max()).all()
    for name in whole.data_vars:
        if name != "wall_time":
            np.testing.assert_array_equal(resumed[name].values, whole[name].values, name)


@pytest.mark.slow
def test_coupled_sweep_compiled_equals_drake(ref_cfg, tmp_path):
    """The coupled sweep's default engine (compiled) gives the Drake engine's metrics: every
    field to 1e-9 relative (the records agree to round-off, tests/test_compiled_engine.py),
    except the step count (Drake takes a last sliver step of ~1e-13 s) and the wall time. The
    Drake side is the sweep's own Drake task (:func:`run_batch`, the batched diagram), run in
    this process; the results say which engine ran."""
    from maglev_drake.studies.sweep import Case, run_batch

    cases = [Case(z, 14.0, m) for z in (36.0, 44.0) for m in (300.0, 320.0)]
    comp = run_sweep(ref_cfg, tmp_path / "c", model="coupled", z0_mm=[36.0, 44.0],
                     speeds=[14.0], mmfs=[300.0, 320.0], duration=3.0, workers=1,
                     progress=False)
    assert comp.attrs["engine"] == "compiled"
    assert (comp.status.values == "ok").all(), comp.message.values.ravel().tolist()
    drake = run_batch(ref_cfg, tuple(cases), 3.0, "coupled")
    for c, (fields, _) in zip(cases, drake):
        assert fields["status"] == "ok", fields.get("message")
        row = comp.sel(z0=c.z0_mm, v=c.v, mmf=c.mmf)
        for name, value in fields.items():
            if name in ("wall_time", "steps") or not isinstance(value, (int, float)):
                continue
            np.testing.assert_allclose(float(row[name]), value, rtol=1e-9, atol=1e-12,
                                       err_msg=name)
        assert int(row["steps"]) + 1 == fields["steps"]
