"""SCM current programme of a quench, for the coupled model's ``scm_currents`` input.

SCM k (1-based, front to rear, the same SCM on both sides: the coupled model keeps left =
right) loses its current exponentially from the quench time t_q with time constant tau:

    I_k(t) = I_k0                             t < t_q
    I_k(t) = I_k0 exp(-(t - t_q) / tau)       t >= t_q,     dI_k/dt = -I_k(t) / tau

every other SCM keeps I_0 = polarity * MMF. Output ``scm_currents`` (2n): I_1..I_n (kAt, with
polarity sign), then dI_1/dt..dI_n/dt (kAt/s), the layout of
:class:`maglev_drake.dynamics.systems.coil_current_system.CoilCurrentSystem`'s input. The rate
jumps from 0 to -I_k0/tau at t_q (the current itself is continuous); a fixed-step integrator
straddling t_q sees that kink inside one step only.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem


class QuenchSource(LeafSystem):
    """Constant SCM currents ``initial_kat`` (n,), SCM ``scm`` (1-based) decaying from ``t_q``."""

    def __init__(self, initial_kat, scm: int, t_q: float, tau: float):
        super().__init__()
        self.initial = np.asarray(initial_kat, float)
        n = len(self.initial)
        if not 1 <= scm <= n:
            raise ValueError(f"scm must be in 1..{n}, got {scm}")
        if not (t_q >= 0 and tau > 0):
            raise ValueError(f"need t_q >= 0 and tau > 0, got {t_q}, {tau}")
        self.scm, self.t_q, self.tau = int(scm), float(t_q), float(tau)
        # the output's calc runs at every derivative evaluation: plain floats and one buffer
        self._before = np.concatenate([self.initial, np.zeros(n)])
        self._buf = self._before.copy()
        self._i0, self._k, self._n = float(self.initial[self.scm - 1]), self.scm - 1, n
        self.DeclareVectorOutputPort("scm_currents", 2 * n, self._calc)

    def currents(self, t: float):
        """(I (kAt), dI/dt (kAt/s)) at time ``t``."""
        i = self.initial.copy()
        rate = np.zeros_like(i)
        if t >= self.t_q:
            k = self.scm - 1
            i[k] *= math.exp(-(t - self.t_q) / self.tau)
            rate[k] = -i[k] / self.tau
        return i, rate

    def inputs(self, t):
        """The output at times ``t`` (N,): (N, 2n), vectorised (for recording a run)."""
        return quench_inputs(self.initial, self.scm, self.t_q, self.tau, t)

    def _calc(self, context, out):
        """:meth:`currents` at the context's time, without numpy temporaries (the same
        values: ``tests/test_scenarios.py``)."""
        t = context.get_time()
        if t < self.t_q:
            out.SetFromVector(self._before)
            return
        i = self._i0 * math.exp(-(t - self.t_q) / self.tau)
        self._buf[self._k] = i
        self._buf[self._n + self._k] = -i / self.tau
        out.SetFromVector(self._buf)


def quench_inputs(initial_kat, scm: int, t_q: float, tau: float, t) -> np.ndarray:
    """The ``scm_currents`` programme (module docstring) at times ``t`` (N,): (N, 2n), SCM
    ``scm`` (1-based; 0: no quench) decaying from ``t_q``, vectorised."""
    initial = np.asarray(initial_kat, float)
    t = np.asarray(t, float)
    i = np.broadcast_to(initial, (len(t), len(initial))).copy()
    rate = np.zeros_like(i)
    if scm > 0:
        k, after = scm - 1, t >= t_q
        i[after, k] *= np.exp(-(t[after] - t_q) / tau)
        rate[after, k] = -i[after, k] / tau
    return np.concatenate([i, rate], axis=1)
