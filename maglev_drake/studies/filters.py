"""The summary's windows and zero-phase band-pass without importing scipy.signal.

scipy.signal imports scipy.stats, scipy.linalg and the docstrings of every filter function
(~0.9 s of a core, a third of a whole compiled run's command); the summary needs four of its
functions, which are a few lines each:

* :func:`find_peaks` with a minimum distance (no plateaus), scipy's selection: the local
  maxima a_{i-1} < a_i > a_{i+1} taken from the highest down, each removing the unremoved
  maxima closer than the distance.

* :func:`hann` (periodic, N samples): w_k = 1/2 + 1/2 cos(-pi + 2 pi k / N), k = 0..N-1, in
  scipy's own arithmetic (``general_cosine`` on N + 1 points, the last dropped): bit-equal to
  ``scipy.signal.get_window("hann", N)``.
* :func:`butter_bandpass`: the digital Butterworth band-pass of even order N (2N poles), as
  ``scipy.signal.butter(N, band, "bandpass", fs=fs, output="sos")`` designs it. Analog low-pass
  prototype poles p_m = -exp(i pi (2m - N + 1) / (2N)); band edges pre-warped for the bilinear
  transform at fs = 2, W = 4 tan(pi f / fs_Nyquist / 2); low-pass to band-pass
  s -> (s^2 + w0^2) / (B s) with w0 = sqrt(W1 W2), B = W2 - W1: each prototype pole gives
  p B / 2 +- sqrt((p B / 2)^2 - w0^2), N zeros at s = 0, gain B^N; bilinear z = (4 + s) / (4 - s):
  zeros at z = +1 (N) and z = -1 (N), gain B^N Re(4^N / prod(4 - p)). Sections of one conjugate
  pole pair each, ordered from the pole farthest from the unit circle to the closest, the first
  N/2 with both zeros at -1 (b = [1, 2, 1]), the others at +1 ([1, -2, 1]), the gain in the
  first, a = [1, -2 Re p, Re(p p*)]: scipy's pairing and arithmetic for this filter, its
  coefficients bit for bit (tests/test_speed_paths.py; an odd N, whose pairing differs, is
  refused).
* :func:`sosfiltfilt`: the forward-backward filter with scipy's odd extension of ``padlen``
  samples at each end and its initial states (each section's steady state for a unit step,
  scaled by the DC gain of the sections before it, times the first sample), each section in
  direct form II transposed, y = b0 x + z0, z0' = b1 x - a1 y + z1, z1' = b2 x - a2 y
  (compiled, :func:`_sosfilt`, scipy's arithmetic).

The steady state of a section [b0, b1, b2, 1, a1, a2] under a unit input solves scipy's
lfilter_zi system (I - A^T) z = b[1:] - a[1:] b0, A the companion matrix of [1, a1, a2]:
[[1 + a1, -1], [a2, 1]] z = [b1 - a1 b0, b2 - a2 b0] (numpy's solve, as scipy's).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def hann(n: int) -> np.ndarray:
    """The periodic Hann window of ``n`` samples (``scipy.signal.get_window("hann", n)``)."""
    fac = np.linspace(-np.pi, np.pi, n + 1)
    w = np.zeros(n + 1)
    for k, a in enumerate((0.5, 0.5)):
        w += a * np.cos(k * fac)
    return w[:-1]


def find_peaks(a: np.ndarray, distance: int) -> np.ndarray:
    """Indices of the local maxima of ``a`` (no plateaus: two equal neighbours are refused),
    of two closer than ``distance`` samples only the higher (``scipy.signal.find_peaks(a,
    distance=distance)``: the maxima taken highest first, each dropping its neighbours within
    the distance)."""
    if np.any(a[1:] == a[:-1]):
        raise ValueError("find_peaks: a plateau (two equal neighbours)")
    peaks = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] > a[2:])) + 1
    if distance <= 1:
        return peaks
    keep = np.ones(peaks.size, bool)
    for j in np.argsort(a[peaks])[::-1]:
        if keep[j]:
            near = np.abs(peaks - peaks[j]) < distance
            near[j] = False
            keep[near] = False
    return peaks[keep]


def butter_bandpass(order: int, band: tuple[float, float], fs: float) -> np.ndarray:
    """Second-order sections (order, 6) of the digital Butterworth band-pass ``band`` (Hz) at
    sample rate ``fs`` (module docstring); ``order`` even."""
    if order < 2 or order % 2:
        raise ValueError(f"order must be even and >= 2, not {order}")
    warped = 4.0 * np.tan(np.pi * (2.0 * np.asarray(band, float) / fs) / 2.0)
    bw, w0 = warped[1] - warped[0], np.sqrt(warped[0] * warped[1])
    proto = -np.exp(1j * np.pi * np.arange(-order + 1, order, 2) / (2 * order))
    half = proto * bw / 2.0
    root = np.sqrt(half**2 - w0**2)
    poles = np.concatenate([half + root, half - root])
    gain = bw**order * np.real(4.0**order / np.prod(4.0 - poles))
    z_poles = (4.0 + poles) / (4.0 - poles)
    upper = z_poles[z_poles.imag > 0]
    upper = upper[np.argsort(np.abs(upper))]
    zeros = np.concatenate([-np.ones(order), np.ones(order)])
    sos = np.zeros((order, 6))
    for s, p in enumerate(upper):
        z1, z2 = zeros[2 * s], zeros[2 * s + 1]
        sos[s] = [1.0, -(z1 + z2), z1 * z2, 1.0, -2.0 * p.real, (p * p.conjugate()).real]
    sos[0, :3] *= gain
    return sos


def _steady_states(sos: np.ndarray) -> np.ndarray:
    """Per section the state (2) under a unit step at the cascade's input (module docstring)."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        zi[s] = scale * np.linalg.solve(np.array([[1.0 + a1, -1.0], [a2, 1.0]]),
                                        np.array([b1 - a1 * b0, b2 - a2 * b0]))
        scale *= sos[s, :3].sum() / sos[s, 3:].sum()
    return zi


@njit(cache=True)
def _sosfilt(sos, x, zi):
    """Filter the rows of ``x`` in place through the sections ``sos`` from the states ``zi``
    (rows, sections, 2), direct form II transposed; ``zi`` ends as the final states."""
    for i in range(x.shape[0]):
        for n in range(x.shape[1]):
            x_cur = x[i, n]
            for s in range(sos.shape[0]):
                x_new = sos[s, 0] * x_cur + zi[i, s, 0]
                zi[i, s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[i, s, 1]
                zi[i, s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
                x_cur = x_new
            x[i, n] = x_cur


def sosfiltfilt(sos: np.ndarray, x, padlen: int) -> np.ndarray:
    """Zero-phase filtering of ``x`` along its last axis (``scipy.signal.sosfiltfilt(sos, x,
    padlen=padlen)``, odd extension), any leading shape."""
    x = np.asarray(x, float)
    rows = x.reshape(-1, x.shape[-1])
    if rows.shape[1] <= padlen:
        raise ValueError(f"the signal must be longer than padlen = {padlen} samples")
    ext = np.concatenate([2.0 * rows[:, :1] - rows[:, padlen:0:-1], rows,
                          2.0 * rows[:, -1:] - rows[:, -2:-(padlen + 2):-1]], axis=1)
    zi = _steady_states(sos)
    state = zi[None] * ext[:, :1, None]
    _sosfilt(sos, ext, state)
    y = np.ascontiguousarray(ext[:, ::-1])
    state = zi[None] * y[:, :1, None]
    _sosfilt(sos, y, state)
    y = y[:, ::-1]
    if padlen > 0:
        y = y[:, padlen:-padlen]
    return y.reshape(x.shape)
