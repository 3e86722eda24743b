"""Ride comfort of a run: Sperling's ride index Wz and the ISO 2631-1 Wk-weighted r.m.s. value.

Both are evaluated from vertical accelerations (m/s^2) sampled uniformly at rate ``fs``: at the
body origin (z_ddot) and at the body's front and rear stations X_f = max(scm_x), X_r =
min(scm_x) (the outermost SCMs; the paper gives no body length). With paper axes (z down,
pitch gamma nose-up +) the point at body X has z_X = z - X sin(gamma), so, to first order in
gamma (the dropped terms, X gamma_dot^2 gamma, are ~1e-9 of z_ddot here),

    a_X = z_ddot - X gamma_ddot.

Sign does not matter to either index.

**Sperling** (Sperling & Betzhold 1956, as in GB 5599-85):
one sinusoid of peak acceleration A (m/s^2) at frequency f (Hz) has

    Wz = 0.896 (b^3 F(f) / f)^(1/10) = 3.567 (A^3 F(f) / f)^(1/10),   b = 100 A in cm/s^2

with the vertical frequency correction F(f) = 0.325 f^2 (0.5 <= f < 5.9 Hz), 400 / f^2
(5.9 <= f < 20 Hz), 1 (f >= 20 Hz); lines below 0.5 Hz are not rated (F = 0). A signal is split
into the lines of its discrete Fourier transform over the whole record (mean removed,
rectangular window: a sinusoid with a whole number of periods in the record is one line) and
Wz = (sum_i Wz_i^10)^(1/10). Sperling's index is defined for discrete lines: for broadband
content it depends on the frequency resolution (the record length), which is why ISO 2631 and
EN 12299 replaced it; the signals here are dominated by the modal and harmonic lines.

**ISO 2631-1:1997** (Annex A): the Wk weighting (vertical, seated/standing) is the product of a
band limit, high pass f1 = 0.4 Hz and low pass f2 = 100 Hz (both Butterworth, Q = 1/sqrt 2), an
acceleration-velocity transition H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2) with
f3 = f4 = 12.5 Hz, Q4 = 0.63, and an upward step H_s = (1 + s/(Q5 w5) + s^2/w5^2) /
(1 + s/(Q6 w6) + s^2/w6^2) (w5/w6)^2 with f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91
(w = 2 pi f, s = j w). The weighted r.m.s. a_w = sqrt(mean(a_w(t)^2)) is taken over the whole
record, applying |Wk(f)| to the same DFT lines (Parseval): for one sinusoid of peak A,
a_w = |Wk(f)| A / sqrt 2. ISO 2631-1 Annex C rates a_w for public transport: < 0.315 m/s^2
not uncomfortable, 0.315-0.63 a little, 0.5-1 fairly, 0.8-1.6 uncomfortable, 1.25-2.5 very,
> 2 extremely uncomfortable.

Evaluation: the DFT is linear, so the front and rear lines are those of the centre minus X times
those of the pitch acceleration (two FFTs for the three stations); the weights F(f) / f and
|Wk(f)|^2 on the DFT lines are cached per (record length, fs).
"""

from __future__ import annotations

import functools

import numpy as np

SPERLING_FACTOR = 0.896 * 100 ** 0.3  # = 3.567 (GB 5599 rounds it to 3.57): A in m/s^2, not cm/s^2
ISO_COMFORT = ((0.315, "not uncomfortable"), (0.63, "a little uncomfortable"),
               (1.0, "fairly uncomfortable"), (1.6, "uncomfortable"),
               (2.5, "very uncomfortable"), (np.inf, "extremely uncomfortable"))
LOCATIONS = ("centre", "front", "rear")


def sperling_correction(f):
    """Vertical frequency correction factor F(f) of Sperling's index (0 below 0.5 Hz)."""
    f = np.asarray(f, float)
    return np.select([f < 0.5, f < 5.9, f < 20.0], [0.0, 0.325 * f ** 2, 400.0 / np.maximum(
        f, 1e-300) ** 2], 1.0)


def wk_weighting(f):
    """Complex ISO 2631-1 Wk frequency weighting at frequencies ``f`` (Hz)."""
    s = 2j * np.pi * np.asarray(f, float)
    w = {k: 2 * np.pi * fk for k, fk in
         {1: 0.4, 2: 100.0, 3: 12.5, 4: 12.5, 5: 2.37, 6: 3.35}.items()}
    q = 1 / np.sqrt(2)
    high = s ** 2 / (s ** 2 + w[1] * s / q + w[1] ** 2)
    low = w[2] ** 2 / (s ** 2 + w[2] * s / q + w[2] ** 2)
    transition = (1 + s / w[3]) / (1 + s / (0.63 * w[4]) + (s / w[4]) ** 2)
    step = ((1 + s / (0.91 * w[5]) + (s / w[5]) ** 2)
            / (1 + s / (0.91 * w[6]) + (s / w[6]) ** 2) * (w[5] / w[6]) ** 2)
    return high * low * transition * step


def _spectrum(a):
    """One-sided DFT of the mean-removed signal along the last axis."""
    a = np.asarray(a, float)
    return np.fft.rfft(a - a.mean(axis=-1, keepdims=True), axis=-1)


def _line_amp_power(spec, n):
    """Peak amplitudes (a sinusoid of peak A on a line gives A) and each line's share of the
    mean square (Parseval: their sum is the signal's variance) of DFT lines ``spec`` of an
    ``n``-sample record."""
    power = np.abs(spec) ** 2 / n ** 2
    power[..., 1:] *= 2
    if n % 2 == 0:
        power[..., -1] /= 2  # the Nyquist line has no mirror
    amp = np.sqrt(2 * power)
    amp[..., 0] = 0.0
    return amp, power


def _lines(a, fs):
    """Frequencies (Hz), peak amplitudes and mean-square shares of the one-sided DFT lines of
    the mean-removed signal (see :func:`_line_amp_power`)."""
    a = np.asarray(a, float)
    return (np.fft.rfftfreq(a.shape[-1], 1.0 / fs), *_line_amp_power(_spectrum(a), a.shape[-1]))


@functools.lru_cache(maxsize=8)
def _line_weights(n, fs):
    """Sperling's F(f) / f (0 at DC) and |Wk(f)|^2 on the DFT lines of an ``n``-sample record."""
    f = np.fft.rfftfreq(n, 1.0 / fs)
    sperling = np.zeros_like(f)
    sperling[1:] = sperling_correction(f[1:]) / f[1:]
    out = sperling, np.abs(wk_weighting(f)) ** 2
    for w in out:
        w.flags.writeable = False
    return out


def _indices(spec, n, fs):
    """(Wz, a_w) of each row of DFT lines ``spec`` of ``n``-sample records at ``fs`` Hz."""
    amp, power = _line_amp_power(spec, n)
    sperling, wk2 = _line_weights(n, float(fs))
    wz = SPERLING_FACTOR * np.sum(amp ** 3 * sperling, axis=-1) ** 0.1
    return wz, np.sqrt(np.sum(wk2 * power, axis=-1))


def sperling_wz(a, fs) -> float:
    """Sperling's vertical ride index Wz of acceleration samples ``a`` (m/s^2) at ``fs`` Hz."""
    return float(_indices(_spectrum(a), np.size(a), fs)[0])


def iso_aw(a, fs) -> float:
    """ISO 2631-1 Wk-weighted r.m.s. acceleration a_w (m/s^2) of samples ``a`` at ``fs`` Hz."""
    return float(_indices(_spectrum(a), np.size(a), fs)[1])


def iso_rating(aw: float) -> str:
    """ISO 2631-1 Annex C comfort reaction for public transport (upper band edge used)."""
    return next(label for lim, label in ISO_COMFORT if aw < lim)


def body_accelerations(z_ddot, pitch_ddot, scm_x) -> dict:
    """Vertical accelerations (m/s^2, down +) at the body origin and its front/rear stations."""
    z_ddot, pitch_ddot = np.asarray(z_ddot, float), np.asarray(pitch_ddot, float)
    x_front, x_rear = max(scm_x), min(scm_x)
    return {"centre": z_ddot, "front": z_ddot - x_front * pitch_ddot,
            "rear": z_ddot - x_rear * pitch_ddot}


def comfort_indices(z_ddot, pitch_ddot, fs, scm_x) -> dict:
    """Sperling's Wz and ISO 2631-1's a_w at the centre, front and rear of the body.

    Parameters
    ----------
    z_ddot, pitch_ddot : array_like
        Heave (m/s^2, paper z down) and pitch (rad/s^2) accelerations, uniformly sampled.
    fs : float
        Sample rate, Hz.
    scm_x : sequence of float
        SCM abscissas, m: the front and rear points are the outermost.

    Returns
    -------
    dict
        Per location ``{"sperling_wz", "iso_aw_mps2" (m/s^2), "iso_rating"}`` and ``x_front_m``,
        ``x_rear_m``; plain floats, JSON-ready.

    Examples
    --------
    A 1 m/s^2 r.m.s. vertical sine at 6 Hz (inside Wk's flat 4-8 Hz band, gain ~1):

    >>> import numpy as np
    >>> t = np.arange(0, 20, 1 / 500)
    >>> c = comfort_indices(np.sqrt(2) * np.sin(2 * np.pi * 6 * t), 0 * t, 500.0, [1.5, -1.5])
    >>> 0.9 < c["centre"]["iso_aw_mps2"] < 1.1, c["front"] == c["centre"]
    (True, True)
    """
    x_front, x_rear = max(scm_x), min(scm_x)
    zs, ps = _spectrum(np.stack([np.asarray(z_ddot, float), np.asarray(pitch_ddot, float)]))
    # a_X = z_ddot - X gamma_ddot (body_accelerations), line by line
    spec = np.stack([zs, zs - x_front * ps, zs - x_rear * ps])
    wz, aw = _indices(spec, np.shape(z_ddot)[-1], fs)
    out = {loc: {"sperling_wz": float(w), "iso_aw_mps2": float(a), "iso_rating": iso_rating(a)}
           for loc, w, a in zip(LOCATIONS, wz, aw)}
    out["x_front_m"], out["x_rear_m"] = float(x_front), float(x_rear)
    return out
