"""The suspended vehicle's record of a compiled-engine run.

The keys and assembly of the Drake route's
:class:`~maglev_drake.studies.suspended_run.SuspendedRecorder` (bogie heave and pitch, spring
deflection, damper force and power, wheel loads, kinetic, potential and spring energy); the
values from the engine's step log: the coil quantities by
:func:`~maglev_drake.studies.engine_samples.coil_samples` at the SCMs' bogie poses, the
accelerations, wheel loads and energies of the compiled plant
(:mod:`maglev_drake.dynamics.compiled_suspended`). With ``[control]`` the bogie actuators'
states u_b (the run log's columns after the plant's: cubic Hermite with their exact rates,
:func:`~maglev_drake.studies.control_run.control_states`) add their generalized force -2
clip(u_b, -F, F) on each slider s_b to the accelerations, as in the Drake diagram; their
record is the Drake route's (:func:`~maglev_drake.studies.control_run.bogie_control_record`).
"""

from __future__ import annotations

import numpy as np

from maglev_drake.dynamics import compiled_engine as ce
from maglev_drake.dynamics import compiled_suspended as cs
from maglev_drake.dynamics.landing_wheels import wheel_parameters
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics
from maglev_drake.studies.control_run import control_states
from maglev_drake.studies.engine_samples import coil_samples
from maglev_drake.studies.suspended_run import SuspendedRecorder


class SuspendedEngineRecord(SuspendedRecorder):
    """The suspended vehicle's record of an engine run: the keys of the Drake route's
    :class:`~maglev_drake.studies.suspended_run.SuspendedRecorder` (its assembly), the values
    from the engine's step log: the coil quantities by :func:`coil_samples` at the SCMs' bogie
    poses, the accelerations, wheel loads and energies of the compiled plant
    (:func:`~maglev_drake.dynamics.compiled_suspended.sample_rates`), with the actuators'
    force (module docstring)."""

    def __init__(self, cfg, d: ce.EngineData, er: ce.EngineRun, profile):
        self.cfg, self.profile, self.d, self.er = cfg, profile, d, er
        self.kin = SuspendedKinematics(cfg)          # its nq and mechanics, no plant
        self.sv = self.kin.sv
        self.iz = d.susp.iz.tolist()
        self.kin.iz = self.iz                        # the sliders, where binding puts them
        self.ip = [p for p in d.susp.ip.tolist() if p >= 0]
        self.wheel_params = wheel_parameters(cfg)

    def _points(self, ps, bogie, arm) -> np.ndarray:
        out = np.empty((len(ps), 4, len(bogie)))
        cs.sample_points(self.d.susp, np.ascontiguousarray(ps), bogie, arm, out)
        return out

    def _states(self, t, ps, steps):
        """The plant states, then the actuator forces (module docstring) at ``t``."""
        nb, nc = self.er.nb, self.er.nc
        return np.hstack([ps, control_states(t, *steps, nb + np.arange(nc))]) if nc else ps

    def _generalized(self, t, x) -> np.ndarray:
        """The generalized forces beside the SCMs' and wheels' (N, nq): the propulsion on x,
        the actuators' -2 clip(u_b) on each slider."""
        d, nq = self.d, self.d.susp.nq
        gf = np.zeros((len(t), nq))
        gf[:, 0] = [ce.force_hold(d.knots_t, d.knots_f, ti) for ti in t]
        if self.er.nc:
            gf[:, self.iz] -= 2.0 * np.clip(x[:, 2 * nq:], -d.control[3], d.control[3])
        return gf

    def _evaluate(self, t, x) -> dict:
        d, s = self.d, self.d.susp
        ps = np.ascontiguousarray(x[:, :2 * s.nq])
        pos = self._points(ps, s.scm_b, s.scm_a)[:, :2].transpose(0, 2, 1)
        fz, fx, joule, energy = coil_samples(d, self.er, t, pos)
        xdot, loads = np.empty_like(ps), np.zeros((len(t), s.wheel_b.size))
        ke, pe = np.empty(len(t)), np.empty(len(t))
        cs.sample_rates(s, d.wheels, ps, fz, self._generalized(t, x), xdot, loads, ke, pe)
        return {"scm_forces": np.tile(fz, 2), "drag": 2.0 * fx.sum(axis=1)[:, None],
                "joule_power": joule[:, None], "magnetic_energy": energy[:, None],
                "wheel_loads": np.tile(loads, 2), "xdot": xdot, "ke": ke,
                "pe": pe + self._spring_energy(ps)}

    def _heave(self, ps) -> np.ndarray:
        nb = self.sv.n_bogie
        return self._points(ps, np.arange(nb), np.zeros(nb))[:, 1]

    def _wheel_rates(self, ps) -> np.ndarray:
        s = self.d.susp
        return self._points(ps, s.wheel_b, s.wheel_a)[:, 3]

    def heights(self, state) -> np.ndarray:
        """SCM heights (2n, both sides) of a plant state (the run loop's stroke search)."""
        s = self.d.susp
        return np.tile(self._points(state[None], s.scm_b, s.scm_a)[0, 1], 2)
