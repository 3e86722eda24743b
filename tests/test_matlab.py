"""MATLAB export: a run and a sweep written with savemat come back from loadmat unchanged, with
the NetCDF's names and units."""

import numpy as np
import pytest
import scipy.io
import xarray as xr
from numpy.testing import assert_array_equal

from maglev_drake.config import load_config
from maglev_drake.studies.matlab import mat_dict, save_mat
from maglev_drake.studies.simulate import save_run, simulate


def _text(x):
    """loadmat gives an empty MATLAB char ('') back as an empty array."""
    return "" if isinstance(x, np.ndarray) and x.size == 0 else x


@pytest.fixture(scope="module")
def run():
    return simulate(load_config(None), "table", 14.0, 310.0, 40.0, duration=0.2)


def test_run_round_trip(run, tmp_path):
    save_run(run, tmp_path / "run.mat")
    save_run(run, tmp_path / "run.nc")
    m = scipy.io.loadmat(tmp_path / "run.mat", simplify_cells=True)
    with xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf") as nc:
        for name in ("time", "z", "pitch", "z_ddot", "pitch_ddot", "fz_scm", "scm"):
            assert_array_equal(np.squeeze(m[name]), nc[name].values)  # bit-exact doubles
            assert _text(m["units"][name]) == nc[name].attrs.get("units", "")
            assert _text(m["description"][name]) == nc[name].attrs.get("long_name", "")
        assert m["dims"]["fz_scm"] == "time,scm"
        assert m["fz_scm"].shape == (nc.sizes["time"], nc.sizes["scm"])
        assert m["attrs"]["status"] == nc.attrs["status"] == "ok"
        assert m["attrs"]["v_mps"] == nc.attrs["v_mps"]
    assert m["time"].ndim == 1 and scipy.io.loadmat(tmp_path / "run.mat")["time"].shape[1] == 1
    assert not list(tmp_path.glob("*.part"))


def test_strings_become_cells_and_bad_names_are_refused(tmp_path):
    ds = xr.Dataset({"status": (("a", "b"), np.array([["ok", "touchdown"], ["", "ok"]])),
                     "x": ("a", [1.0, np.nan], {"units": "m"})}, coords={"a": [1, 2]})
    save_mat(ds, tmp_path / "s.mat")
    m = scipy.io.loadmat(tmp_path / "s.mat", simplify_cells=True)
    assert [[_text(c) for c in r] for r in m["status"]] == [["ok", "touchdown"], ["", "ok"]]
    assert np.isnan(m["x"][1]) and m["units"]["x"] == "m"
    with pytest.raises(ValueError, match="MATLAB variable name"):
        mat_dict(xr.Dataset({"_bad": ("a", [1.0])}))
