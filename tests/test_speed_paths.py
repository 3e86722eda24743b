"""The fast paths of the commands a user waits for give the reference's numbers to the bit.

The summary's filters (:mod:`maglev_drake.studies.filters`) replace four scipy.signal calls so
that a run's summary does not import scipy.signal (and scipy.stats); the record's cubic Hermite
(:func:`maglev_drake.studies.step_log.cubic_hermite`) replaces scipy.interpolate's
CubicHermiteSpline. Each does scipy's arithmetic in scipy's order, so the oracle is scipy itself
with tolerance zero: any difference is a change of arithmetic, not rounding noise we accept.
The import test checks that a whole compiled run imports neither module (they cost it ~1 s of
a core).
"""

import subprocess
import sys

import numpy as np
import pytest
import scipy.signal
from scipy.interpolate import CubicHermiteSpline

from maglev_drake.studies import filters
from maglev_drake.studies.run_loop import interpolant
from maglev_drake.studies.step_log import cubic_hermite


@pytest.mark.parametrize("n", [7, 1000, 20001])
def test_hann_is_scipys(n):
    assert np.array_equal(filters.hann(n), scipy.signal.get_window("hann", n))


@pytest.mark.parametrize("order", [2, 4, 6])
@pytest.mark.parametrize("fs", [200.0, 1234.5, 2000.0])
@pytest.mark.parametrize("band", [(1.0, 5.0), (0.5, 10.0), (2.0, 3.0)])
def test_butter_bandpass_is_scipys(order, fs, band):
    ref = scipy.signal.butter(order, band, btype="bandpass", fs=fs, output="sos")
    assert np.array_equal(filters.butter_bandpass(order, band, fs), ref)


def test_odd_butterworth_order_is_refused():
    with pytest.raises(ValueError, match="even"):
        filters.butter_bandpass(3, (1.0, 5.0), 2000.0)


@pytest.mark.parametrize("padlen", [0, 6000, 20000])
def test_sosfiltfilt_is_scipys(padlen):
    """Two rows (a growing 2 Hz beat plus noise, and noise), the beat band-pass of the summary;
    the filter passes the band (not identically zero) and is zero-phase (a pure 3 Hz line
    stays in phase: its peak samples do not move)."""
    fs = 2000.0
    t = np.arange(20001) / fs
    rng = np.random.default_rng(1)
    x = np.stack([np.exp(0.05 * t) * np.cos(2 * np.pi * 2.0 * t) + 0.1 * rng.normal(size=t.size),
                  rng.normal(size=t.size)])
    sos = filters.butter_bandpass(4, (1.0, 5.0), fs)
    got = filters.sosfiltfilt(sos, x, padlen)
    assert np.array_equal(got, scipy.signal.sosfiltfilt(sos, x, padlen=padlen, axis=-1))
    line = np.cos(2 * np.pi * 3.0 * t)
    y = filters.sosfiltfilt(sos, line, 6000)
    mid = slice(4000, 16000)
    assert np.abs(y[mid] - line[mid]).max() < 0.05   # pass band: gain ~1, phase 0


def test_find_peaks_is_scipys():
    """Random and random-walk records, every minimum distance 1..40 (no plateaus)."""
    rng = np.random.default_rng(0)
    for k in range(400):
        a = rng.normal(size=int(rng.integers(3, 300)))
        a = a.cumsum() if k % 2 else a
        d = int(rng.integers(1, 40))
        ref, _ = scipy.signal.find_peaks(a, distance=d)
        assert np.array_equal(filters.find_peaks(a, d), ref)


def test_cubic_hermite_is_scipys():
    """Uneven knots, values and derivatives of 7 columns, at 20 000 times including both ends;
    through :func:`interpolant` the cubic columns are the same, a scalar time too."""
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.001, 0.01, 500))
    x, xd = rng.normal(size=(500, 7)), 30 * rng.normal(size=(500, 7))
    tt = np.sort(rng.uniform(t[0], t[-1], 20000))
    tt[0], tt[-1] = t[0], t[-1]
    ref = CubicHermiteSpline(t, x, xd, axis=0)(tt)
    assert np.array_equal(cubic_hermite(t, x, xd, tt), ref)
    spline = interpolant(t, x, xd, [(0, 3), (1, 4)])
    rest = [2, 3, 4, 5, 6]
    assert np.array_equal(spline(tt)[:, rest], ref[:, rest])
    assert np.array_equal(spline(tt[1234]), spline(tt[1234:1235])[0])


@pytest.mark.parametrize("start", ["profile", "steady"])
def test_compiled_run_imports_neither_scipy_signal_nor_interpolate(start):
    """A compiled run with its summary, from rest on the wheels with a speed profile (the whole
    run) or at 14 m/s from the steady currents (a sweep case: their kernel's filter is
    :mod:`maglev_drake.em.relaxation_kernel`), leaves scipy.signal, scipy.stats and
    scipy.interpolate unimported."""
    kw, z0 = {"profile": ("profile=SpeedProfile.parse('--profile', '0:0,3:8,4:8', cfg)", None),
              "steady": ("v=14.0", 40.0)}[start]
    code = ("import sys\n"
            "from maglev_drake.config import load_config\n"
            "from maglev_drake.speed_profile import SpeedProfile\n"
            "from maglev_drake.studies.simulate import run_summary, run_vehicle\n"
            "from maglev_drake.vehicle_model import describe\n"
            "cfg = load_config()\n"
            f"vehicle = describe(cfg, 'coupled', 3, engine='compiled', {kw})\n"
            f"run = run_vehicle(vehicle, 310.0, {z0}, 4.0)\n"
            "s = run_summary(run)\n"
            "assert s['status'] == 'ok', s['status']\n"
            "print(sorted(m for m in ('scipy.signal', 'scipy.stats', 'scipy.interpolate')"
            " if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
