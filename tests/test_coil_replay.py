"""Coil currents replayed along a trajectory against the coupled model's periodic steady state
(superposed single-SCM kernels: an independent construction of the same circuit)."""

import numpy as np
import pytest

from maglev_drake.config import load_config
from maglev_drake.em.coupled_model import KA, coupled_model, steady_currents
from maglev_drake.em.coil_replay import replay_currents


@pytest.mark.parametrize("z, pitch", [(0.040, 0.0), (0.036, 0.002)])
def test_constant_pose_replay_is_the_steady_state(z, pitch):
    cfg = load_config(None)
    v = 14.0
    m = coupled_model(cfg, 310.0)
    t = np.arange(0, 0.25, 1 / 2000)
    coil_x, cur = replay_currents(m.par, m.line.x_first, m.cut, m.scm_x, m.scm_current, t,
                                  v * t, np.full_like(t, z), np.full_like(t, pitch), v)
    idx = np.round((coil_x - m.line.x_first) / m.par.pitch).astype(int)
    assert np.allclose(coil_x, m.line.x_first + m.par.pitch * idx)
    on_line = (idx >= 0) & (idx < m.line.n_coils)
    for k in (0, 250, 499):
        ref = steady_currents(m, cfg, v, z, pitch, x=v * t[k]) * KA
        # both cut the coupling ~7e-5 of its peak away (the kernel also tapers): 2e-4 of the peak
        np.testing.assert_allclose(cur[k, on_line], ref[idx[on_line]],
                                   atol=2e-4 * np.abs(ref).max())
