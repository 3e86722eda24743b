"""The quench study: every single-SCM quench of the coupled model, run and reduced.

For k = 1..n (both sides' SCM k, the coupled model keeps left = right) one coupled run of
:func:`maglev_drake.studies.simulate.simulate` with :class:`maglev_drake.studies.scenarios.Quench`
(SCM k's current decays as exp(-(t - t_q)/tau) from t_q), reduced by
:func:`maglev_drake.studies.scenarios.quench_metrics` (means before and after, peak heave and
pitch excursions, touchdown, peak drag change; paper z down). The "after" means are over the
record's last min(2, max(0.5, duration - t_q - 6 tau)) s: from six decay times after the quench
on when the record is long enough, 0.5 to 2 s. This module sits above the run loop, apart from
the scenario definitions and parsers, which the run loop's routes import.
"""

from __future__ import annotations

from maglev_drake.config import Config
from maglev_drake.studies.scenarios import QUENCH_TAU_S, Quench, quench_metrics
from maglev_drake.studies.simulate import simulate


def quench_study(cfg: Config, v: float = 14.0, mmf_kat: float = 310.0, z0_mm: float = 40.0,
                 t_q: float = 2.0, tau: float = QUENCH_TAU_S, duration: float = 7.0):
    """Each single-SCM quench (k = 1..n, both sides) of the coupled model: list of
    (:func:`quench_metrics` with ``scm``, the run's Dataset)."""
    out = []
    for k in range(1, len(cfg.vehicle.scm_x) + 1):
        r = simulate(cfg, "coupled", v, mmf_kat, z0_mm, duration, quench=Quench(k, t_q, tau))
        settle = min(2.0, max(0.5, duration - t_q - 6 * tau))
        out.append(({"scm": k, "tau_s": tau, "message": r.message,
                     **quench_metrics(r.dataset, t_q, settle)}, r.dataset))
    return out
