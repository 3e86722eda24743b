"""The Monte Carlo of irregular lines (studies/montecarlo.py, ``maglev-drake montecarlo``).

Oracles: line k is the run of ``simulate --coil-offsets-mm SIGMA:SEED+k`` (the seed contract,
checked against run_vehicle with scenarios.parse_offsets); sigma = 0 is the smooth line; the
same seeds give the same statistics, bit for bit (the runs are deterministic: a fixed step);
the statistics are numpy's of the per-line values. 4 s runs (the envelope rate needs a record
of MIN_SPECTRAL_S), in this process (workers=1) except the command's.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from maglev_drake.config import ConfigError, load_config
from maglev_drake.studies import montecarlo as mc
from maglev_drake.studies.scenarios import line_coils, parse_offsets
from maglev_drake.studies.simulate import run_summary, run_vehicle
from maglev_drake.vehicle_model import describe

from conftest import run_cli

CFG = load_config()
STUDY = mc.Study(v=14.0, mmf_kat=310.0, z0_mm=40.0, duration=4.0, sigma_mm=1.0, seed=3)


def _metrics(offsets):
    m = describe(CFG, "coupled", 3, v=14.0, offsets=offsets, engine="compiled")
    return mc.line_metrics(run_summary(run_vehicle(m, 310.0, 40.0, 4.0)))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("mc")
    return out, *mc.run_montecarlo(CFG, out, 2, STUDY, workers=1, progress=False)


def test_line_k_is_simulate_with_seed_plus_k(study):
    _, ds, _ = study
    want = _metrics(parse_offsets(f"1:{STUDY.seed + 1}", line_coils(CFG)[1]))
    assert int(ds.seed[1]) == STUDY.seed + 1
    for m in mc.METRICS:   # the same run: equal to the last bit
        assert float(ds[m][1]) == want[m] or (math.isnan(want[m]) and np.isnan(ds[m][1])), m
    assert ds.z_amp[0] != ds.z_amp[1]   # two draws, two lines


def test_same_seeds_same_statistics_and_a_resume_reuses_every_line(study, tmp_path):
    out, ds, stats = study
    again = mc.run_montecarlo(CFG, tmp_path, 2, STUDY, workers=1, progress=False)[1]
    assert again == stats
    resumed, stats2 = mc.run_montecarlo(CFG, out, 2, STUDY, workers=1, progress=False)
    assert resumed.attrs["lines_reused"] == 2 and stats2 == stats
    on_disk = json.loads((out / "montecarlo.json").read_text())
    assert on_disk["z_amp"]["mean"] == pytest.approx(stats["z_amp"]["mean"], rel=1e-15)


def test_statistics_are_numpys_of_the_lines(study):
    _, ds, stats = study
    z = ds.z_amp.values
    assert stats["z_amp"]["mean"] == np.mean(z) and stats["z_amp"]["std"] == np.std(z, ddof=1)
    assert stats["z_amp"]["p50"] == np.median(z)
    assert stats["lines"] == 2 and stats["status"] == {"ok": 2}


def test_sigma_zero_lines_equal_the_smooth_line(tmp_path):
    """sigma = 0: every offset is 0.0, so each line is the smooth line's run (exactly: the
    engine subtracts 0.0 from each coil's height)."""
    smooth = _metrics(None)
    ds, stats = mc.run_montecarlo(CFG, tmp_path, 2, mc.Study(14.0, 310.0, 40.0, 4.0, 0.0, 7),
                                  workers=1, progress=False)
    for m in mc.METRICS:
        np.testing.assert_array_equal(ds[m].values, [smooth[m]] * 2, m)
    assert stats["z_amp"]["std"] == 0.0


def test_bad_input_names_the_option(tmp_path):
    with pytest.raises(ConfigError, match="--coil-offsets-mm"):
        mc.parse_sigma("-1:2")
    with pytest.raises(ConfigError, match=r"^invalid value --n = 0"):
        mc.check_study(CFG, tmp_path, 0, STUDY, 1, {"n": "--n"})
    # an endless line holds only on the compiled engine's moving window (vehicle_model.RULES)
    endless = CFG.replace(ground={"endless": True})
    drake = mc.Study(**{**dataclasses.asdict(STUDY), "engine": "drake"})
    with pytest.raises(ConfigError, match="ground.endless"):
        mc.check_study(endless, tmp_path, 1, drake, 1, {"engine": "--engine"})


@pytest.mark.slow
def test_command_in_two_workers_equals_the_in_process_study(study, tmp_path):
    """The command's pool (two workers from the compiled engine's preload) gives the lines of
    the in-process study; --json prints the statistics."""
    _, ds, stats = study
    r = run_cli("montecarlo", "--n", "2", "--coil-offsets-mm", f"1:{STUDY.seed}", "--duration",
                "4", "--workers", "2", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr[-800:]
    printed = json.loads(r.stdout)
    assert printed["z_amp"] == pytest.approx(stats["z_amp"], rel=1e-12)
