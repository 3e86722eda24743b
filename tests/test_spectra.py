"""Spectral analysis on synthetic signals with known answers (10 s at 2000 Hz, as the paper)."""

import json

import numpy as np
import pytest
import scipy.fft
import scipy.signal
import xarray as xr
from numpy.testing import assert_allclose

from maglev_drake.studies import comfort, spectra

FS = 2000.0
T = np.arange(20000) / FS
V, P = 14.0, 0.36
F_H = V / P  # 38.889 Hz, first passing frequency
F1, F2 = 2.0, 2.4  # the paper's modal frequencies
A1, A2 = 1.0, 0.6
H1, H2 = 0.3, 0.8  # first and second harmonic amplitudes


def cos(a, f, phase=0.0):
    return a * np.cos(2 * np.pi * f * T + phase)


def beat_signal():
    """Two modes plus the first two passing harmonics, phases arbitrary."""
    return cos(A1, F1, 0.3) + cos(A2, F2, 1.1) + cos(H1, F_H, -0.7) + cos(H2, 2 * F_H, 2.0)


def test_summary_metrics_of_sinusoid():
    # 2 Hz at 2000 Hz: samples hit the crests exactly and 20 whole periods average to the offset.
    z = 0.04 + 0.005 * np.sin(2 * np.pi * 2.0 * T)
    pitch = -0.002 + 0.001 * np.cos(2 * np.pi * 2.4 * T)
    m = spectra.summary_metrics(z, pitch)
    assert_allclose([m["z_mean"], m["z_amp"]], [0.04, 0.005], rtol=1e-12)
    # 2.4 Hz: 24 whole periods; crests at t = k/2.4 fall within 1e-4 rad of a sample (cos'' tiny).
    assert_allclose([m["pitch_mean"], m["pitch_amp"]], [-0.002, 0.001], rtol=1e-6)


@pytest.mark.parametrize("window", ["hann", "blackman"])
def test_amplitude_spectrum_on_bin_is_exact(window):
    # 5 Hz is bin 50 of a 10 s record: coherent-gain correction makes the peak equal A exactly
    # (the negative-frequency image is at a zero of both windows' kernels); the mean is removed.
    freq, amp = spectra.amplitude_spectrum(3.0 + cos(2.5, 5.0, 0.4), FS, window=window)
    i = np.argmin(np.abs(freq - 5.0))
    assert_allclose(amp[i], 2.5, rtol=1e-10)
    assert amp[0] < 1e-12



@pytest.mark.parametrize("rows, n, band", [(1, 20000, (0.5, 130.0)), (2, 20001, (0.0, 10.0)),
                                           (3, 16001, (0.19, 4.0)), (1, 999, (900.0, np.inf)),
                                           (2, 999, (0.0, np.inf))])
def test_band_spectrum_is_the_full_spectrum_there(rows, n, band):
    # Chirp-z bins (single rows, DC and Nyquist included; rows paired as one complex signal,
    # scales 1:1e-3), or the real FFT where it is cheaper (the whole band), against the full
    # padded FFT of each row: equal to rounding, <= 1e-12 of the row's largest value (measured
    # < 1e-15).
    x = np.random.default_rng(n).standard_normal((rows, n)) * np.array([[1.0], [1e-3], [30.0]])[:rows]
    freq, amp = spectra.amplitude_spectrum(x, FS, band=band)
    assert freq[0] <= max(band[0], 0.0) and freq[-1] >= min(band[1], FS / 2)
    for r in range(rows):
        f_all, a_all = spectra.amplitude_spectrum(x[r], FS)
        i = np.searchsorted(f_all, freq[0])
        assert_allclose(freq, f_all[i : i + freq.size], rtol=0, atol=0)
        assert_allclose(amp[r], a_all[i : i + freq.size], rtol=0, atol=1e-12 * a_all.max())



def test_band_spectrum_of_a_silent_row_is_zero():
    # A row of zeros is never paired with another: its spectrum stays exactly 0, so no rounding
    # noise can show up as peaks (e.g. a pitch that never moves).
    x = np.stack([beat_signal(), np.zeros(T.size)])
    freq, amp = spectra.amplitude_spectrum(x, FS, band=(0.5, 10.0))
    assert np.all(amp[1] == 0.0) and spectra.find_peaks_spectrum(freq, amp[1]) == []
    assert_allclose(amp[0], spectra.amplitude_spectrum(x[0], FS, band=(0.5, 10.0))[1], rtol=1e-12)


def test_modal_peaks_resolve_close_modes():
    # Module docstring: 4-bin separation biases frequency < 3e-3 Hz and amplitude < 1 % (1:2).
    peaks = spectra.modal_peaks(beat_signal(), FS)
    assert_allclose([p["freq_hz"] for p in peaks], [F1, F2], atol=0.005)
    assert_allclose([p["amp"] for p in peaks], [A1, A2], rtol=0.02)


def test_find_peaks_spectrum_separation_and_edges():
    freq, amp = spectra.amplitude_spectrum(beat_signal(), FS)
    # Within 1 Hz of each other only the larger mode survives.
    peaks = spectra.find_peaks_spectrum(freq, amp, n=5, fmin=1.5, fmax=2.7, min_separation_hz=1.0)
    assert len(peaks) == 1
    assert_allclose(peaks[0]["freq_hz"], F1, atol=0.005)
    # The falling flank of the 2 Hz main lobe (which ends at 2.2 Hz) holds no maximum.
    assert spectra.find_peaks_spectrum(freq, amp, fmin=2.05, fmax=2.15) == []
    # Decreasing amplitude order: the harmonics are the two largest lines above 10 Hz.
    peaks = spectra.find_peaks_spectrum(freq, amp, n=2, fmin=10.0)
    assert_allclose([p["freq_hz"] for p in peaks], [2 * F_H, F_H], atol=1e-4)

    # A plateau (two equal samples) goes to scipy's peak finder: the plateau's left-middle
    # sample 2, its parabola (log 1, log 3, log 3) puts the top half a sample right; then 5,
    # through (log 1, log 2, log 0.5): delta = log 2 / (2 (-3 log 2)) = -1/6.
    flat = np.array([0.0, 1.0, 3.0, 3.0, 1.0, 2.0, 0.5])
    peaks = spectra.find_peaks_spectrum(np.arange(7.0), flat)
    assert_allclose([p["freq_hz"] for p in peaks], [2.5, 5 - 1 / 6], rtol=1e-14)

def test_harmonic_lines():
    # Isolated lines: interpolation error < 1e-5 Hz and 1e-5 relative (module docstring);
    # the 2 Hz modes leak < 1e-4 of their amplitude 37 Hz away.
    lines = spectra.harmonic_peaks(beat_signal(), FS, V, P, n_max=3)
    assert [d["n"] for d in lines] == [1, 2, 3]
    assert_allclose([d["f_expected_hz"] for d in lines], F_H * np.arange(1, 4), rtol=1e-14)
    assert_allclose([d["freq_hz"] for d in lines[:2]], [F_H, 2 * F_H], atol=1e-3)
    assert_allclose([d["amp"] for d in lines[:2]], [H1, H2], rtol=1e-3)
    # No third harmonic: what is found there is leakage, far below the lines.
    assert lines[2]["amp"] < 1e-3 * H1


def test_harmonic_sidebands():
    # Sidebands 2.0 and 2.4 Hz either side of 2 v/p, 0.4 Hz apart: same bias as the modes.
    sb = {-F2: 0.05, -F1: 0.1, F1: 0.2, F2: 0.15}
    x = cos(H2, 2 * F_H) + sum(cos(a, 2 * F_H + off, off) for off, a in sb.items())
    lines = spectra.harmonic_peaks(x, FS, V, P, n_max=2, modal_hz=[F1, F2])
    second = [d for d in lines if d["n"] == 2]
    assert_allclose([d["offset_hz"] for d in second], [-F2, -F1, 0.0, F1, F2])
    assert_allclose([d["freq_hz"] for d in second], 2 * F_H + np.array([-F2, -F1, 0, F1, F2]),
                    atol=0.01)
    assert_allclose([d["amp"] for d in second], [0.05, 0.1, H2, 0.2, 0.15], rtol=0.03)


@pytest.mark.parametrize("a2", [A1, 0.3])
def test_beat_frequency(a2):
    # Squared envelope is a pure line at |f2 - f1| for any amplitude ratio; measured error < 2e-3.
    x = 0.04 + cos(A1, F1, 0.3) + cos(a2, F2, 1.1) + cos(H2, 2 * F_H)
    assert_allclose(spectra.beat_frequency(x, FS), F2 - F1, atol=0.02)


@pytest.mark.parametrize("sigma", [-0.2, 0.08])
def test_envelope_rate_of_exponential_beat(sigma):
    # Exact for equal modal rates up to filter edge effects (measured < 1 % at |sigma| <= 0.3).
    x = np.exp(sigma * T) * (cos(A1, F1, 0.3) + cos(A2, F2, 1.1)) + cos(H2, 2 * F_H)
    assert_allclose(spectra.envelope_decay_rate(x, FS), sigma, rtol=0.05)
    assert_allclose(spectra.beat_frequency(x, FS), F2 - F1, atol=0.02)


def test_envelope_rate_of_steady_beat_is_zero():
    # A steady beat: the energy per beat period is constant (ripple-free to < 1e-3 1/s).
    assert abs(spectra.envelope_decay_rate(beat_signal(), FS)) < 1e-3


def synthetic_run():
    """A Dataset shaped like the runner's output: modes in z and pitch, harmonics in z_ddot."""
    w1, w2, wh = 2 * np.pi * F1, 2 * np.pi * F2, 2 * np.pi * 2 * F_H
    z = 0.041 + 0.004 * np.cos(w1 * T) + 0.003 * np.cos(w2 * T) + 1e-5 * np.cos(wh * T)
    pitch = -0.001 + 0.002 * np.cos(w1 * T + 1) + 0.003 * np.cos(w2 * T)
    z_ddot = -(0.004 * w1**2 * np.cos(w1 * T) + 0.003 * w2**2 * np.cos(w2 * T)
               + 1e-5 * wh**2 * np.cos(wh * T))
    pitch_ddot = -(0.002 * w1**2 * np.cos(w1 * T + 1) + 0.003 * w2**2 * np.cos(w2 * T))
    return xr.Dataset(
        {
            "z": ("time", z),
            "pitch": ("time", pitch),
            "z_ddot": ("time", z_ddot),
            "pitch_ddot": ("time", pitch_ddot),
            "fz_scm": (("time", "scm"), -7200.0 + np.zeros((T.size, 4))),
            "drag": ("time", np.full(T.size, 350.0)),
        },
        coords={"time": T, "scm": [1, 2, 3, 4]},
        attrs={"v_mps": V, "mmf_kat": 310.0, "model": "table", "pitch_m": P},
    )


def test_run_summary():
    ds = synthetic_run()
    s = spectra.run_summary(ds)
    json.dumps(s)  # plain Python types only
    assert s["model"] == "table"
    # Whole periods of the modes; the 777.8 cycles of the 1e-5 m harmonic average to < 1e-8 m.
    assert_allclose([s["z_mean"], s["pitch_mean"]], [0.041, -0.001], rtol=0, atol=1e-8)
    # The beat's crest at t = 0 (and 5 s): all cosines at +1.
    assert_allclose(ds["z"].max(), 0.041 + 0.007 + 1e-5, rtol=1e-12)
    assert s["z_amp"] == 0.5 * float(ds["z"].max() - ds["z"].min())
    assert_allclose(s["modal_hz_used"], [F1, F2], atol=0.005)
    assert_allclose([p["amp"] for p in s["modal_peaks"]["pitch_ddot"]],
                    [0.002 * (2 * np.pi * F1) ** 2, 0.003 * (2 * np.pi * F2) ** 2], rtol=0.02)
    zl = [d for d in s["harmonic_peaks"]["z_ddot"] if d["n"] == 2 and d["offset_hz"] == 0]
    assert_allclose(zl[0]["amp"], 1e-5 * (2 * np.pi * 2 * F_H) ** 2, rtol=1e-3)
    assert len(s["harmonic_peaks"]["z_ddot"]) == 3 * 5
    assert_allclose(list(s["beat_hz"].values()), [F2 - F1] * 2, atol=0.02)
    assert_allclose(list(s["envelope_rate_per_s"].values()), [0.0, 0.0], atol=1e-3)
    assert s["drag_mean_n"] == 350.0
    assert "joule_power_mean_w" not in s


def test_short_record_gives_a_clear_error():
    fs = 2000.0
    t = np.arange(0, 2.0, 1 / fs)
    with pytest.raises(ValueError, match="too short"):
        spectra.beat_frequency(np.sin(2 * np.pi * 2 * t), fs)


# The previous implementation, kept as the reference for the fast evaluation: every spectrum
# the full 8x padded real FFT, scipy's peak finder, Hilbert transform and detrend, one call per
# quantity (so the same spectra and envelopes were computed again), comfort one FFT per station.
def _ref_spectrum(x, fs):
    x = x - x.mean()
    w = scipy.signal.get_window("hann", x.size)
    nfft = scipy.fft.next_fast_len(8 * x.size, real=True)
    amp = np.abs(scipy.fft.rfft(x * w, nfft)) * (2.0 / w.sum())
    amp[0] *= 0.5
    if nfft % 2 == 0:
        amp[-1] *= 0.5
    return scipy.fft.rfftfreq(nfft, 1.0 / fs), amp


def _ref_peaks(freq, amp, n, fmin, fmax):
    (band,) = np.nonzero((freq >= fmin) & (freq <= fmax))
    idx, _ = scipy.signal.find_peaks(amp[band], distance=1)
    out = []
    for i in band[idx[np.argsort(amp[band][idx])[::-1][:n]]]:
        ym, y0, yp = np.log(np.maximum(amp[i - 1 : i + 2], 1e-300))
        curv = ym - 2.0 * y0 + yp
        d = 0.5 * (ym - yp) / curv if curv < 0 else 0.0
        out.append([freq[i] + d * (freq[i + 1] - freq[i]), np.exp(y0 - 0.25 * (ym - yp) * d)])
    return out


def _ref_harmonics(x, fs, v, p, lam):
    freq, amp = _ref_spectrum(x, fs)
    offsets = np.sort(np.concatenate([[0.0], lam, -lam]))
    gap = np.abs(offsets[:, None] - offsets[None, :]) + np.diag(np.full(offsets.size, np.inf))
    out = []
    for n in (1, 2, 3):
        for off, hw in zip(offsets, np.minimum(0.5, 0.5 * gap.min(axis=1))):
            fe = n * v / p + off
            peaks = _ref_peaks(freq, amp, 1, fe - hw, fe + hw)
            if not peaks:
                (win,) = np.nonzero(np.abs(freq - fe) <= hw)
                i = win[np.argmax(amp[win])]
                peaks = [[freq[i], amp[i]]]
            out.append([n, off, fe, *peaks[0]])
    return out


def _ref_rate(power, fs, period_s):
    m = max(1, min((power.size - 1) // 2, int(round(period_s * fs))))
    cum = np.concatenate([[0.0], np.cumsum(power)])
    log_e = np.log(np.maximum(cum[m:] - cum[:-m], 1e-300))
    return np.mean(log_e[m:] - log_e[:-m]) / (2.0 * m / fs)


def _ref_beat_rate(x, fs):
    sos = scipy.signal.butter(4, (1.0, 5.0), btype="bandpass", fs=fs, output="sos")
    y = scipy.signal.sosfiltfilt(sos, x - x.mean(), padlen=min(x.size - 1, int(3 * fs)))
    k = int(round(fs))
    power = (np.abs(scipy.signal.hilbert(y)) ** 2)[k : x.size - k]
    t = (np.arange(x.size) / fs)[k : x.size - k]

    def peak(p):
        freq, amp = _ref_spectrum(scipy.signal.detrend(p), fs)
        peaks = _ref_peaks(freq, amp, 1, 1.5 / (t[-1] - t[0]), 4.0)
        return peaks[0][0] if peaks else np.nan

    f = peak(power)
    if np.isfinite(f):
        f = peak(power * np.exp(-2.0 * _ref_rate(power, fs, 1.0 / f) * (t - t[0])))
    return f, _ref_rate(power, fs, 1.0 / f if np.isfinite(f) else 0.25 * (t[-1] - t[0]))


def _ref_comfort(a, fs):
    f, amp, power = comfort._lines(a, fs)
    wz = comfort.SPERLING_FACTOR * np.sum(amp[1:] ** 3 * comfort.sperling_correction(f[1:])
                                          / f[1:]) ** 0.1
    return wz, np.sqrt(np.sum(np.abs(comfort.wk_weighting(f)) ** 2 * power))


@pytest.fixture(scope="module")
def real_runs():
    from maglev_drake.config import load_config
    from maglev_drake.studies.simulate import simulate

    cfg = load_config()
    return {m: simulate(cfg, m, 14.0, 310.0, 40.0).dataset for m in ("table", "coupled")}


@pytest.mark.slow
@pytest.mark.parametrize("model, modal_hz", [("table", None), ("table", [2.0, 2.4]),
                                             ("coupled", None)])
def test_run_summary_equals_the_full_fft_reference_on_real_runs(real_runs, model, modal_hz):
    # The chirp-z bins, the paired rows, the one-FFT Hilbert transform and the closed-form
    # detrend change only rounding: measured <= 1e-12 relative on these runs, and over the
    # 189-case sweep (bench/bench_summary.py) <= 1e-12 relative in every number but the
    # envelope rates, whose difference is <= 3e-16 1/s absolute (a mean of log differences:
    # relative 4e-9 on a rate of ~1e-7 1/s). Rates get that absolute floor, with margin.
    ds = real_runs[model]
    fs = spectra.sample_rate(ds)
    s = spectra.run_summary(ds, modal_hz)
    v, p = ds.attrs["v_mps"], ds.attrs["pitch_m"]
    for k in ("z_ddot", "pitch_ddot"):
        freq, amp = _ref_spectrum(ds[k].values, fs)
        ref = sorted(_ref_peaks(freq, amp, 2, 0.5, 10.0))
        assert_allclose([[d["freq_hz"], d["amp"]] for d in s["modal_peaks"][k]], ref, rtol=1e-9)
    lam = np.asarray(s["modal_hz_used"])
    for k in ("z_ddot", "pitch_ddot"):
        got = [[d[f] for f in ("n", "offset_hz", "f_expected_hz", "freq_hz", "amp")]
               for d in s["harmonic_peaks"][k]]
        assert_allclose(got, _ref_harmonics(ds[k].values, fs, v, p, lam), rtol=1e-9)
    for k in ("z", "pitch"):
        f, rate = _ref_beat_rate(ds[k].values, fs)
        if s["beat_reason"][k]:   # the coupled run's 0.236 Hz beat: 1.9 periods in 8 s
            lam = np.diff(sorted(s["modal_hz_used"])).min()
            assert s["beat_hz"][k] is None and (float(ds.time[-1]) - 2.0) * min(f, lam) < 2
        else:
            assert_allclose(s["beat_hz"][k], f, rtol=1e-9)
        assert_allclose(s["envelope_rate_per_s"][k], rate, rtol=1e-9, atol=1e-12)
    got = comfort.comfort_indices(ds.z_ddot.values, ds.pitch_ddot.values, fs, ds.attrs["scm_x_m"])
    acc = comfort.body_accelerations(ds.z_ddot.values, ds.pitch_ddot.values, ds.attrs["scm_x_m"])
    for loc in comfort.LOCATIONS:
        assert_allclose([got[loc]["sperling_wz"], got[loc]["iso_aw_mps2"]],
                        _ref_comfort(acc[loc], fs), rtol=1e-9)
