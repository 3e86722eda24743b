"""Ride comfort against worked values written from the standards' own formulas.

The expected numbers are computed here by hand from Sperling's formula in its original units
(b in cm/s^2, Wz = 0.896 (b^3 F / f)^(1/10)) and from the magnitude of ISO 2631-1 Annex A's
Wk filters written as real ratios of polynomials in f; and checked against ISO 2631-1 Table 3.
"""

import math

import numpy as np
from numpy.testing import assert_allclose

from maglev_drake.studies import comfort

FS = 2000.0
T = 10.0  # whole periods of every test frequency below: one DFT line per sinusoid


def _sine(amp, f, phase=0.3):
    t = np.arange(int(T * FS)) / FS
    return amp * np.sin(2 * math.pi * f * t + phase)


def _wk_magnitude(f):
    """|Wk(f)| from ISO 2631-1 Annex A, each factor's magnitude by hand (real arithmetic)."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91
    high = f ** 2 / math.sqrt(f ** 4 + f1 ** 4)           # Butterworth, Q = 1/sqrt 2
    low = f2 ** 2 / math.sqrt(f ** 4 + f2 ** 4)
    trans = math.sqrt(1 + (f / f3) ** 2) / math.hypot(1 - (f / f4) ** 2, f / (q4 * f4))
    step = (math.hypot(1 - (f / f5) ** 2, f / (q5 * f5))
            / math.hypot(1 - (f / f6) ** 2, f / (q6 * f6)) * (f5 / f6) ** 2)
    return high * low * trans * step


def test_sperling_pure_sines_match_the_formula_in_cm_units():
    # (A m/s^2, f Hz, F(f)): one case in each band of the correction factor
    for amp, f, corr in ((1.0, 2.0, 0.325 * 2.0 ** 2), (0.5, 10.0, 400 / 10.0 ** 2),
                         (0.76, 77.8, 1.0), (0.2, 0.9, 0.325 * 0.9 ** 2)):
        b = 100 * amp  # cm/s^2
        expected = 0.896 * (b ** 3 * corr / f) ** 0.1
        assert_allclose(comfort.sperling_wz(_sine(amp, f), FS), expected, rtol=1e-9)
    # worked number: 1 m/s^2 at 2 Hz -> 0.896 (1e6 * 1.3 / 2)^0.1 = 0.896 exp(1.33847) = 3.4166
    assert_allclose(comfort.sperling_wz(_sine(1.0, 2.0), FS), 3.4166, atol=5e-5)


def test_sperling_combines_lines_by_the_tenth_power_sum():
    a1, a2 = _sine(0.3, 2.0), _sine(0.7, 38.9, 1.1)
    w1 = 0.896 * ((30.0 ** 3) * 0.325 * 4 / 2.0) ** 0.1
    w2 = 0.896 * ((70.0 ** 3) / 38.9) ** 0.1
    assert_allclose(comfort.sperling_wz(a1 + a2, FS), (w1 ** 10 + w2 ** 10) ** 0.1, rtol=1e-9)


def test_wk_weighting_against_iso_table_3():
    # ISO 2631-1:1997 Table 3, Wk factors x 1000 at one-third-octave centre frequencies; the
    # table is rounded to 3 significant digits and uses the nominal band frequencies: 1.5 %.
    table = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 8.0: 1036, 16.0: 768, 31.5: 405,
             63.0: 186}
    f = np.array(list(table))
    assert_allclose(np.abs(comfort.wk_weighting(f)), np.array(list(table.values())) / 1000,
                    rtol=0.015)
    assert_allclose(np.abs(comfort.wk_weighting(f)), [_wk_magnitude(x) for x in f], rtol=1e-12)


def test_iso_aw_of_sines_is_weighted_rms():
    for amp, f in ((1.0, 1.0), (0.4, 2.3), (2.0, 8.0), (0.76, 77.8)):
        assert_allclose(comfort.iso_aw(_sine(amp, f), FS), _wk_magnitude(f) * amp / math.sqrt(2),
                        rtol=1e-9)
    # two lines: r.m.s. values add in quadrature
    a = _sine(1.0, 2.0) + _sine(0.5, 40.0, 0.7)
    expected = math.sqrt((_wk_magnitude(2.0) / math.sqrt(2)) ** 2
                         + (0.5 * _wk_magnitude(40.0) / math.sqrt(2)) ** 2)
    assert_allclose(comfort.iso_aw(a, FS), expected, rtol=1e-9)
    # worked number: 1 m/s^2 peak at 1 Hz -> 0.482 / sqrt 2 = 0.341 m/s^2 (Table 3, 3 digits)
    assert_allclose(comfort.iso_aw(_sine(1.0, 1.0), FS), 0.341, atol=1.5e-3)
    assert comfort.iso_rating(0.341) == "a little uncomfortable"


def test_body_end_accelerations_follow_the_pitch_lever():
    # pure pitch gamma_ddot = 1 rad/s^2: front (X = +1.35) rises (z down, a = -1.35), rear sinks
    zdd, gdd = np.zeros(4), np.ones(4)
    acc = comfort.body_accelerations(zdd, gdd, [1.35, 0.81, -0.81, -1.35])
    assert_allclose(acc["front"], -1.35)
    assert_allclose(acc["rear"], 1.35)
    # indices of a pitching-only sine: equal at both ends, zero at the centre
    g = _sine(1.0, 2.0)
    out = comfort.comfort_indices(np.zeros_like(g), g, FS, [1.35, -1.35])
    assert_allclose(out["front"]["iso_aw_mps2"], out["rear"]["iso_aw_mps2"], rtol=1e-12)
    assert_allclose(out["front"]["iso_aw_mps2"], 1.35 * _wk_magnitude(2.0) / math.sqrt(2),
                    rtol=1e-9)
    assert out["centre"]["iso_aw_mps2"] == 0.0


def test_lines_keep_the_mean_square():
    # Parseval, odd and even lengths (the Nyquist line has no mirror)
    for n in (1001, 1000):
        x = np.random.default_rng(n).standard_normal(n)
        assert_allclose(comfort._lines(x, 100.0)[2].sum(), x.var(), rtol=1e-12)


def test_stations_from_the_lines_of_two_signals_equal_their_own_indices():
    # comfort_indices forms a front/rear station's DFT lines as those of z_ddot minus X times
    # those of gamma_ddot (the DFT is linear): the same indices as transforming a_X itself, to
    # rounding (1e-12), for a broadband record of odd length.
    rng = np.random.default_rng(7)
    zdd, gdd = rng.standard_normal((2, 2001)) * [[2.0], [0.7]]
    x = [1.35, 0.81, -0.81, -1.35]
    out = comfort.comfort_indices(zdd, gdd, FS, x)
    acc = comfort.body_accelerations(zdd, gdd, x)
    for loc in comfort.LOCATIONS:
        assert_allclose([out[loc]["sperling_wz"], out[loc]["iso_aw_mps2"]],
                        [comfort.sperling_wz(acc[loc], FS), comfort.iso_aw(acc[loc], FS)],
                        rtol=1e-12)
        assert out[loc]["iso_rating"] == comfort.iso_rating(out[loc]["iso_aw_mps2"])
