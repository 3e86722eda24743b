"""Figure functions on a synthetic run: files written, axes labelled, markers where expected."""

import numpy as np
import pytest
import xarray as xr
from numpy.testing import assert_allclose

from maglev_drake.output import plots_run as plots

FS, V, P = 2000.0, 14.0, 0.36
T = np.arange(20000) / FS
MODAL = [2.03, 2.41]


def synthetic_run(model="table", scale=1.0):
    """Beat of 2.0 and 2.4 Hz in z and pitch, a second passing harmonic in z_ddot."""
    w1, w2, wh = 2 * np.pi * 2.0, 2 * np.pi * 2.4, 2 * np.pi * 2 * V / P
    z = 0.041 + scale * (0.004 * np.cos(w1 * T) + 0.003 * np.cos(w2 * T))
    pitch = -0.001 + scale * (0.002 * np.cos(w1 * T) - 0.003 * np.cos(w2 * T))
    z_ddot = -scale * (0.004 * w1**2 * np.cos(w1 * T) + 0.003 * w2**2 * np.cos(w2 * T))
    z_ddot = z_ddot + 0.05 * np.cos(wh * T)
    pitch_ddot = -scale * (0.002 * w1**2 * np.cos(w1 * T) - 0.003 * w2**2 * np.cos(w2 * T))
    return xr.Dataset(
        {
            "z": ("time", z),
            "pitch": ("time", pitch),
            "z_ddot": ("time", z_ddot),
            "pitch_ddot": ("time", pitch_ddot),
            "fz_scm": (("time", "scm"), np.full((T.size, 4), -7200.0)),
        },
        coords={"time": T, "scm": [1, 2, 3, 4]},
        attrs={"v_mps": V, "mmf_kat": 310.0, "model": model, "pitch_m": P},
    )


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.mark.parametrize(
    "func, ylabels",
    [
        (plots.plot_time_response, ["z (mm)", r"$\gamma$ (mrad)"]),
        (plots.plot_accelerations, [r"$\ddot z$ (m/s$^2$)", r"$\ddot\gamma$ (rad/s$^2$)"]),
    ],
)
def test_time_figures(tmp_path, func, ylabels):
    ds = synthetic_run()
    fig = func(ds, path=tmp_path / "f.png")
    assert_png(tmp_path / "f.png")
    assert [ax.get_ylabel() for ax in fig.axes] == ylabels
    assert fig.axes[-1].get_xlabel() == "time t (s)"
    assert "v = 14.0 m/s, MMF = 310 kAt, table model" in fig.get_suptitle()
    # The height is drawn in mm: first sample 41 + 4 + 3 mm.
    if func is plots.plot_time_response:
        z_line, mean_line = fig.axes[0].get_lines()
        assert_allclose(z_line.get_ydata()[0], 48.0, rtol=1e-12)
        # The dashed mean: 41 mm, whole periods of both modes.
        assert_allclose(mean_line.get_ydata(), [41.0, 41.0], rtol=1e-9)


def vertical_markers(ax):
    """x positions of axvline markers (two-point lines spanning the axes)."""
    return sorted(line.get_xdata()[0] for line in ax.get_lines() if len(line.get_xdata()) == 2)


def test_plot_spectra_markers(tmp_path):
    fig = plots.plot_spectra(synthetic_run(), modal_hz=MODAL, path=tmp_path / "s.png")
    assert_png(tmp_path / "s.png")
    low_z, full_z = fig.axes[0], fig.axes[1]
    assert_allclose(vertical_markers(low_z), MODAL)
    assert low_z.get_xlim() == (0.0, 5.0) and full_z.get_yscale() == "log"
    # n v/p = 38.9 n Hz below 200 Hz: n = 1..5; sidebands +-2.03, +-2.41 around each.
    fn = V / P * np.arange(1, 6)
    side = (fn[:, None] + np.array([-2.41, -2.03, 2.03, 2.41])).ravel()
    assert_allclose(vertical_markers(full_z), np.sort(np.concatenate([fn, side])))
    # The spectrum line peaks at the harmonic's amplitude (coherent-gain-corrected Hann; the
    # 77.8 Hz line falls between samples of the 8x padded grid: scalloping < 0.1 %).
    freq, amp = full_z.get_lines()[0].get_data()
    assert_allclose(amp[(freq > 70) & (freq < 85)].max(), 0.05, rtol=2e-3)


def test_plot_spectra_without_modes(tmp_path):
    fig = plots.plot_spectra(synthetic_run())
    assert vertical_markers(fig.axes[0]) == []
    assert_allclose(vertical_markers(fig.axes[1]), V / P * np.arange(1, 6))


@pytest.mark.slow
def test_plot_compare(tmp_path):
    a, b = synthetic_run("table"), synthetic_run("coupled", scale=0.5)
    fig = plots.plot_compare(a, b, ["table", "coupled"], path=tmp_path / "c.png",
                             modal_hz=MODAL)
    assert_png(tmp_path / "c.png")
    assert len(fig.axes) == 6
    assert "table vs coupled: v = 14.0 m/s, MMF = 310 kAt" in fig.get_suptitle()
    z_ax = fig.axes[0]
    assert [t.get_text() for t in z_ax.get_legend().get_texts()] == ["table", "coupled"]
    # Run b's beat is half as deep around the same 41 mm mean.
    za, zb = (line.get_ydata() for line in z_ax.get_lines())
    assert_allclose(zb - 41.0, 0.5 * (za - 41.0), rtol=1e-9, atol=1e-12)
