"""What the growing beat becomes: the amplitude analysis on exact Landau signals, and the
time-domain onset of the coupled model against the stability map's."""

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.studies.bifurcation import classify, landau_fit, onset_speed, window_rms

CFG = load_config(None)


def _landau(sigma, l1, a0, t):
    """Exact amplitude of dA/dt = sigma A + l1 A^3: u = A^-2 obeys du/dt = -2 sigma u - 2 l1."""
    u = (a0 ** -2 + l1 / sigma) * np.exp(-2 * sigma * t) - l1 / sigma
    return u ** -0.5


def test_supercritical_signal_converges_to_its_limit_cycle():
    """sigma = 0.2 1/s, l1 = -50 1/(s rad^2): A* = sqrt(-sigma/l1) = 63 mrad, a 2 Hz carrier.
    The window r.m.s. is A / sqrt(2); the fit recovers sigma_0 and 2 l_1 (A^2 = 2 rms^2) to a
    few percent (window averaging of a changing amplitude), and the run classifies as a
    converged limit cycle at A* / sqrt(2) (1 %)."""
    t = np.arange(0, 60, 5e-4)
    A = _landau(0.2, -50.0, 2e-3, t)
    y = A * np.sin(2 * np.pi * 2.0 * t)
    tm, rms = window_rms(t, y)
    s0, l1 = landau_fit(tm, rms)
    assert s0 == pytest.approx(0.2, rel=0.05) and l1 / 2 == pytest.approx(-50.0, rel=0.1)
    c = classify(t, y, np.zeros_like(t))
    assert c["outcome"] == "limit_cycle" and c["converged"]
    assert c["amp_last"] == pytest.approx(np.sqrt(0.2 / 50.0) / np.sqrt(2), rel=0.01)


def test_short_run_is_not_called_converged_and_subcritical_fit_is_positive():
    """The same signal cut at 15 s is still growing (amplitude far from A*); a subcritical one
    (l1 > 0) gives a positive fitted l1; a wheel load after the start is a landing."""
    t = np.arange(0, 15, 5e-4)
    y = _landau(0.2, -50.0, 2e-3, t) * np.sin(2 * np.pi * 2.0 * t)
    assert classify(t, y, np.zeros_like(t))["outcome"] == "growing"
    t2 = np.arange(0, 12, 5e-4)
    y2 = _landau(0.1, 20.0, 2e-3, t2) * np.sin(2 * np.pi * 2.0 * t2)
    assert landau_fit(*window_rms(t2, y2))[1] > 0
    w = np.where(t > 7.5, 1e4, 0.0)
    c = classify(t, y, w)
    assert c["outcome"] == "landing" and c["t_landing_s"] == pytest.approx(7.5, abs=1e-3)


@pytest.mark.slow
def test_time_domain_onset_matches_the_stability_map():
    """The growth rate of the kicked nonlinear coupled run (Drake, matrix-pencil fit) crosses
    zero within 0.3 m/s of the stability map's onset at 310 kAt (moving-frame model)."""
    from maglev_drake.studies.stability import crossings, onset, stability_map

    ds = stability_map(CFG, [9.5, 10.5], [310.0])
    rows = [r for r in onset(ds, crossings(CFG, ds)) if r["v_mps"] is not None]
    first = min(rows, key=lambda r: r["v_mps"])
    v_map = first["v_mps"]
    td = onset_speed(CFG, 310.0, v_map - 0.4, v_map + 0.4, refine=0)   # 2 runs (measured:
    # 9.955 against 9.940 m/s; one refining run more gives 9.939)
    assert td["sigma_lo"] < 0 < td["sigma_hi"]
    assert td["mode"] == first["mode"]
    assert abs(td["v_onset_mps"] - v_map) < 0.3


def test_bifurcation_figure_and_lines(tmp_path):
    """The report's bifurcation figure and findings from a stored result's layout."""
    from maglev_drake.output.report_whole_run import bifurcation_lines, plot_bifurcation

    bif = {"measured_utc": "2026-01-01T00:00:00+00:00", "duration_s": 30.0, "mmfs": [310.0],
           "speeds": [9.0, 12.0, 20.0],
           "map_onset": [{"mmf_kat": 310.0, "mode": 1, "v_mps": 9.94}],
           "time_domain_onset": [{"mmf_kat": 310.0, "mode": 1, "v_onset_mps": 9.95}],
           "diagram": {"outcome": [["decays", "landing", "landing"]],
                       "pitch_rms_rad": [[1e-4, 5e-3, 2e-2]], "landau_l1": [[None, 1.0, 2.0]]},
           "ramps": [{"mmf_kat": 310.0, "v_low": 9.0, "v_high": 20.0, "leg": ["up", "down"],
                      "v_mps": [10.0, 10.0], "pitch_rms_rad": [1e-3, 2e-2],
                      "summary": {"first_touchdown_up_mps": 14.0, "last_contact_down_mps": 11.0,
                                  "max_down_over_up": 20.0, "v_max_ratio_mps": 10.5}}]}
    fig = plot_bifurcation(bif, tmp_path / "b.png")
    assert len(fig.axes) == 1 and (tmp_path / "b.png").stat().st_size > 10_000
    text = "\n".join(bifurcation_lines(bif))
    assert "9.95 m/s in the time domain" in text and "landing at 12, 20 m/s" in text
    assert "+1 to +2" in text and "last contact on the way down at 11.00 m/s" in text
