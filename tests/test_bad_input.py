"""The bad inputs of issue 17, each refused before any work with exit status 2 and one line
naming the option: animate's --scale and --from, the coil-offsets CSV format, the damping's
range, and output folders where nothing can be created (checked by creating, not by
``os.access``, which says yes to root)."""

import os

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
