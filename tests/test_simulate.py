"""The time-domain runner: real-table run, termination at the height limits, input checks,
resampling, saving and the sweep summary."""

import json
import pickle

import numpy as np
import pytest
import xarray as xr

from maglev_drake.config import ConfigError, load_config
from maglev_drake.studies.simulate import run_case, run_summary, save_run, simulate
from maglev_drake.studies.spectra import amplitude_spectrum

V, MMF = 14.0, 310.0


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


@pytest.fixture(scope="module")
def run3s(cfg):
    return simulate(cfg, "table", V, MMF, 40.0, duration=3.0)


def test_real_table_run_stays_in_range_with_passing_harmonics(cfg, run3s):
    r = run3s
    ds = r.dataset
    assert r.status == "ok" and r.message == ""
    assert ds.sizes["time"] == 6001 and ds.sizes["scm"] == 8
    assert 0 < ds.z.min() and ds.z.max() < cfg.vehicle.touchdown_z
    assert ds.z.max() - ds.z.min() > 1e-3  # the run starts off equilibrium and oscillates
    assert r.stats["steps"] > 0 and r.stats["derivative_evaluations"] >= r.stats["steps"]
    freq, amp = amplitude_spectrum(ds.z_ddot.values, cfg.numerics.sample_rate)
    band = (freq > 20) & (freq < 200)
    floor = np.median(amp[band])
    f1 = V / cfg.ground.pitch
    for n in (1, 2):
        near = np.abs(freq - n * f1) < 0.5
        assert amp[near].max() > 50 * floor, n
        assert abs(freq[near][np.argmax(amp[near])] - n * f1) < 0.2
    assert {"v_mps", "mmf_kat", "model", "dof", "pitch_m", "status", "message"} <= set(ds.attrs)
    assert ds.attrs["pitch_m"] == cfg.ground.pitch


def test_accelerations_are_the_plants_not_differences(cfg, run3s):
    """z_ddot follows the second difference of the resampled z up to the interpolation error,
    and at t = 0 (pitch and pitch rate zero) the exact heave balance m z'' = m g + sum F_i."""
    ds = run3s.dataset
    dt = 1 / cfg.numerics.sample_rate
    fd = (ds.z.values[2:] - 2 * ds.z.values[1:-1] + ds.z.values[:-2]) / dt**2
    zdd = ds.z_ddot.values[1:-1]
    assert np.sqrt(np.mean((fd - zdd) ** 2)) < 0.1 * np.sqrt(np.mean(zdd**2))
    veh = cfg.vehicle
    assert ds.z_ddot.values[0] == pytest.approx(
        veh.gravity + ds.fz_scm.values[0].sum() / veh.mass, rel=1e-9)


def test_samples_exactly_duration_times_rate(cfg):
    r = simulate(cfg, "mean", V, MMF, 40.0, duration=0.25)
    assert r.dataset.sizes["time"] == 0.25 * 2000 + 1
    assert r.dataset.time.values[-1] == pytest.approx(0.25, abs=1e-12)
    np.testing.assert_allclose(np.diff(r.dataset.time.values), 1 / 2000, rtol=1e-9)


@pytest.mark.parametrize("model", ["table", "mean"])
def test_touchdown_stops_and_keeps_the_data(cfg, model):
    r = simulate(cfg, model, V, 100.0, 90.0, duration=2.0)  # weak MMF: the car sinks
    assert r.status == "touchdown"
    assert "touchdown" in r.message and "95 mm" in r.message and "SCM" in r.message
    t_stop = float(r.message.split("t = ")[1].split(" s")[0])
    ds = r.dataset
    assert 0 < t_stop < 2.0 and ds.time.values[-1] <= t_stop < ds.time.values[-1] + 1 / 2000
    assert ds.z.values[0] == pytest.approx(0.090)
    assert ds.z.max() < cfg.vehicle.touchdown_z + 1e-3  # body origin; an SCM reached 95 mm
    assert np.all(np.isfinite(ds.z_ddot))


def test_leaving_the_table_range_stops(cfg):
    above = simulate(cfg, "table", V, 700.0, 20.0, duration=2.0)  # strong MMF: thrown up
    assert above.status == "out_of_range" and "0 mm" in above.message
    assert above.dataset.z.min() > -1e-3 and above.dataset.sizes["time"] < 4001
    high = cfg.replace(vehicle={"touchdown_z": 0.2})  # no wheels: the car leaves the table
    below = simulate(high, "table", V, 100.0, 90.0, duration=2.0)
    assert below.status == "out_of_range" and "100 mm" in below.message
    mean = simulate(high, "mean", V, 100.0, 90.0, duration=2.0)
    assert mean.status == "out_of_range" and mean.dataset.sizes["time"] > 1


@pytest.mark.parametrize("kwargs, key", [
    (dict(model="magic"), "model"),
    (dict(v=0.0), "v"),
    (dict(v=float("nan")), "v"),
    (dict(mmf_kat=-1.0), "mmf_kat"),
    (dict(z0_mm=120.0), "z0_mm"),
    (dict(z0_mm=-1.0), "z0_mm"),
    (dict(duration=0.0), "duration"),
    (dict(dof=4), "dof"),
    (dict(accuracy=1.0), "accuracy"),
])
def test_bad_inputs_raise_config_error(cfg, kwargs, key):
    args = dict(model="table", v=V, mmf_kat=MMF, z0_mm=40.0, duration=1.0)
    args.update(kwargs)
    with pytest.raises(ConfigError) as e:
        simulate(cfg, **args)
    assert e.value.key == key


def test_save_run_and_summary(cfg, run3s, tmp_path):
    path = tmp_path / "run.nc"
    save_run(run3s, path)
    with xr.open_dataset(path, engine="h5netcdf") as back:
        xr.testing.assert_allclose(back[["z", "pitch", "z_ddot", "fz_scm"]],
                                   run3s.dataset[["z", "pitch", "z_ddot", "fz_scm"]])
        assert back.attrs["status"] == "ok" and back.attrs["stats_steps"] == run3s.stats["steps"]
    assert not list(tmp_path.glob("*.part"))
    s = run_summary(run3s)
    json.dumps(s)
    assert s["status"] == "ok"
    assert s["z_mean"] == pytest.approx(float(run3s.dataset.z.mean()))
    assert s["z_amp"] == pytest.approx(float(run3s.dataset.z.max() - run3s.dataset.z.min()) / 2)


def test_run_case_is_plain(cfg):
    out = run_case(cfg, "table", V, 100.0, 90.0, duration=1.0)
    assert out["status"] == "touchdown" and out["wall_time"] > 0
    assert pickle.loads(pickle.dumps(out)) == out
    json.dumps(out)
