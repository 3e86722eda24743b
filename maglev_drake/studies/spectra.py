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

Resolution (what a record cannot tell, reported as null with a reason, never as a number): two
spectral lines closer than the Hann main lobe's half-width 2 / T merge into one peak, so the
modal search keeps only the larger of two maxima closer than 2 / T (``resolution_hz``) and
``modal_peaks_reason`` says when the given modes are closer than that. A beat needs two beat
periods in the trimmed envelope, T_env min(f_beat, |f2 - f1|) >= 2 with f2 - f1 from the modes
(:func:`beat_reason`); otherwise ``beat_hz`` is null and ``beat_reason`` says why and how long a
run resolves it (a ~0.33 Hz beat: 8 s; a 4 s run's envelope peak is not the beat).

Envelope rate: if both modes decay like exp(sigma t), P(t) = exp(2 sigma t) Q(t) with Q periodic
in the beat period T, so the energy over one beat period E(t) = int_t^{t+T} P obeys
ln E(t + T) - ln E(t) = 2 sigma T exactly, whatever the amplitude ratio. sigma (1/s) is the
mean of that log difference over the record divided by 2T: a log-linear estimate averaged over
beat periods, immune to the beat ripple that biases a straight-line fit of ln P. The envelope
varies like exp(sigma t): negative = decaying. Measured on 10 s records with beats of 0.3-0.5 Hz,
amplitude ratios 1 and 0.3: beat frequency within 2e-3 Hz and sigma within 2e-4 1/s for
|sigma| <= 0.1 1/s; within 3e-3 1/s (1 %) at sigma = -0.3 1/s.

Evaluation (the numbers above, computed cheaply): each spectrum is taken once per signal and
shared by the modal and harmonic searches, and the envelope once per signal for the beat and the
rate. Only the bins searched are evaluated, on the padded grid f_k = k fs / nfft itself: the
chirp-z (Bluestein) identity k j = (k^2 + j^2 - (j - k)^2) / 2 turns the padded DFT at bins
k0..k0+m-1 into one convolution of length next_fast_len(n + m - 1) instead of a real FFT of
nfft = next_fast_len(pad n) (162 000 points for 20 001 samples), with the chirp phases reduced
modulo 2 nfft in integers so that they stay exact for long records; two real rows (z_ddot and
pitch_ddot, the two envelopes) share one complex transform. Agreement with the full padded FFT is
a rounding matter (tests/test_spectra.py: <= 1e-12 relative on real runs). Windows, chirps and
Butterworth sections are cached per length; :func:`amplitude_spectrum` and
:func:`envelope_power` take signals along the last axis (several rows at once).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.fft

from maglev_drake.studies import filters

_MODAL_BAND = (0.5, 10.0)
_BEAT_BAND = (1.0, 5.0)
_N_HARMONICS = 3
_HALF_WIDTH_HZ = 0.5
_TINY = 1e-300
_TRIM_S = 1.0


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


@functools.lru_cache(maxsize=16)
def _window(window, n):
    """Window of length ``n`` (read-only) and its coherent-gain factor 2 / sum(w)."""
    if window == "hann":   # scipy.signal (~0.9 s to import) only for another window
        w = filters.hann(n)
    else:
        import scipy.signal

        w = scipy.signal.get_window(window, n)
    w.flags.writeable = False
    return w, 2.0 / w.sum()


@functools.lru_cache(maxsize=32)
def _chirp(n, nfft, k0, length):
    """Bluestein factors for the length-``nfft`` DFT of ``n`` samples at bins k0, k0 + 1, ...

    X[k0 + j] = post[j] sum_i (x[i] pre[i]) h[j - i] with W = exp(-2 pi i / nfft),
    pre[i] = W^(i k0 + i^2 / 2), h[d] = W^(-d^2 / 2), post[j] = W^(j^2 / 2); the convolution is
    circular over ``length`` >= n + m - 1. Phases are reduced modulo 2 nfft in integers.
    """
    two = 2 * nfft
    i = np.arange(n, dtype=np.int64)
    pre = np.exp((-1j * np.pi / nfft) * ((i * i + 2 * k0 * i) % two))
    d = np.arange(-(n - 1), length - n + 1, dtype=np.int64)
    h = np.empty(length, complex)
    h[d % length] = np.exp((1j * np.pi / nfft) * ((d * d) % two))
    j = np.arange(length - n + 1, dtype=np.int64)
    post = np.exp((-1j * np.pi / nfft) * ((j * j) % two))
    out = pre, scipy.fft.fft(h), post
    for a in out:
        a.flags.writeable = False
    return out


def _czt(z, nfft, k0, m, length):
    """Bins k0 .. k0 + m - 1 (k0 may be negative) of the length-``nfft`` DFT of the rows ``z``."""
    pre, kernel, post = _chirp(z.shape[-1], nfft, k0, length)
    conv = scipy.fft.ifft(scipy.fft.fft(z * pre, length, axis=-1) * kernel, axis=-1)
    return conv[..., :m] * post[:m]


def _padded_dft(y, nfft, k0, m):
    """Bins k0 .. k0 + m - 1 of the real rows ``y`` zero padded to ``nfft`` and transformed.

    Rows go in pairs as one complex signal u = y_a / s_a + i y_b / s_b (s: each row's largest
    magnitude, so that neither drowns the other's rounding) over the bins -(k0 + m - 1) ..
    k0 + m - 1; then Y_a(k) = s_a (U(k) + conj U(-k)) / 2 and Y_b(k) = s_b (U(k) - conj U(-k)) / 2i.
    """
    shape, n = y.shape, y.shape[-1]
    rows = y.reshape(-1, n)
    # Complex FFT points per row: a pair shares one transform pair of length n + 2 (k0 + m) - 2,
    # a single row needs a pair of length n + m - 1; the real FFT of nfft costs ~ nfft / 2.
    span = 2 * (k0 + m) - 1
    scale = np.max(np.abs(rows), axis=-1)
    # A NaN stays in its row and an all-zero row keeps its exact zeros (no partner's rounding).
    paired = (rows.shape[0] % 2 == 0 and np.all(np.isfinite(scale) & (scale > 0))
              and scipy.fft.next_fast_len(n + span - 1) < 2 * scipy.fft.next_fast_len(n + m - 1))
    if not paired:
        span = m
    length = scipy.fft.next_fast_len(n + span - 1)
    if length * (1 if paired else 2) > nfft // 2:
        return scipy.fft.rfft(y, nfft, axis=-1)[..., k0 : k0 + m]
    if not paired:
        return _czt(y, nfft, k0, m, length)
    sa, sb = scale[0::2, None], scale[1::2, None]
    u = _czt(rows[0::2] / sa + 1j * (rows[1::2] / sb), nfft, -(k0 + m - 1), span, length)
    pos, neg = u[:, k0 + m - 1 + k0 :], np.conj(u[:, m - 1 :: -1])
    out = np.empty((rows.shape[0], m), complex)
    out[0::2] = 0.5 * sa * (pos + neg)
    out[1::2] = -0.5j * sb * (pos - neg)
    return out.reshape(*shape[:-1], m)


def amplitude_spectrum(signal, fs, window="hann", pad=8, band=None):
    """One-sided amplitude spectrum, window coherent-gain corrected, mean removed.

    Parameters
    ----------
    signal : array_like
        Uniformly sampled signal, along the last axis (rows transformed independently).
    fs : float
        Sample rate, Hz.
    window : str or tuple, optional
        Any window accepted by :func:`scipy.signal.get_window`.
    pad : int, optional
        Zero-padding factor: the FFT length is the next fast length >= ``pad * len(signal)``.
    band : (float, float), optional
        Only the bins of the same grid from two below ``band[0]`` to two above ``band[1]``
        (clipped to [0, fs / 2]), evaluated by a chirp-z transform (module docstring).

    Returns
    -------
    freq : ndarray
        Frequencies, Hz.
    amp : ndarray
        Amplitude in the units of ``signal``: a sinusoid of amplitude A peaks at A.
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean(axis=-1, keepdims=True)
    w, gain = _window(window, x.shape[-1])
    nfft = scipy.fft.next_fast_len(int(pad) * x.shape[-1], real=True)
    df = 1.0 / (nfft * (1.0 / fs))  # as scipy.fft.rfftfreq
    k0, k1 = 0, nfft // 2
    if band is not None:
        k0 = int(np.clip(np.floor(band[0] / df) - 2, 0, k1))
        if np.isfinite(band[1]):
            k1 = int(np.clip(np.ceil(band[1] / df) + 2, k0, k1))
    amp = np.abs(_padded_dft(x * w, nfft, k0, k1 - k0 + 1)) * gain
    if k0 == 0:
        amp[..., 0] *= 0.5
    if nfft % 2 == 0 and k1 == nfft // 2:
        amp[..., -1] *= 0.5
    return np.arange(k0, k1 + 1) * df, amp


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
        Uniform, increasing frequency grid and amplitude, e.g. from :func:`amplitude_spectrum`.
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
    lo, hi = np.searchsorted(freq, fmin, "left"), np.searchsorted(freq, fmax, "right")
    if hi - lo < 3:
        return []
    a = amp[lo:hi]
    distance = max(1, int(np.ceil(min_separation_hz / (freq[1] - freq[0]))))
    if not np.any(a[1:] == a[:-1]):  # scipy's maxima, without plateaus
        idx = filters.find_peaks(a, distance)
    else:
        import scipy.signal

        idx, _ = scipy.signal.find_peaks(a, distance=distance)
    idx = lo + idx[np.argsort(a[idx])[::-1][:n]]
    peaks = [_interpolate(freq, amp, i) for i in idx]
    return [{"freq_hz": f, "amp": a} for f, a in peaks]


def _modal(freq, amp, band, resolution_hz=0.0):
    peaks = find_peaks_spectrum(freq, amp, n=2, fmin=band[0], fmax=band[1],
                                min_separation_hz=resolution_hz)
    return sorted(peaks, key=lambda p: p["freq_hz"])


def resolution(duration_s):
    """Frequency resolution of a Hann-windowed record of ``duration_s`` seconds, Hz.

    Two lines closer than the Hann main lobe's half-width 2 / T merge into one peak (zero
    padding interpolates, it does not resolve), so this is the closest pair the modal search
    reports as two peaks.

    Examples
    --------
    >>> resolution(10.0)
    0.2
    """
    return 2.0 / float(duration_s)


def beat_reason(f_beat, envelope_s, modal_hz=()):
    """Why a measured beat cannot be trusted, or None when the record resolves it.

    The beat is |f2 - f1| of the two modes in the beat band. Its envelope must hold at least two
    beat periods: T_env min(f_beat, |f2 - f1|) >= 2, the modes' difference taken from
    ``modal_hz`` when it has two frequencies in the beat band (a short record's envelope peak can
    sit anywhere above 1.5 / T_env: a 4 s run at 14 m/s shows 1.6 Hz for a 0.33 Hz beat).

    Parameters
    ----------
    f_beat : float
        Envelope-spectrum peak, Hz (NaN: none found).
    envelope_s : float
        Length of the trimmed envelope record, s.
    modal_hz : sequence of float, optional
        Modal frequencies, Hz (the model's or the record's peaks).

    Returns
    -------
    str or None
        One line naming the beat, the periods the record holds and the record length needed.

    Examples
    --------
    >>> beat_reason(0.4, 8.0, [2.0, 2.4]) is None
    True
    >>> print(beat_reason(1.6, 2.0, [2.02, 2.35]))
    the beat expected at 0.330 Hz (modes 2.020, 2.350 Hz) needs 2 periods in the envelope, the record's 2.00 s hold 0.66: run at least 8.1 s
    """
    lam = sorted(f for f in modal_hz if _BEAT_BAND[0] <= f <= _BEAT_BAND[1])
    expected = min(np.diff(lam)) if len(lam) >= 2 else np.inf
    if not np.isfinite(f_beat) and not np.isfinite(expected):
        return "no beat: the envelope spectrum has no peak"
    ref = min(f_beat, expected) if np.isfinite(f_beat) else expected
    if envelope_s * ref >= 2.0:
        return None
    what = (f"the beat expected at {expected:.3f} Hz (modes {lam[0]:.3f}, {lam[-1]:.3f} Hz)"
            if ref == expected else f"the beat at {ref:.3f} Hz")
    return (f"{what} needs 2 periods in the envelope, the record's {envelope_s:.2f} s hold "
            f"{envelope_s * ref:.2f}: run at least {2.0 / ref + 2 * _TRIM_S:.1f} s")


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
    return _modal(*amplitude_spectrum(signal, fs, band=band), band)


def _harmonic_windows(v, pitch, n_max, half_width_hz, modal_hz):
    """(n, offset, expected frequency, half-width) of every line :func:`harmonic_peaks` seeks."""
    lam = np.asarray([] if modal_hz is None else modal_hz, dtype=float)
    offsets = np.sort(np.concatenate([[0.0], lam, -lam]))
    gap = np.abs(offsets[:, None] - offsets[None, :]) + np.diag(np.full(offsets.size, np.inf))
    half_widths = np.minimum(half_width_hz, 0.5 * gap.min(axis=1))
    return [(n, off, n * v / pitch + off, hw) for n in range(1, n_max + 1)
            for off, hw in zip(offsets, half_widths)]


def _harmonic_lines(freq, amp, windows):
    out = []
    for n, off, fe, hw in windows:
        peaks = find_peaks_spectrum(freq, amp, n=1, fmin=fe - hw, fmax=fe + hw)
        if peaks:
            f, a = peaks[0]["freq_hz"], peaks[0]["amp"]
        else:
            (win,) = np.nonzero(np.abs(freq - fe) <= hw)
            i = win[np.argmax(amp[win])]
            f, a = float(freq[i]), float(amp[i])
        out.append({"n": n, "offset_hz": float(off), "f_expected_hz": float(fe), "freq_hz": f,
                    "amp": a})
    return out


def harmonic_peaks(signal, fs, v, pitch, n_max=_N_HARMONICS, half_width_hz=_HALF_WIDTH_HZ,
                   modal_hz=None):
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
    windows = _harmonic_windows(v, pitch, n_max, half_width_hz, modal_hz)
    band = (min(w[2] - w[3] for w in windows), max(w[2] + w[3] for w in windows))
    return _harmonic_lines(*amplitude_spectrum(signal, fs, band=band), windows)


@functools.lru_cache(maxsize=8)
def _bandpass(order, band, fs):
    """Butterworth band-pass sections (shared: callers must not modify them), scipy's
    ``butter(order, band, "bandpass", fs=fs, output="sos")`` bit for bit
    (:func:`maglev_drake.studies.filters.butter_bandpass`)."""
    sos = filters.butter_bandpass(order, band, fs)
    sos.flags.writeable = False
    return sos


def _hilbert_transform(y):
    """H[y] along the last axis: the imaginary part of :func:`scipy.signal.hilbert` (the
    analytic signal's spectrum is 2 X on positive bins, X at DC and Nyquist, 0 on negative
    ones), as one real FFT pair."""
    n = y.shape[-1]
    spec = scipy.fft.rfft(y, axis=-1) * -1j
    spec[..., 0] = 0.0
    if n % 2 == 0:
        spec[..., -1] = 0.0
    return scipy.fft.irfft(spec, n, axis=-1)


def envelope_power(signal, fs, band=_BEAT_BAND, order=4, trim_s=_TRIM_S):
    """Squared Hilbert envelope of the band-passed signal, edges trimmed.

    Parameters
    ----------
    signal : array_like
        Response, along the last axis.
    fs : float
        Sample rate, Hz.
    band : tuple of float, optional
        Pass band of the zero-phase Butterworth filter, Hz.
    order : int, optional
        Butterworth order, even (doubled by the forward-backward pass).
    trim_s : float, optional
        Seconds discarded at each end.

    Returns
    -------
    t : ndarray
        Times from the start of the record, s.
    power : ndarray
        P(t) = |analytic signal|^2 = y^2 + H[y]^2, in signal units squared.
    """
    x = np.asarray(signal, dtype=float)
    n = x.shape[-1]
    k = int(round(trim_s * fs))
    if n - 2 * k < int(2 * fs / band[0]):
        raise ValueError(f"record of {n / fs:g} s too short for an envelope: needs more than "
                         f"2 x {trim_s:g} s trimmed + {2 / band[0]:g} s")
    sos = _bandpass(order, (float(band[0]), float(band[1])), float(fs))
    padlen = min(n - 1, int(3 * fs / band[0]))
    y = filters.sosfiltfilt(sos, x - x.mean(axis=-1, keepdims=True), padlen)
    power = y**2 + _hilbert_transform(y) ** 2
    return np.arange(k, n - k) / fs, power[..., k : n - k]


def beat_frequency(signal, fs, band=_BEAT_BAND, trim_s=_TRIM_S):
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
    return float(_beats(t, power[None], fs, band)[0])


def _beats(t, power, fs, band):
    """Beat frequency of each row of ``power``, its exponential trend divided out."""
    f_beat = _power_peaks(t, power, fs, band)
    ok = np.isfinite(f_beat)
    if ok.any():
        trend = np.exp(-2.0 * _power_rates(power[ok], fs, 1.0 / f_beat[ok])[:, None] * (t - t[0]))
        f_beat[ok] = _power_peaks(t, power[ok] * trend, fs, band)
    return f_beat


def _beat_periods(t, f_beat):
    """One beat period per row, or a quarter of the record where no beat was found."""
    with np.errstate(divide="ignore"):
        return np.where(np.isfinite(f_beat), 1.0 / f_beat, 0.25 * (t[-1] - t[0]))


def _detrend(y):
    """``y`` minus its least-squares straight line, along the last axis."""
    s = np.arange(y.shape[-1]) - 0.5 * (y.shape[-1] - 1)
    slope = (y * s).sum(axis=-1) / (s * s).sum()  # no BLAS: its threads stall on a busy machine
    return y - y.mean(axis=-1, keepdims=True) - slope[..., None] * s


def _power_peaks(t, power, fs, band):
    """Interpolated frequency of the largest envelope-spectrum peak of each row (NaN: none)."""
    fmin, fmax = 1.5 / (t[-1] - t[0]), band[1] - band[0]
    freq, amp = amplitude_spectrum(_detrend(power), fs, band=(fmin, fmax))
    out = np.full(amp.shape[0], np.nan)
    for r, a in enumerate(amp):
        peaks = find_peaks_spectrum(freq, a, n=1, fmin=fmin, fmax=fmax)
        if peaks:
            out[r] = peaks[0]["freq_hz"]
    return out


def _power_rates(power, fs, period_s):
    """Rate sigma of each row from the growth of its power integrated over ``period_s``
    (module docstring)."""
    cum = np.concatenate([np.zeros((power.shape[0], 1)), np.cumsum(power, axis=-1)], axis=-1)
    out = np.empty(power.shape[0])
    for r, period in enumerate(np.broadcast_to(period_s, out.shape)):
        m = max(1, min((power.shape[-1] - 1) // 2, int(round(period * fs))))
        log_e = np.log(np.maximum(cum[r, m:] - cum[r, :-m], _TINY))
        out[r] = np.mean(log_e[m:] - log_e[:-m]) / (2.0 * m / fs)
    return out


def envelope_decay_rate(signal, fs, band=_BEAT_BAND, period_s=None, trim_s=_TRIM_S):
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
        period_s = _beat_periods(t, _beats(t, power[None], fs, band))
    return float(_power_rates(power[None], fs, period_s)[0])


def _modes_reason(modal_hz, resolution_hz, record_s):
    """Why the record's modal peaks cannot separate the given modes (None when they can)."""
    lam = sorted(f for f in modal_hz if _MODAL_BAND[0] <= f <= _MODAL_BAND[1])
    gaps = np.diff(lam)
    if not gaps.size or gaps.min() >= resolution_hz:
        return None
    i = int(np.argmin(gaps))
    return (f"the modes {lam[i]:.3f} and {lam[i + 1]:.3f} Hz are closer than the "
            f"{record_s:g} s record's resolution {resolution_hz:.3f} Hz: its peaks merge them "
            f"(run at least {2.0 / gaps[i]:.1f} s)")


def _modal_summary(freq, amps, modal_hz, record_s):
    """``resolution_hz``, ``modal_peaks`` (maxima closer than it merged), ``modal_hz_used``
    (``modal_hz``, or the peaks of z_ddot) and ``modal_peaks_reason``."""
    res = resolution(record_s)
    modal = {k: _modal(freq, a, _MODAL_BAND, res) for k, a in amps.items()}
    used = [float(f) for f in (modal_hz if modal_hz is not None
                               else [p["freq_hz"] for p in modal["z_ddot"]])]
    return {"resolution_hz": res, "modal_hz_used": used, "modal_peaks": modal,
            "modal_peaks_reason": _modes_reason(used, res, record_s)}


def _beat_summary(ds, fs, modal_hz):
    """``beat_hz`` (None where :func:`beat_reason` gives one), ``beat_reason`` and
    ``envelope_rate_per_s`` of z and pitch."""
    t, power = envelope_power(np.stack([ds["z"].values, ds["pitch"].values]), fs)
    f_beat = _beats(t, power, fs, _BEAT_BAND)
    rates = _power_rates(power, fs, _beat_periods(t, f_beat))
    why = [beat_reason(f, t[-1] - t[0], modal_hz) for f in f_beat]
    return {"beat_hz": {k: None if w else float(f) for k, f, w in zip(("z", "pitch"), f_beat, why)},
            "beat_reason": dict(zip(("z", "pitch"), why)),
            "envelope_rate_per_s": {"z": float(rates[0]), "pitch": float(rates[1])}}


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
        ``harmonic_peaks`` of z_ddot and pitch_ddot, ``beat_hz``, ``beat_reason`` and
        ``envelope_rate_per_s`` of z and pitch, ``resolution_hz``, ``modal_peaks_reason`` (None
        or why the record cannot resolve them: module docstring, Resolution), the means of drag
        and Joule power when present. Only plain Python types.

    Examples
    --------
    Modes at 2.0 and 2.4 Hz: a 10 s record resolves their 0.4 Hz beat, a 5 s one does not.

    >>> import numpy as np, xarray as xr
    >>> def run(T, t0=np.arange(0.0, 10.0, 1 / 200)):
    ...     t = t0[t0 < T]; z = ("time", 1e-3 * (np.cos(4 * np.pi * t) + np.cos(4.8 * np.pi * t)))
    ...     return xr.Dataset({"z": z, "pitch": z, "z_ddot": z, "pitch_ddot": z}, {"time": t},
    ...                       attrs={"v_mps": 14.0, "mmf_kat": 310.0, "pitch_m": 0.9})
    >>> round(run_summary(run(10.0))["beat_hz"]["z"], 2)
    0.4
    >>> run_summary(run(5.0))["beat_hz"]["z"] is None
    True
    """
    fs = sample_rate(ds)
    out = {k: ds.attrs[k] for k in ("model", "v_mps", "mmf_kat", "pitch_m") if k in ds.attrs}
    out = {k: (str(v) if k == "model" else float(v)) for k, v in out.items()}
    out.update(summary_metrics(ds["z"].values, ds["pitch"].values))
    # One spectrum per acceleration covers the modal band and every harmonic window (offsets
    # up to the modal band's top when the modes come from the spectrum itself).
    lam_top = _MODAL_BAND[1] if modal_hz is None else float(np.max(np.abs(modal_hz), initial=0))
    top = _N_HARMONICS * out["v_mps"] / out["pitch_m"] + lam_top + _HALF_WIDTH_HZ
    acc = ("z_ddot", "pitch_ddot")
    freq, amp = amplitude_spectrum(np.stack([ds[k].values for k in acc]), fs,
                                   band=(_MODAL_BAND[0], max(_MODAL_BAND[1], top)))
    out.update(_modal_summary(freq, dict(zip(acc, amp)), modal_hz, (ds["time"].size - 1) / fs))
    windows = _harmonic_windows(out["v_mps"], out["pitch_m"], _N_HARMONICS, _HALF_WIDTH_HZ,
                                out["modal_hz_used"])
    out["harmonic_peaks"] = {k: _harmonic_lines(freq, a, windows) for k, a in zip(acc, amp)}
    out.update(_beat_summary(ds, fs, out["modal_hz_used"]))
    for k, unit in (("drag", "n"), ("joule_power", "w")):
        if k in ds:
            out[f"{k}_mean_{unit}"] = float(ds[k].mean())
    return out
