"""Integrator settings and cost estimates of the time-domain runs (no Drake: the sweep's calling
process checks a sweep's cost with these before any worker imports the simulator).

:mod:`maglev_drake.studies.simulate` runs with :data:`INTEGRATOR`; :func:`run_cost` estimates a
run's peak memory and wall time for the input checks of :mod:`maglev_drake.inputs`.
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config

MODELS = ("table", "mean", "coupled")
# Integrator per model: Drake scheme, largest step (s) and default accuracy (error control).
# Table model (bench/bench_table.py; 10 s at 14 m/s, 310 kAt, z0 = 30, 40, 50 mm): RK5's error
# estimate lets steps grow past the 78 Hz force harmonic and the slow modes drift (mm errors at
# accuracy 1e-4..1e-6 uncapped); at a tighter accuracy it rejects many steps instead. Capped at
# 8 ms with accuracy 1e-4 it takes every step at the cap, ~880 derivative evaluations per
# simulated second, within 1.3 um / 0.5 urad of a tight reference; RK3 needs as many
# evaluations for 3-30 um. The mean model has no harmonics. Coupled model
# (bench/bench_coupled.py): RK5 with error control rejects about every other step and drifts
# (-263 um at 1e-4); fixed 5 ms RK5 steps stay within 4 um / 1 urad of a 0.5 ms reference.
# Entries: scheme, largest (or fixed) step in s, accuracy, error control. An explicit
# ``accuracy`` argument always turns error control on.
INTEGRATOR = {
    "table": ("runge_kutta5", 0.008, 1e-4, True),
    "mean": ("runge_kutta5", 0.008, 1e-4, True),
    "coupled": ("runge_kutta5", 0.005, 1e-4, False),
}
# The coupled model's fixed step is also at most a quarter of the coil-passing period p / v: at
# 5 ms a step spans more than a coil period above 72 m/s, and the Floquet exponents through the
# same integrator were off by 8 % in sigma at 60 m/s and of the wrong sign at 100 m/s. The cap
# binds only above p / (4 * 5 ms) = 18 m/s for the reference pitch.
COUPLED_STEPS_PER_PERIOD = 4


def coupled_step(cfg: Config, v) -> float:
    """Fixed RK5 step (s) of the coupled model at speed(s) ``v``: min(5 ms, p / (4 max v))."""
    v_max = float(np.max(np.asarray(v, float)))
    return min(INTEGRATOR["coupled"][1], cfg.ground.pitch / (COUPLED_STEPS_PER_PERIOD * v_max))


def integrator_for(cfg: Config, model: str, v):
    """The model's :data:`INTEGRATOR` entry with the coupled model's step for speed(s) ``v``."""
    scheme, max_step, accuracy, error_control = INTEGRATOR[model]
    if model == "coupled":
        max_step = coupled_step(cfg, v)
    return scheme, max_step, accuracy, error_control

# Wall seconds per simulated second (build and resampling included), single runs at the
# reference settings on the 2-core reference machine under load (bench/bench_table.py,
# bench_coupled.py: 2.4 s and ~4 s per 10 s unloaded), doubled for dof=6; plus a fixed build cost.
RUN_RATE_S = {"table": 0.3, "mean": 0.2, "coupled": 0.6}
# The compiled engine (studies/engine_run.py; 4 s and 20 s runs at 14 m/s, 2026-12-22): ~9 ms
# of integration and ~0.15 s of recording at 2000 Hz per simulated second; its fixed cost ~0.5 s.
COMPILED_RATE_S, COMPILED_BUILD_S = 0.2, 0.5
BUILD_S = 2.0
# The coupled dof=6 run simulates both walls (studies/lateral_simulate.py): ~11x the 3-DOF run's
# wall time (bench/bench_two_side.py), i.e. ~5x RUN_RATE_S["coupled"]; its state holds one current
# per mesh (2, or 3 cross-connected) and coil.
COUPLED_6DOF_FACTOR = 5.0
# Simulated sensors (control.sensors = "simulated", Drake engine): the sampled sensors cap the
# step at 1 / control.sample_rate; the whole run took 2.07x the CPU of its ideal-sensor twin
# (2026-12-22, tests/test_control_sensors.py's run, 1 ms steps against 2.5 ms).
SENSED_FACTOR = 2.1


def run_cost(cfg: Config, model: str, duration: float, dof: int = 3,
             v: float | None = None, engine: str = "drake") -> tuple[float, float]:
    """Estimated (peak bytes, wall seconds) of one :func:`simulate` run.

    The compiled engine (``engine="compiled"``) holds only its coil window as state: its step
    log is four rows of 6 + W floats a step (:func:`compiled_cost`), its record the body's six
    states and the SCM forces; memory and time grow with the duration, not its square.

    Memory: the step log (every accepted step: state and derivative as small arrays, about
    16 n + 260 bytes) and the resampled record (the interpolated states, the plant states, their
    derivatives and the SCM forces at ``duration * sample_rate`` samples, ~4 copies of each during
    resampling). States: the plant's (6 for dof=3, 13 for dof=6) plus, for the coupled model,
    one current per ground coil of the line (``track_length / pitch``), per mesh for dof=6.
    Simulated sensors (``control.sensors``) cap the step at the sample period and cost
    :data:`SENSED_FACTOR` of the time.
    """
    if engine == "compiled":
        return compiled_cost(cfg, duration, v)
    nplant = 6 if dof == 3 else 13
    nstate = nplant
    if model == "coupled":
        meshes = 1 if dof == 3 else (3 if cfg.ground.cross_connected else 2)
        nstate += meshes * (int(cfg.ground.track_length / cfg.ground.pitch) + 1)
    n_samp = duration * cfg.numerics.sample_rate + 1
    n_steps = duration / (coupled_step(cfg, v) if model == "coupled" and v is not None
                          else INTEGRATOR.get(model, INTEGRATOR["table"])[1])
    sensed = model == "coupled" and cfg.control.enabled and cfg.control.sensors == "simulated"
    if sensed:
        n_steps = max(n_steps, duration * cfg.control.sample_rate)
    nscm = 2 * len(cfg.vehicle.scm_x)
    nbytes = n_steps * (16 * nstate + 260) + n_samp * 8 * (4 * nstate + 4 * nplant + 2 * nscm + 12)
    dof_factor = 1 if dof == 3 else (COUPLED_6DOF_FACTOR if model == "coupled" else 2)
    seconds = (BUILD_S + duration * RUN_RATE_S.get(model, 1.0) * dof_factor
               * (SENSED_FACTOR if sensed else 1.0))
    return nbytes, seconds


def compiled_cost(cfg: Config, duration: float, v: float | None) -> tuple[float, float]:
    """(peak bytes, wall seconds) of a compiled-engine run (:func:`run_cost`)."""
    from maglev_drake.em.coupled_model import coupled_model, window_size

    x = cfg.vehicle.scm_x
    ny = 6 + window_size(coupled_model(cfg, 1.0, n_coils=1))
    n_steps = duration / coupled_step(cfg, v if v is not None else 1.0) + 1
    n_samp = duration * cfg.numerics.sample_rate + 1
    nscm = 2 * len(x)
    nbytes = n_steps * 8 * 4 * ny + n_samp * 8 * (4 * 6 + 4 * nscm + 24)
    return nbytes, COMPILED_BUILD_S + duration * COMPILED_RATE_S
