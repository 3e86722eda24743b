"""The compiled H(Omega) (em/response_kernel.py) against the numpy reference, and the rigid
vehicle's modes against the numbers measured before this change (bench/results/stability.json,
written by issue 8's bench with the lfilter reference)."""

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from maglev_drake.em.harmonic_response import side_response

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("omega", [0.0, 12.7, 12.7 - 0.3j, 40.0 + 2.0j, 3.0j])
@pytest.mark.parametrize("source, motional", [("z", True), ("x", True), ("z", False)])
def test_compiled_response_equals_reference(ref_cfg, omega, source, motional):
    """Same recursion and sums in another order: equal to 1e-12 of the largest entry
    (measured: < 1e-14)."""
    sr = side_response(ref_cfg, 14.0, [0.041, 0.0399, 0.0362, 0.035])
    fast = sr.response(omega, source, motional, fast=True)
    ref = sr.response(omega, source, motional, fast=False)
    assert_allclose(fast, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_rigid_modes_unchanged_from_before(ref_cfg):
    """Headline modes (14 m/s, 310 kAt) as issue 8 measured them; the compiled response and
    the distinct-root solver move them by rounding only (rtol 1e-10)."""
    from maglev_drake.studies.stability import harmonic_modes

    before = json.loads((ROOT / "bench" / "results" / "stability.json").read_text())
    for now, then in zip(harmonic_modes(ref_cfg, 14.0, 310.0), before["headline_modes"]):
        assert_allclose(now["f_hz"], then["f_hz"], rtol=1e-10)
        assert_allclose(now["sigma_per_s"], then["sigma_per_s"], rtol=1e-10)
