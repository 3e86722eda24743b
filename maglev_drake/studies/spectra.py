"""Spectral and envelope analysis of simulated responses (paper §5, Figs. 9-11).

Definitions
-----------
Sweep metrics (paper §5.2): ``z_mean`` = mean of z(t), ``z_amp`` = (max z - min z) / 2, and the
same for the pitch gamma. Units are those of the inputs (m, rad).

Amplitude spectrum: the signal, mean removed, is multiplied by a window w (Hann by default),
zero padded to ``pad`` times its length and transformed; the one-sided amplitude is
``2 |X(f)| / sum(w)`` (DC and Nyquist not doubled), so a sinusoid of amplitude A shows a peak of
height A whatever the window (coherent-gain correction). Zero padding only interpolates the
spectrum; the resolution stays 1/T (0.1 Hz for the paper's 10 s records).

Peak interpolation: a parabola through the logarithm of the three spectrum samples around a local
maximum (Gaussian interpolation). The Hann main lobe is close to a Gaussian near its top, and with
8x zero padding the three samples sit within 1/8 of a bin of the peak. Measured on a 10 s,
2000 Hz record (0.1 Hz bins), random phases: an isolated sinusoid anywhere in 1-200 Hz is located
to < 1e-5 Hz and its amplitude to < 1e-5 relative. Two sinusoids 0.37-0.43 Hz (about 4 bins)
apart, as the paper's modes at ~2.0 and ~2.4 Hz, bias each other through the Hann side lobes:
worst errors 1.5e-3 Hz / 0.6 % (equal amplitudes), 3e-3 Hz / 1 % (1:2), 7e-3 Hz / 2 % (1:5,
on the weaker one). Hann side lobes are 31 dB down, so a component below ~3 % of a neighbour
a few bins away cannot be told from a side lobe.

Harmonics: each SCM's force repeats every ground-coil pitch p, so the response has lines at
f_n = n v / p and, because the harmonic amplitudes depend on the height that oscillates at the
modal frequencies lambda_1,2, sidebands at f_n +- lambda_k (paper §5.1).

Beat: the modal band is isolated by a zero-phase Butterworth band-pass (``sosfiltfilt``, default
1-5 Hz); its analytic signal (Hilbert transform) gives the squared envelope
P(t) = |s + i H[s]|^2. For two sinusoids a1 cos(2 pi f1 t), a2 cos(2 pi f2 t),
P = a1^2 + a2^2 + 2 a1 a2 cos(2 pi (f2 - f1) t) exactly: a pure line at the beat frequency
|f2 - f1| for any amplitude ratio (the envelope sqrt(P) itself has harmonics of it). The beat
frequency is the interpolated spectral peak of P (not zero crossings), after dividing out P's
exponential trend. The first and last ``trim_s`` = 1 s, where filter and Hilbert transform have
edge transients, are discarded.

Envelope rate: if both modes decay like exp(sigma t), P(t) = exp(2 sigma t) Q(t) with Q periodic
in the beat period T, so the energy over one beat period E(t) = int_t^{t+T} P obeys
ln E(t + T) - ln E(t) = 2 sigma T exactly, whatever the amplitude ratio. sigma (1/s) is the
mean of that log difference over the record divided by 2T: a log-linear estimate averaged over
beat periods, immune to the beat ripple that biases a straight-line fit of ln P. The envelope
varies like exp(sigma t): negative = decaying. Measured on 10 s records with beats of 0.3-0.5 Hz,
amplitude ratios 1 and 0.3: beat frequency within 2e-3 Hz and sigma within 2e-4 1/s for
|sigma| <= 0.1 1/s; within 3e-3 1/s (1 %) at sigma = -0.3 1/s.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.signal

_MODAL_BAND = (0.5, 10.0)
_BEAT_BAND = (1.0, 5.0)
_TINY = 1e-300


def summary_metrics(z, pitch):
    """Mean and half peak-to-peak amplitude of z(t) and gamma(t) (paper §5.2).

    Parameters
    ----------
    z, pitch : array_like
        Time series of the height and pitch.

    Returns
    -------
    dict
        ``z_mean``, ``z_amp``, ``pitch_mean``, ``pitch_amp`` as floats.
    """
    out = {}
    for name, sig in (("z", z), ("pitch", pitch)):
        sig = np.asarray(sig, dtype=float)
        out[f"{name}_mean"] = float(sig.mean())
        out[f"{name}_amp"] = float(0.5 * (sig.max() - sig.min()))
    return out


def amplitude_spectrum(signal, fs, window="hann", pad=8):
    """One-sided amplitude spectrum, window coherent-gain corrected, mean removed.

    Parameters
    ----------
    signal : array_like
        Uniformly sampled signal.
    fs : float
        Sample rate, Hz.
    window : str or tuple, optional
        Any window accepted by :func:`scipy.signal.get_window`.
    pad : int, optional
        Zero-padding factor: the FFT length is the next fast length >= ``pad * len(signal)``.

    Returns
    -------
    freq : ndarray
        Frequencies, Hz.
    amp : ndarray
        Amplitude in the units of ``signal``: a sinusoid of amplitude A peaks at A.
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    w = scipy.signal.get_window(window, x.size)
    nfft = scipy.fft.next_fast_len(int(pad) * x.size, real=True)
    amp = np.abs(scipy.fft.rfft(x * w, nfft)) * (2.0 / w.sum())
    amp[0] *= 0.5
    if nfft % 2 == 0:
        amp[-1] *= 0.5
    return scipy.fft.rfftfreq(nfft, 1.0 / fs), amp


def _interpolate(freq, amp, i):
    """Gaussian (log-parabolic) interpolation of the local maximum at index ``i``."""
    ym, y0, yp = np.log(np.maximum(amp[i - 1 : i + 2], _TINY))
    curv = ym - 2.0 * y0 + yp
    delta = 0.5 * (ym - yp) / curv if curv < 0 else 0.0
    return (
        float(freq[i] + delta * (freq[i + 1] - freq[i])),
        float(np.exp(y0 - 0.25 * (ym - yp) * delta)),
    )


def find_peaks_spectrum(freq, amp, n=5, fmin=0.0, fmax=np.inf, min_separation_hz=0.0):
    """The ``n`` largest local maxima of a spectrum in [fmin, fmax], interpolated.

    Parameters
    ----------
    freq, amp : array_like
        Uniform frequency grid and amplitude, e.g. from :func:`amplitude_spectrum`.
    n : int, optional
        Number of peaks returned (fewer if fewer exist).
    fmin, fmax : float, optional
        Search band, Hz. Band edges are never reported as peaks.
    min_separation_hz : float, optional
        Of two maxima closer than this, only the larger is kept.

    Returns
    -------
    list of dict
        ``{"freq_hz", "amp"}`` in decreasing amplitude; accuracy as in the module docstring.
    """
    freq = np.asarray(freq, dtype=float)
    amp = np.asarray(amp, dtype=float)
    (band,) = np.nonzero((freq >= fmin) & (freq <= fmax))
    if band.size < 3:
        return []
    df = freq[1] - freq[0]
    distance = max(1, int(np.ceil(min_separation_hz / df)))
    idx, _ = scipy.signal.find_peaks(amp[band], distance=distance)
    idx = band[idx[np.argsort(amp[band][idx])[::-1][:n]]]
    peaks = [_interpolate(freq, amp, i) for i in idx]
    return [{"freq_hz": f, "amp": a} for f, a in peaks]


def modal_peaks(signal, fs, band=_MODAL_BAND):
    """The two largest spectral peaks in the low-frequency (modal) band.

    Parameters
    ----------
    signal : array_like
        Response, e.g. z_ddot(t).
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        Search band, Hz.

    Returns
    -------
    list of dict
        ``{"freq_hz", "amp"}`` sorted by frequency (lambda_1 first).
    """
    freq, amp = amplitude_spectrum(signal, fs)
    peaks = find_peaks_spectrum(freq, amp, n=2, fmin=band[0], fmax=band[1])
    return sorted(peaks, key=lambda p: p["freq_hz"])


def harmonic_peaks(signal, fs, v, pitch, n_max=3, half_width_hz=0.5, modal_hz=None):
    """Spectral lines at the passing frequencies n v / p and their modal sidebands.

    For each n = 1..n_max the expected lines are f_n = n v / p and, if ``modal_hz`` is given,
    f_n +- lambda for each lambda in ``modal_hz``. Each line is searched within
    ``half_width_hz`` of its expected frequency, clipped to half the gap to the nearest other
    expected line so that windows never overlap.

    Parameters
    ----------
    signal : array_like
        Response, e.g. z_ddot(t).
    fs : float
        Sample rate, Hz.
    v : float
        Vehicle speed, m/s.
    pitch : float
        Ground-coil pitch p, m.
    n_max : int, optional
        Highest harmonic order.
    half_width_hz : float, optional
        Largest search half-width, Hz.
    modal_hz : sequence of float, optional
        Modal frequencies lambda_k, Hz, for the sidebands.

    Returns
    -------
    list of dict
        ``{"n", "offset_hz", "f_expected_hz", "freq_hz", "amp"}`` ordered by n, then offset
        (0 for the harmonic line, +-lambda for sidebands): the largest interpolated local maximum
        in the window, or the window's largest sample if it holds no local maximum.
    """
    freq, amp = amplitude_spectrum(signal, fs)
    lam = np.asarray([] if modal_hz is None else modal_hz, dtype=float)
    offsets = np.sort(np.concatenate([[0.0], lam, -lam]))
    gap = np.abs(offsets[:, None] - offsets[None, :]) + np.diag(np.full(offsets.size, np.inf))
    half_widths = np.minimum(half_width_hz, 0.5 * gap.min(axis=1))
    out = []
    for n in range(1, n_max + 1):
        for off, hw in zip(offsets, half_widths):
            fe = n * v / pitch + off
            peaks = find_peaks_spectrum(freq, amp, n=1, fmin=fe - hw, fmax=fe + hw)
            if peaks:
                f, a = peaks[0]["freq_hz"], peaks[0]["amp"]
            else:
                (win,) = np.nonzero(np.abs(freq - fe) <= hw)
                i = win[np.argmax(amp[win])]
                f, a = float(freq[i]), float(amp[i])
            out.append(
                {
                    "n": n,
                    "offset_hz": float(off),
                    "f_expected_hz": float(fe),
                    "freq_hz": f,
                    "amp": a,
                }
            )
    return out


def envelope_power(signal, fs, band=_BEAT_BAND, order=4, trim_s=1.0):
    """Squared Hilbert envelope of the band-passed signal, edges trimmed.

    Parameters
    ----------
    signal : array_like
        Response.
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        Pass band of the zero-phase Butterworth filter, Hz.
    order : int, optional
        Butterworth order (doubled by the forward-backward pass).
    trim_s : float, optional
        Seconds discarded at each end.

    Returns
    -------
    t : ndarray
        Times from the start of the record, s.
    power : ndarray
        P(t) = |analytic signal|^2, in signal units squared.
    """
    x = np.asarray(signal, dtype=float)
    k = int(round(trim_s * fs))
    if x.size - 2 * k < int(2 * fs / band[0]):
        raise ValueError(f"record of {x.size / fs:g} s too short for an envelope: needs more than "
                         f"2 x {trim_s:g} s trimmed + {2 / band[0]:g} s")
    sos = scipy.signal.butter(order, band, btype="bandpass", fs=fs, output="sos")
    padlen = min(x.size - 1, int(3 * fs / band[0]))
    y = scipy.signal.sosfiltfilt(sos, x - x.mean(), padlen=padlen)
    power = np.abs(scipy.signal.hilbert(y)) ** 2
    t = np.arange(x.size) / fs
    return t[k : x.size - k], power[k : x.size - k]


def beat_frequency(signal, fs, band=_BEAT_BAND, trim_s=1.0):
    """Beat frequency: interpolated spectral peak of the squared envelope in the modal band.

    The envelope's exponential trend (rate from a first estimate, see
    :func:`envelope_decay_rate`) is divided out before the spectrum so that a growing or decaying
    beat does not bias the peak. The search runs from 1.5 beats per record up to the band width.

    Parameters
    ----------
    signal : array_like
        Response, e.g. z(t).
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        Pass band around the modal frequencies, Hz.
    trim_s : float, optional
        Seconds discarded at each end of the envelope.

    Returns
    -------
    float
        |f2 - f1|, Hz; NaN when the envelope has no spectral peak.
    """
    t, power = envelope_power(signal, fs, band, trim_s=trim_s)
    return _beat(t, power, fs, band)


def _beat(t, power, fs, band):
    """Beat frequency of an envelope power record, its exponential trend divided out."""
    f_beat = _power_peak(t, power, fs, band)
    if np.isfinite(f_beat):
        rate = _power_rate(power, fs, 1.0 / f_beat)
        f_beat = _power_peak(t, power * np.exp(-2.0 * rate * (t - t[0])), fs, band)
    return f_beat


def _power_peak(t, power, fs, band):
    """Interpolated frequency of the largest peak of the envelope power spectrum."""
    fmin = 1.5 / (t[-1] - t[0])
    freq, amp = amplitude_spectrum(scipy.signal.detrend(power), fs)
    peaks = find_peaks_spectrum(freq, amp, n=1, fmin=fmin, fmax=band[1] - band[0])
    return peaks[0]["freq_hz"] if peaks else float("nan")


def _power_rate(power, fs, period_s):
    """Rate sigma from the growth of the power integrated over ``period_s`` (see module doc)."""
    m = max(1, min((power.size - 1) // 2, int(round(period_s * fs))))
    cum = np.concatenate([[0.0], np.cumsum(power)])
    log_e = np.log(np.maximum(cum[m:] - cum[:-m], _TINY))
    return float(np.mean(log_e[m:] - log_e[:-m]) / (2.0 * m / fs))


def envelope_decay_rate(signal, fs, band=_BEAT_BAND, period_s=None, trim_s=1.0):
    """Exponential growth/decay rate of the modal envelope, 1/s (negative = decaying).

    Parameters
    ----------
    signal : array_like
        Response, e.g. z(t).
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        Pass band around the modal frequencies, Hz.
    period_s : float, optional
        Averaging window: one beat period, 1 / :func:`beat_frequency` by default. If no beat is
        found, a quarter of the record.
    trim_s : float, optional
        Seconds discarded at each end of the envelope.

    Returns
    -------
    float
        sigma such that the envelope varies like exp(sigma t).
    """
    t, power = envelope_power(signal, fs, band, trim_s=trim_s)
    if period_s is None:
        f_beat = _beat(t, power, fs, band)
        period_s = 1.0 / f_beat if np.isfinite(f_beat) else 0.25 * (t[-1] - t[0])
    return _power_rate(power, fs, period_s)


def sample_rate(ds):
    """Sample rate (Hz) of a run's uniform ``time`` coordinate."""
    t = np.asarray(ds["time"], dtype=float)
    return float((t.size - 1) / (t[-1] - t[0]))


def run_summary(ds, modal_hz=None):
    """JSON-serialisable summary of one simulated run.

    Parameters
    ----------
    ds : xarray.Dataset
        Run output with coordinate ``time`` and variables ``z``, ``pitch``, ``z_ddot``,
        ``pitch_ddot`` (optionally ``drag``, ``joule_power``); attributes ``v_mps``, ``mmf_kat``,
        ``model``, ``pitch_m``.
    modal_hz : sequence of float, optional
        Modal frequencies (e.g. Drake's linearisation) for the harmonic sidebands; the modal peaks
        measured in z_ddot are used when omitted.

    Returns
    -------
    dict
        The run's attributes, the four metrics of :func:`summary_metrics`, ``modal_peaks`` and
        ``harmonic_peaks`` of z_ddot and pitch_ddot, ``beat_hz`` and ``envelope_rate_per_s`` of z
        and pitch, and the means of drag and Joule power when present. Only plain Python types.
    """
    fs = sample_rate(ds)
    out = {k: ds.attrs[k] for k in ("model", "v_mps", "mmf_kat", "pitch_m") if k in ds.attrs}
    out = {k: (str(v) if k == "model" else float(v)) for k, v in out.items()}
    out.update(summary_metrics(ds["z"].values, ds["pitch"].values))
    modal = {k: modal_peaks(ds[k].values, fs) for k in ("z_ddot", "pitch_ddot")}
    if modal_hz is None:
        modal_hz = [p["freq_hz"] for p in modal["z_ddot"]]
    out["modal_hz_used"] = [float(f) for f in modal_hz]
    out["modal_peaks"] = modal
    out["harmonic_peaks"] = {
        k: harmonic_peaks(ds[k].values, fs, out["v_mps"], out["pitch_m"], modal_hz=modal_hz)
        for k in ("z_ddot", "pitch_ddot")
    }
    out["beat_hz"] = {k: beat_frequency(ds[k].values, fs) for k in ("z", "pitch")}
    out["envelope_rate_per_s"] = {k: envelope_decay_rate(ds[k].values, fs) for k in ("z", "pitch")}
    for k, unit in (("drag", "n"), ("joule_power", "w")):
        if k in ds:
            out[f"{k}_mean_{unit}"] = float(ds[k].mean())
    return out
