"""Runs of the coupled model on its compiled floor (:mod:`maglev_drake.dynamics.coupled_floor`).

The same case as :func:`maglev_drake.studies.simulate.simulate` ``(cfg, "coupled", v, mmf_kat,
z0_mm, duration)`` (dof=3, constant SCM currents): the body at rest in heave and pitch at
z(0), moving at v, the coil currents at their periodic steady state
(:func:`maglev_drake.em.coupled_model.steady_currents`), on the coils the
run can reach (``coils_reached``), integrated by the fixed-step RK5 of the floor with the
coupled run's step (:func:`maglev_drake.studies.run_settings.coupled_step`). Only the
integration is timed (``integration_s``): the counterpart of the Drake run's ``AdvanceTo``.
Free of Drake: it imports no pydrake (tests/test_coupled_floor.py runs it without), the body
state in Drake axes from ``dynamics.frames`` alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import z_paper
from maglev_drake.dynamics.coupled_floor import integrate, integrate_batch
from maglev_drake.dynamics.planar_body import body_constants
from maglev_drake.em.coupled_model import (coils_reached, coupled_model, coupling_table,
                                           kernel_args, steady_currents)
from maglev_drake.studies.run_settings import coupled_step


@dataclass(frozen=True)
class FloorRun:
    """Step times (n+1,), body states (n+1, [N,] 6; Drake axes: x, z_d, theta_d and rates), the
    final coil currents (kA), derivative evaluations, steps and the integration's wall time."""

    t: np.ndarray
    body: np.ndarray
    currents: np.ndarray
    derivative_evaluations: int
    steps: int
    integration_s: float


def _systems(cfg: Config, mmf_kat: float, v_max: float, duration: float):
    m = coupled_model(cfg, mmf_kat, n_coils=coils_reached(cfg, v_max, duration))
    return m, kernel_args(m, coupling_table(m.par, m.cut, m.n_slots))


def _start(cfg, model, v, z0_mm):
    """Body state [x, z_d, theta_d, x_dot, z_dot_d, theta_dot_d] (Drake axes: level, at rest
    in heave and pitch at paper height z0, moving at v) and the steady coil currents (kA)."""
    z0 = 1e-3 * z0_mm
    return (np.array([0.0, z_paper(z0), 0.0, v, 0.0, 0.0]),
            steady_currents(model, cfg, v, z0))


def floor_run(cfg: Config, v: float, mmf_kat: float, z0_mm: float, duration: float) -> FloorRun:
    """One coupled case on the floor (see the module docstring)."""
    model, kd = _systems(cfg, mmf_kat, v, duration)
    run = kd.bind(integrate)
    body0, i0 = _start(cfg, model, v, z0_mm)
    y0 = np.concatenate([body0, i0])
    body = body_constants(cfg.vehicle)
    h = coupled_step(cfg, v)
    run(body, model.scm_inputs, y0, h, min(duration, 2 * h))  # compile or load
    t0 = time.perf_counter()
    t, x, y, evals, steps = run(body, model.scm_inputs, y0, h, float(duration))
    wall = time.perf_counter() - t0
    return FloorRun(t, x, y[6:], int(evals), int(steps), wall)


def floor_batch(cfg: Config, v, mmf_kats, z0_mm, duration: float) -> FloorRun:
    """N coupled cases in one state vector on the floor (the Drake batch's layout: every
    vehicle on its own line of the coils the fastest can reach, one step for all: the fastest
    case's). ``body`` is (n+1, N, 6)."""
    v, mmf_kats, z0_mm = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, float))
                                               for a in (v, mmf_kats, z0_mm)))
    run = _systems(cfg, 1.0, float(v.max()), duration)[1].bind(integrate_batch)
    starts = []
    for vk, mk, zk in zip(v, mmf_kats, z0_mm):
        mk_model = _systems(cfg, float(mk), float(v.max()), duration)[0]
        starts.append((*_start(cfg, mk_model, float(vk), float(zk)), mk_model.scm_inputs))
    plant0 = np.array([s[0] for s in starts])
    i0 = np.concatenate([s[1] for s in starts])
    U = np.array([s[2] for s in starts])
    body = body_constants(cfg.vehicle)
    h = coupled_step(cfg, v)
    run(body, U, plant0, i0, h, min(duration, 2 * h))  # compile or load
    t0 = time.perf_counter()
    t, x, cur, evals, steps = run(body, U, plant0, i0, h, float(duration))
    wall = time.perf_counter() - t0
    return FloorRun(t, x, cur, int(evals), int(steps), wall)
