"""What the beat becomes: the convergence test on exact decaying / saturating / growing
signals, ``undecided`` never reported as a cycle, the amplitude law from cycles only, the
command's JSON contract and exit codes, and one cycle from two starts (slow)."""

import json

import numpy as np
import pytest

from maglev_drake.cli import main
from maglev_drake.studies import bifurcation as bf

P = 0.36 / 10.3      # coil period at 10.3 m/s (s)
T = np.arange(0.0, 600.0, 1 / bf.SAMPLE_RATE)


def _landau(sigma, l1, a0, t):
    """Exact amplitude of dA/dt = sigma A + l1 A^3: u = A^-2 obeys du/dt = -2 sigma u - 2 l1."""
    u = (a0 ** -2 + l1 / sigma) * np.exp(-2 * sigma * t) - l1 / sigma
    return u ** -0.5


def _signal(amp, t=T, ripple=0.3):
    """A 1.2 Hz oscillation of amplitude ``amp`` plus a coil ripple at 1/P of ``ripple`` times
    amp's largest value (the coil-period average must remove it)."""
    return amp * np.sin(2 * np.pi * 1.2 * t) + ripple * np.max(amp) * np.sin(2 * np.pi * t / P)


def _classify(y, t=T, wheels=None):
    return bf.classify(t, y, 0.5 * y, np.zeros_like(t) if wheels is None else wheels, P)


def test_saturating_signal_is_a_converged_cycle_at_its_amplitude():
    """sigma = 0.05 1/s, l1 = -5e5 1/(s rad^2): A* = sqrt(sigma/|l1|) = 0.316 mrad, reached
    to < 1e-6 by 400 s. The cycle converges; its half peak-to-peak of the coil-period
    average is A* times the boxcar gain sinc(f P) = 0.997 at 1.2 Hz (the average's own, known
    attenuation; 0.5 % tolerance for the sampling of the 1.2 Hz peaks); f = 1.2 Hz (0.5 %)."""
    a_star = np.sqrt(0.05 / 5e5)
    c = _classify(_signal(_landau(0.05, -5e5, 1e-5, T)))
    assert c["outcome"] == "limit_cycle" and c["converged"]
    gain = np.sinc(1.2 * P)
    assert c["pitch_amp_mrad"] == pytest.approx(1e3 * a_star * gain, rel=5e-3)
    assert c["z_amp_mm"] == pytest.approx(0.5e3 * a_star * gain, rel=5e-3)
    assert c["f_hz"] == pytest.approx(1.2, rel=5e-3)


def test_decaying_signal_decays_and_growing_signal_is_undecided():
    """exp(-0.02 t) over 600 s falls to 6e-6 of its start: decay. exp(+0.005 t) (the growth
    just above the onset) changes 170 % over the 200 s span, beyond the tolerance:
    undecided, not converged, never a cycle. So is a decay too slow to reach 5 % of its
    largest window (exp(-0.002 t): 30 % over 600 s)."""
    assert _classify(_signal(1e-3 * np.exp(-0.02 * T)))["outcome"] == "decay"
    for rate in (0.005, -0.002):
        c = _classify(_signal(1e-3 * np.exp(rate * T)))
        assert c["outcome"] == "undecided" and not c["converged"]


def test_slowly_converging_cycle_cut_short_is_undecided():
    """The saturating signal of the first test with sigma = 0.01 1/s, cut at 300 s, is still
    ~20 % below A* and growing: undecided; the same run to 2000 s converges."""
    t = np.arange(0.0, 300.0, 1 / bf.SAMPLE_RATE)
    assert _classify(_signal(_landau(0.01, -1e5, 1e-5, t), t), t)["outcome"] == "undecided"
    t = np.arange(0.0, 2000.0, 1 / bf.SAMPLE_RATE)
    assert _classify(_signal(_landau(0.01, -1e5, 1e-5, t), t), t)["outcome"] == "limit_cycle"


def test_landing_time_and_amplitude_before_it():
    """A wheel load from 250 s on: landing at 250 s (one sample), the amplitude that of the
    20 s before (the growing signal's, within its growth over one window, 10 %)."""
    y = _signal(1e-3 * np.exp(0.005 * T))
    c = _classify(y, wheels=np.where(T >= 250.0, 1e3, 0.0))
    assert c["outcome"] == "landing" and c["t_landing_s"] == pytest.approx(250.0, abs=0.01)
    assert c["pitch_amp_mrad"] == pytest.approx(np.exp(0.005 * 250.0), rel=0.1)


def test_amplitude_law_uses_converged_cycles_only():
    """A^2 = 40 (v - 10) mrad^2 at three cycles within 0.1 m/s above a map onset of 10:
    slope 40, v0 = 10, residual 0, exponent 1: supercritical; undecided entries with
    amplitudes far off the line and a cycle beyond the near-onset range change nothing; a
    landing at a speed with a cycle from another start is reported as coexisting but leaves
    the verdict; a cycle below the onset makes it subcritical, and so does a line whose zero
    lies 0.2 m/s below the onset (a finite amplitude there)."""
    rows = [{"v_mps": v, "outcome": "limit_cycle", "pitch_amp_mrad": np.sqrt(40 * (v - 10))}
            for v in (10.03, 10.06, 10.09)]
    noise = [{"v_mps": v, "outcome": "undecided", "pitch_amp_mrad": 50.0} for v in (10.0, 10.05)]
    far = [{"v_mps": 10.3, "outcome": "limit_cycle", "pitch_amp_mrad": 1.0}]
    law = bf.amplitude_law(rows + noise + far, v_onset=10.0)
    assert law["n"] == 3 and law["verdict"] == "supercritical"
    assert law["slope_mrad2_per_mps"] == pytest.approx(40) and law["v0_mps"] == pytest.approx(10)
    assert law["beta"] == pytest.approx(1) and law["residual_rms"] == pytest.approx(0, abs=1e-9)
    land = {"v_mps": 10.06, "outcome": "landing", "pitch_amp_mrad": 20.0}
    both = bf.amplitude_law(rows + [land], 10.0)
    assert both["coexisting_v_mps"] == [10.06] and both["verdict"] == "supercritical"
    below = {"v_mps": 9.95, "outcome": "limit_cycle", "pitch_amp_mrad": 5.0}
    assert bf.amplitude_law(rows + [below], 10.0)["verdict"] == "subcritical"
    jump = [{**r, "pitch_amp_mrad": np.sqrt(40 * (r["v_mps"] - 9.8))} for r in rows]
    assert bf.amplitude_law(jump, 10.0)["verdict"] == "subcritical"


@pytest.mark.parametrize("argv, key", [
    (["--v", "10:9:0.1"], "--v"), (["--v", "10.3", "--mmf", "-1"], "--mmf"),
    (["--v", "10.3", "--duration", "50"], "--duration"),
    (["--v", "10.3", "--duration", "1e9"], "--duration"),   # memory over the budget
    (["--v", "10.3", "--start", "trim+x"], "--start"),
    (["--v", "10.3", "--workers", "0"], "--workers")])
def test_bad_input_exits_2_before_any_work(tmp_path, capsys, argv, key):
    """Each bad option: exit 2, one line naming it, and no output folder made."""
    out = tmp_path / "o"
    assert main(["bifurcation", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err and not out.exists()


@pytest.mark.slow
def test_command_json_contract_exit_1_when_undecided_and_resume(tmp_path, capsys):
    """Two speeds, 240 s each (the shortest run with a convergence span; ~2-5 s of wall time
    each): 9.5 m/s (below the onset, sigma ~ -0.03 1/s: decays) and 9.95 m/s (0.01 m/s above
    it, sigma ~ 8e-4 1/s: still growing, undecided): one entry per speed with exactly the
    contract's keys, exit 1 for the undecided one, the NetCDF and figure written; the same
    command again runs nothing."""
    out = tmp_path / "b"
    argv = ["bifurcation", "--v", "9.5,9.95", "--duration", "240", "--workers", "1",
            "--out", str(out), "--json"]
    code = main(argv)
    cap = capsys.readouterr()
    entries = json.loads(cap.out)
    assert [e["v_mps"] for e in entries] == [9.5, 9.95]
    assert all(list(e) == list(bf.ENTRY) for e in entries)
    by_v = {e["v_mps"]: e for e in entries}
    assert by_v[9.95]["outcome"] == "undecided" and by_v[9.95]["converged"] is False
    assert by_v[9.5]["outcome"] == "decay" and code == 1
    assert all((out / f"bifurcation.{e}").stat().st_size > 0 for e in ("json", "nc", "png"))
    assert main(argv) == 1 and "2 speeds done, 0 to run" in capsys.readouterr().err


def test_report_lines_and_figure_from_a_stored_study(tmp_path):
    """The report's verdict comes from the stored study's converged cycles (no Landau fit):
    the band, the law and its verdict, the ramps' agreement; the figure has two panels."""
    from maglev_drake.output.plots_bifurcation import plot_bifurcation_run
    from maglev_drake.output.report_whole_run import bifurcation_lines, bifurcation_results

    rows = [{"v_mps": v, "outcome": o, "pitch_amp_mrad": a, "z_amp_mm": a, "f_hz": 1.3,
             "t_landing_s": None, "converged": o == "limit_cycle"}
            for v, o, a in ((9.9, "decay", None), (10.0, "limit_cycle", 9.0),
                            (10.1, "limit_cycle", 12.0), (10.2, "undecided", 14.0))]
    law = bf.amplitude_law(rows, 9.94)   # 2 cycles: undetermined
    ramp = {"v_from": 9.9, "v_to": 10.3, "ramp_s": 800.0, "rate_mps2": 5e-4,
            "v_landing_mps": 10.25}
    bif = {"measured_utc": "2026-01-01T00:00:00+00:00", "mmf_kat": 310.0, "duration_s": 1500.0,
           "map_onset_mps": 9.94, "definitions": bf.definitions(), "starts": ["trim+1mm"],
           "runs": {"trim+1mm": rows}, "law": law,
           "ramps": [{"runs": [ramp, {**ramp, "ramp_s": 1600.0, "rate_mps2": 2.5e-4}],
                      "agreement": {"bins": 7, "max_rel_diff": 0.03}}],
           "contact_start": [{"v_mps": v, "outcome": "landing", "t_last_contact_s": t,
                              "start": {"kind": "file", "z0_mm": 66.7, "pitch0_mrad": -21.1}}
                             for v, t in ((9.9, 1500.0), (10.2, 300.0))]}
    text = "\n".join(bifurcation_lines(bif))
    assert "cycles from 10 to 10.1 m/s, pitch 9.0-12.0 mrad" in text
    assert "undecided at 10.2 m/s" in text and f"**{law['verdict']}**" in text
    assert "Landau" not in text and "at most 3.00 %" in text
    assert "stays on its wheels to the end of the run at 9.9 m/s of 9.9, 10.2 m/s" in text
    fig = plot_bifurcation_run(bifurcation_results(bif), tmp_path / "b.png", 9.94)
    assert len(fig.axes) == 2 and (tmp_path / "b.png").stat().st_size > 10_000


@pytest.mark.slow
def test_a_cycle_found_from_two_starts_is_the_same_cycle():
    """10.1 m/s, 310 kAt, 1000 s (~10-30 s of wall time each): from the trim + 1 mm (growing
    into the cycle) and from trim + 8 mm + 12 mrad (shrinking into it) both runs converge,
    to the same amplitudes and frequency within twice the convergence tolerance (each is
    within TOL of its own windows' mean)."""
    from maglev_drake.config import load_config

    cfg = load_config()
    a, b = (bf.speed_run(cfg, 10.1, 310.0, 1000.0, bf.parse_start(s))
            for s in ("trim+1mm", "trim+8mm+12mrad"))
    assert a["outcome"] == b["outcome"] == "limit_cycle"
    for k in ("pitch_amp_mrad", "z_amp_mm", "f_hz"):
        assert a[k] == pytest.approx(b[k], rel=2 * bf.TOL)


def test_neutral_oscillation_at_the_onset_is_not_a_cycle():
    """exp(+5e-5 t) (the growth 0.001 m/s above the onset): over the 200 s span it changes
    only 1 %, within the 2 % spread, but it never changed more than that: undecided, not a
    cycle (the converged-looking amplitude is just the start's)."""
    c = _classify(_signal(1e-3 * np.exp(5e-5 * T)))
    assert c["outcome"] == "undecided" and not c["converged"]


@pytest.mark.slow
def test_time_domain_growth_changes_sign_at_the_stability_maps_onset():
    """An independent oracle for the onset: the moving-frame stability map's onset at 310 kAt
    (9.94 m/s) against the nonlinear compiled-engine runs, 240 s from the trim + 1 mm: the
    fitted rate of ln A over the window amplitudes after the first 40 s (the other mode's
    transient) is negative 0.06 m/s below the map's onset and positive 0.06 m/s above it
    (there |sigma| ~ 4e-3 1/s, 20x the rate tolerance)."""
    from maglev_drake.config import load_config
    from maglev_drake.studies.stability import crossings, onset, stability_map

    cfg = load_config()
    ds = stability_map(cfg, [9.8, 10.1], [310.0])
    v_on = min(r["v_mps"] for r in onset(ds, crossings(cfg, ds)) if r["v_mps"] is not None)
    rates = []
    for v in (v_on - 0.06, v_on + 0.06):
        a = np.asarray(bf.speed_run(cfg, round(v, 3), 310.0, 240.0,
                                    bf.parse_start("trim+1mm"))["window_pitch_mrad"])[2:]
        rates.append(np.polyfit(bf.WINDOW_S * np.arange(a.size), np.log(a), 1)[0])
    assert rates[0] < -20 * bf.RATE_TOL and rates[1] > 20 * bf.RATE_TOL
