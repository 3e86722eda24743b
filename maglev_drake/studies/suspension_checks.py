"""Floquet modes and free vibration of the suspended coupled Drake diagram.

The time-domain side of the three-way agreement with the secondary suspension on (issue 16):
the coupled diagram of :func:`maglev_drake.dynamics.suspended_builder.build_suspended_coupled_diagram`
(car body and bogies in the MultibodyPlant, every coil current as state) analysed as
:mod:`maglev_drake.studies.floquet` does: the one-period map with the coil-index shift, its
periodic orbit by Newton shooting and the eigenvalues of its monodromy. Every mechanical mode
(one per coordinate of :class:`maglev_drake.dynamics.suspension.SuspendedVehicle`: body heave
and pitch, bogie bounce and pitch) is an oscillatory Floquet exponent; the ones with the
largest real parts are taken, sorted by frequency, as the moving-frame route sorts its modes.

Start of the shooting: the rigid vehicle's coupled trim (moving frame), the bogies placed so
that every SCM sits where the rigid body puts it (springs at their static deflection), with the
periodic steady currents of that pose; Newton shooting moves it onto the suspended orbit.

The free vibration (:func:`suspended_free_vibration`) is
:func:`maglev_drake.studies.free_vibration.free_vibration` on this diagram (the period map's
``build``) or, from the same kicked orbit, on the compiled engine's suspended vehicle
(:mod:`maglev_drake.dynamics.compiled_suspended`; no landing wheels, as this diagram): body
kicked, body heave and pitch sampled once per coil period, the matrix pencil fitted after
``skip`` seconds, when the strongly damped bogie modes have died out, to the two least damped
modes.
"""

from __future__ import annotations

import time

import numpy as np

from maglev_drake.config import Config
from maglev_drake.dynamics.suspended_builder import build_suspended_coupled_diagram
from maglev_drake.dynamics.frames import pitch_paper
from maglev_drake.dynamics.suspension import SuspendedVehicle
from maglev_drake.em.coupled_model import steady_currents
from maglev_drake.studies.floquet import (FloquetResult, PeriodMap, check_point, exponents,
                                          periodic_orbit, select_modes)


class SuspendedPeriodMap(PeriodMap):
    """:class:`PeriodMap` of the suspended coupled diagram."""

    def __init__(self, cfg: Config, v: float, mmf_kat: float, x0: float = 0.0,
                 max_step: float | None = None):
        super().__init__(cfg, v, mmf_kat, 0.0, 3, x0, max_step,
                         build=build_suspended_coupled_diagram)
        self.kin = self.handles.coils.kinematics

    def initial_guess_q(self, q_paper, z_rigid: float, pitch_rigid: float) -> np.ndarray:
        """Reduced state at moving-frame coordinates ``q_paper`` moving at v, with the steady
        currents of the rigid pose (z_rigid, pitch_rigid) that puts the SCMs where q does."""
        plant = self.kin.plant_state(self.handles.vehicle, q_paper, x=0.0, x_dot=self.v)
        i = steady_currents(self.model, self.cfg, self.v, z_rigid, pitch_rigid, self.x0)
        return np.concatenate([plant, i[self.j_lo:self.j_hi + 1], np.zeros(self.n_control)])


def suspended_floquet_modes(cfg: Config, v: float, mmf_kat: float,
                            max_step: float | None = None) -> FloquetResult:
    """Floquet modes of the suspended coupled Drake diagram at (v, MMF) (module docstring);
    ``modes`` holds one per coordinate, sorted by frequency."""
    check_point(cfg, v, mmf_kat, 0.0, 3)
    t0 = time.perf_counter()
    pmap, guess = shooting_start(cfg, v, mmf_kat, max_step)
    sv = SuspendedVehicle(cfg)
    orbit, iterations, residual = periodic_orbit(pmap, guess, pmap.monodromy(guess))
    phi = pmap.monodromy(orbit)
    _, lam, vec = exponents(phi, pmap.fd_step, pmap.period)
    nq = pmap.handles.plant.num_positions()
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    modes, others = select_modes(lam, vec, 3, lever, nq, n=sv.n)
    return FloquetResult(
        v=float(v), mmf_kat=float(mmf_kat), damping=0.0, dof=3, period_s=pmap.period,
        steps_per_period=pmap.steps, modes=modes,
        trim=_orbit_trim(pmap, orbit),
        electrical_exponents=sorted(({"re": e.real, "im": e.imag} for e in others),
                                    key=lambda d: -d["re"]),
        newton_iterations=iterations, residual=residual, period_runs=pmap.evaluations,
        wall_time_s=time.perf_counter() - t0, orbit=orbit, monodromy=phi, period_map=pmap)


def shooting_start(cfg: Config, v: float, mmf_kat: float, max_step: float | None = None):
    """(period map, reduced state) the shooting starts from (module docstring);
    :class:`~maglev_drake.studies.floquet.NoLevitation` where the rigid vehicle has no trim."""
    from maglev_drake.studies.floquet import NoLevitation
    from maglev_drake.studies.stability import coupled_trim

    rigid = coupled_trim(cfg.replace(suspension={"enabled": False}), v, mmf_kat)
    if not rigid["levitates"]:
        raise NoLevitation(rigid["reason"])
    pmap = SuspendedPeriodMap(cfg, v, mmf_kat, max_step=max_step)
    guess = pmap.initial_guess_q(SuspendedVehicle(cfg).from_rigid(rigid["z_m"],
                                                                  rigid["pitch_rad"]),
                                 rigid["z_m"], rigid["pitch_rad"])
    return pmap, guess


def _orbit_trim(pmap: SuspendedPeriodMap, orbit) -> dict:
    """Means over one period of the orbit: ``z_m`` the mean SCM height (the moving-frame
    trim's ``z_m``), ``pitch_rad`` the body's pitch (trapezoid over the steps)."""
    t, z, p = [], [], []

    def record(tt, x):
        t.append(tt)
        z.append(np.mean(pmap.kin.scm_motion(x)[1]))
        p.append(pitch_paper(x[2]))

    pmap(orbit, record=record)
    span = t[-1] - t[0]
    return {"z_m": float(np.trapezoid(z, t) / span), "pitch_rad": float(np.trapezoid(p, t) / span),
            "x0_m": pmap.x0}


def suspended_free_vibration(cfg: Config, v: float, mmf_kat: float, duration: float = 10.0,
                             skip: float = 2.0, floquet: FloquetResult | None = None, **kw):
    """Free vibration of the suspended coupled diagram, fitted to the two least damped modes
    (:func:`maglev_drake.studies.free_vibration.free_vibration`'s keywords pass through, e.g.
    ``engine``: on ``"compiled"`` the suspended vehicle's orbit is shot and run on the compiled
    engine, :func:`~maglev_drake.studies.free_vibration.engine_orbit`, when ``floquet`` is
    None)."""
    from maglev_drake.studies.free_vibration import check_engine, engine_orbit, free_vibration

    engine = kw.pop("engine", "drake")
    check_engine(cfg, v, mmf_kat, 0.0, 3, engine)
    if floquet is None:
        floquet = (suspended_floquet_modes(cfg, v, mmf_kat) if engine == "drake"
                   else engine_orbit(*shooting_start(cfg, v, mmf_kat)))
    return free_vibration(cfg, v, mmf_kat, duration=duration, skip=skip, floquet=floquet,
                          engine=engine, **kw)
