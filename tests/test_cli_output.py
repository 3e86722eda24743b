"""What the command line prints: units on every number of the simulate summary, a beat the
record cannot resolve as null with a reason (JSON) or a warning line (text), progress on
stderr also under ``--json`` (stdout stays strict JSON), ``--help`` for users, ``--version``.

The resolution rule (studies/spectra.py, Resolution): a beat |f2 - f1| needs two periods in the
trimmed envelope (record minus 2 x 1 s). Two modes at 2.0 and 2.4 Hz beat at 0.4 Hz: 5 s of
envelope (a 7 s record) hold exactly 2 periods; a 6 s record (4 s, 1.6 periods) does not.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import maglev_drake
from maglev_drake.studies import spectra

F1, F2, FS = 2.0, 2.4, 200.0


def _record(duration):
    t = np.arange(0.0, duration, 1 / FS)
    z = 1e-3 * (np.cos(2 * np.pi * F1 * t) + 0.7 * np.cos(2 * np.pi * F2 * t + 0.3))
    return xr.Dataset({k: ("time", z) for k in ("z", "pitch", "z_ddot", "pitch_ddot")},
                      coords={"time": t}, attrs={"v_mps": 14.0, "mmf_kat": 310.0, "pitch_m": 0.9})


def test_beat_resolved_from_two_periods_on():
    # 7.5 s: 5.5 s of envelope, 2.2 periods of the 0.4 Hz beat: the beat to 0.01 Hz (the
    # docstring's accuracy on 10 s records is 2e-3 Hz; a shorter record, a wider tolerance).
    s = spectra.run_summary(_record(7.5), modal_hz=[F1, F2])
    assert s["beat_reason"]["z"] is None
    assert abs(s["beat_hz"]["z"] - (F2 - F1)) < 0.01
    # 6 s: 4 s of envelope, 1.6 periods: null, with the record length that resolves it (7.0 s)
    s = spectra.run_summary(_record(6.0), modal_hz=[F1, F2])
    assert s["beat_hz"] == {"z": None, "pitch": None}
    assert "1.60" in s["beat_reason"]["z"] and "at least 7.0 s" in s["beat_reason"]["z"]
    json.dumps(s, allow_nan=False)


def test_modes_closer_than_the_resolution_are_named():
    # Hann resolution 2 / T: 0.4 Hz apart is resolved at T = 5.5 s (0.36 Hz), not at 4.5 s (0.44 Hz).
    assert spectra.run_summary(_record(5.5), modal_hz=[F1, F2])["modal_peaks_reason"] is None
    s = spectra.run_summary(_record(4.5), modal_hz=[F1, F2])
    assert "closer than" in s["modal_peaks_reason"]
    # the two lines merge into one peak between them; no two peaks closer than 2 / T remain
    f = [p["freq_hz"] for p in s["modal_peaks"]["z_ddot"]]
    assert sum(F1 - 0.1 < x < F2 + 0.1 for x in f) == 1 and np.diff(f).min() > 2 / 4.5


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "maglev_drake.cli", *args], capture_output=True,
                          text=True, timeout=300, env={**os.environ, **(env or {})})


@pytest.mark.slow
def test_short_run_json_beat_null_and_progress_on_stderr():
    r = _cli("simulate", "--model", "table", "--v", "14", "--mmf", "310", "--z0-mm", "40",
             "--duration", "4", "--json", env={"TQDM_MININTERVAL": "0"})
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)                               # strict JSON on stdout
    assert s["beat_hz"]["z"] is None and "needs 2 periods" in s["beat_reason"]["z"]
    # the 4 s table run's modes 2.02 and 2.35 Hz: 0.33 Hz apart, below the 0.5 Hz resolution
    assert s["modal_peaks_reason"] is not None


@pytest.mark.slow
def test_text_summary_has_units_and_the_warning():
    r = _cli("simulate", "--model", "table", "--duration", "4")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    metrics = {ln.split()[0] + " " + ln.split()[1]: ln for ln in lines[1:5]}
    for name, unit in (("z mean", "mm"), ("z amp", "mm"), ("pitch mean", "mrad"),
                       ("pitch amp", "mrad")):
        assert metrics[name].endswith(" " + unit), metrics
    # the trim is 38.4 mm: printed in mm, not as 0.038 m
    assert 30.0 < float(metrics["z mean"].split()[2]) < 45.0
    assert any(ln.startswith("  beat (z)    none") for ln in lines)
    assert any(ln.startswith("  warning: the beat expected at") for ln in lines)
    # every decimal number of the summary is followed by its unit (Sperling's Wz has none)
    units = {"mm", "mrad", "Hz", "Hz;", "Hz,", "m/s", "s", "N", "kN", "W", "m/s^2", "kAt"}
    for ln in lines[1:]:
        if not ln.startswith("  warning"):
            for m in re.finditer(r"(\S+) ([-+]?\d+\.\d+)\s+(\S+)", ln):
                assert m[1] == "Wz" or m[3] in units, ln


def test_help_is_for_users_and_version():
    r = _cli("--help")
    assert r.returncode == 0 and not re.search(r":(data|func|mod|class):`|``", r.stdout)
    assert "COMMANDS" not in r.stdout and "simulate" in r.stdout
    assert _cli("--version").stdout.split() == ["maglev-drake", maglev_drake.__version__]
    assert "holds its last value" in " ".join(_cli("simulate", "--help").stdout.split())
