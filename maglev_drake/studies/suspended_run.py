"""Time-domain run of the suspended vehicle: its diagram for the run loop and its record.

The diagram is :func:`maglev_drake.dynamics.suspended_builder.build_suspended_coupled_diagram`
(car body on bogies, coupled coil currents, landing wheels under the bogies, drive, quench,
coil offsets). :mod:`maglev_drake.studies.simulate` integrates it as any coupled diagram; the
record comes from the run itself (the run loop's stroke check takes each SCM's height on its
bogie, ``heights``): at every sample the diagram's state (the plant's by the
run's quintic/cubic Hermite interpolant, the coil currents by the cubic Hermite of current and
rate from the step log) is set in a context and the diagram evaluated: its time derivatives
(the exact accelerations), its SCM forces, drag, Joule power, magnetic energy and wheel loads.

Record (paper axes: z down, pitch nose up; Drake z up converted by
:mod:`maglev_drake.dynamics.frames`): besides the rigid run's ``z``, ``pitch`` (the car body's
origin), ``z_ddot``, ``pitch_ddot``, ``fz_scm``, ``drag``, ``joule_power``,
``magnetic_energy`` and the whole run's variables of :mod:`maglev_drake.studies.whole_run`
(``x``, ``v``, ``z_dot``, ``pitch_dot``, ``wheel_force``, ``wheel_power``; with a profile
``propulsion_force``, ``propulsion_power``, ``rolling_force``), per bogie b (dim ``bogie``):

* ``bogie_z`` (m) the bogie centre's height, ``bogie_pitch`` (rad, with
  ``suspension.bogie_pitch``) its pitch theta + psi_b;
* ``spring_deflection`` (m, > 0 compressed) = s_b + d0_b (d0_b = P_b / k: at s_b = 0 the spring
  carries its static load), ``damper_force`` (N, both sides, > 0 resisting compression: it
  pushes the body up) = c s_b', ``suspension_damper_power`` (W, absorbed) = c s_b'^2;

per landing wheel (dim ``wheel``) ``landing_wheel_load`` (N, one side, upward), and for the
energy balance ``kinetic_energy`` (J, body and bogies, the plant's), ``potential_energy`` (J,
gravity) and ``spring_energy`` (J) = sum_b 1/2 k (s_b + d0_b)^2 + 1/2 k_pitch psi_b^2 (6 DOF:
plus 1/2 (2 k_y) u_b^2 + 1/2 k_roll r_b^2 of the lateral joints).

6 DOF between both walls (:func:`build_two_wall_model`, the diagram
:func:`~maglev_drake.dynamics.suspended_builder.build_suspended_two_wall_diagram`): the same
record (:class:`SuspendedRecorder6`) from the car body's floating joint (``z``, ``pitch`` and
their accelerations by the run loop's ``accelerations`` of the body's 12 states), the bogies'
variables as above (``bogie_z`` from the bogie frames), and as the rigid two-wall record ``y``
(m, to the right), ``roll``, ``yaw`` (rad), ``fy_total`` (N) and the guide wheels'
``wheel_load_i`` (N, paper y); no landing wheels (touchdown stops the run, as the rigid 6-DOF
model), no drive.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.landing_wheels import rolling_force, wheel_power
from maglev_drake.dynamics.suspended_builder import (build_suspended_coupled_diagram,
                                                     build_suspended_two_wall_diagram)
from maglev_drake.dynamics.suspended_plant import SuspendedKinematics
from maglev_drake.dynamics.vehicle import paper_kinematics
from maglev_drake.studies.step_log import cubic_hermite


def build_model(cfg: Config, v, mmf_kat, source, coil_offsets, n_coils, x_first, profile,
                duration, model_cls, schedule=None):
    """The run loop's model (``model_cls``: ``run_loop.Model``) of the suspended vehicle:
    diagram, plant, steady start, wheels as a contact and the whole-record recorder
    (``dataset``), the SCM heights on the bogies for the stroke check (``heights``);
    ``schedule`` the LQG's gains (``control.kind = "lqg"``)."""
    diagram, h = build_suspended_coupled_diagram(
        cfg, v, mmf_kat, wheels=True, coil_offsets=coil_offsets, scm_current_source=source,
        n_coils=n_coils, profile=profile, duration=duration, x_first=x_first, schedule=schedule)
    kin = h.kinematics
    return model_cls(diagram, h.plant, initialize=h.initialize, wheels=True,
                     dataset=SuspendedRecorder(cfg, diagram, h, profile),
                     heights=lambda state: np.tile(kin.scm_motion(state)[1], 2))


def build_two_wall_model(cfg: Config, v, mmf_kat, coil_offsets, lateral_offsets, n_coils,
                         lateral0, model_cls, accelerations):
    """The run loop's model of the 6-DOF suspended vehicle between both walls (module
    docstring); ``lateral0`` = (y0 m, roll0, yaw0 rad); ``accelerations(body states, their
    time derivatives) -> (z_ddot, pitch_ddot)`` (paper axes, the run loop's)."""
    diagram, h = build_suspended_two_wall_diagram(cfg, v, mmf_kat, coil_offsets=coil_offsets,
                                                  lateral_offsets=lateral_offsets,
                                                  n_coils=n_coils)
    kin = h.kinematics

    def initialize(context, z0, pitch0):
        h.initialize(context, z0, pitch0, *lateral0)

    return model_cls(diagram, h.plant, initialize=initialize,
                     dataset=SuspendedRecorder6(cfg, diagram, h, accelerations),
                     heights=lambda state: kin.motion(state).pos[..., 2].ravel())


def state_index(diagram, system) -> np.ndarray:
    """Positions of ``system``'s continuous state inside the diagram's state vector."""
    ctx = diagram.CreateDefaultContext()
    ctx.SetContinuousState(np.arange(ctx.num_continuous_states(), dtype=float))
    return system.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector().astype(int)


class SuspendedRecorder:
    """``(t, ps, (t_log, x_log, xd_log)) -> Dataset`` of the module docstring."""

    OUTPUTS = ("scm_forces", "drag", "joule_power", "magnetic_energy", "wheel_loads")

    def __init__(self, cfg: Config, diagram, handles, profile=None):
        self.cfg, self.diagram, self.h, self.profile = cfg, diagram, handles, profile
        self.kin = handles.kinematics
        self.sv = self.kin.sv
        nb = self.sv.n_bogie
        self.centres = SuspendedKinematics(cfg, points=(self.sv.xb, np.arange(nb)))
        self.centres.bind(handles.vehicle)
        self.iz = [j.position_start() for j in handles.vehicle.bogie_z]
        self.ip = [j.position_start() for j in handles.vehicle.bogie_pitch if j is not None]
        self.pidx = state_index(diagram, handles.plant)
        self.wheel_params = handles.wheels.params

    def __call__(self, t, ps, steps) -> xr.Dataset:
        x = self._states(t, ps, steps)
        ev = self._evaluate(t, x)
        ds = self._body(t, ps, ev)
        self._bogies(ds, ps)
        self._wheels_and_drive(ds, t, ps, ev["wheel_loads"])
        return ds

    # -- build the per-sample evaluation ------------------------------------------------
    def _states(self, t, ps, steps):
        """Diagram states at ``t``: the currents by cubic Hermite, the plant's ``ps``."""
        t_log, x_log, xd_log = steps
        if len(t_log) < 2:
            x = np.broadcast_to(x_log[0], (len(t), x_log.shape[1])).copy()
        else:
            x = cubic_hermite(t_log, x_log, xd_log, np.asarray(t, float))
        x[:, self.pidx] = ps
        return x

    def _evaluate(self, t, x) -> dict:
        """Per sample: the plant's time derivative, the exported outputs and the plant's
        kinetic and potential energy (gravity and springs)."""
        d, plant = self.diagram, self.h.plant
        ctx = d.CreateDefaultContext()
        pctx = plant.GetMyContextFromRoot(ctx)
        ports = [d.GetOutputPort(name) for name in self.OUTPUTS]
        out = {name: [] for name in (*self.OUTPUTS, "xdot", "ke", "pe")}
        for ti, xi in zip(t, x):
            ctx.SetTime(float(ti))
            ctx.SetContinuousState(xi)
            out["xdot"].append(d.EvalTimeDerivatives(ctx).CopyToVector()[self.pidx])
            for name, port in zip(self.OUTPUTS, ports):
                out[name].append(port.Eval(ctx))
            out["ke"].append(plant.CalcKineticEnergy(pctx))
            out["pe"].append(plant.CalcPotentialEnergy(pctx))
        return {k: np.asarray(v) for k, v in out.items()}

    # -- record ------------------------------------------------------------------------
    def _pose(self, ps, xdot):
        """Body (z, pitch, z_ddot, pitch_ddot), paper axes, of the planar plant's states."""
        vdot = xdot[:, self.kin.nq:]
        return (z_paper(ps[:, 1]), pitch_paper(ps[:, 2]), z_paper(vdot[:, 1]),
                pitch_paper(vdot[:, 2]))

    def _body(self, t, ps, ev) -> xr.Dataset:
        f = ev["scm_forces"]
        spring = self._spring_energy(ps)
        z, pitch, z_ddot, pitch_ddot = self._pose(ps, ev["xdot"])
        ds = xr.Dataset(
            {"z": ("time", z, {"units": "m", "long_name": "body height, down +"}),
             "pitch": ("time", pitch, {"units": "rad", "long_name": "pitch, nose up +"}),
             "z_ddot": ("time", z_ddot, {"units": "m/s^2"}),
             "pitch_ddot": ("time", pitch_ddot, {"units": "rad/s^2"}),
             "fz_scm": (("time", "scm"), f, {"units": "N", "long_name":
                                             "SCM vertical force, paper sign (levitation < 0)"}),
             "drag": ("time", ev["drag"][:, 0], {"units": "N"}),
             "joule_power": ("time", ev["joule_power"][:, 0], {"units": "W"}),
             "magnetic_energy": ("time", ev["magnetic_energy"][:, 0], {"units": "J"}),
             "kinetic_energy": ("time", ev["ke"], {"units": "J", "long_name": "body and bogies"}),
             "potential_energy": ("time", ev["pe"] - spring,
                                  {"units": "J", "long_name": "gravity"}),
             "spring_energy": ("time", spring, {"units": "J"})},
            coords={"time": ("time", t, {"units": "s"}),
                    "scm": ("scm", np.arange(1, f.shape[1] + 1),
                            {"long_name": "1..n left, n+1..2n right, front to rear"}),
                    "bogie": ("bogie", np.arange(1, self.sv.n_bogie + 1))})
        return ds

    def _spring_energy(self, ps) -> np.ndarray:
        sv = self.sv
        e = 0.5 * sv.k * ((ps[:, self.iz] + sv.d0) ** 2).sum(axis=1)
        if self.ip and sv.k_p > 0:
            e += 0.5 * sv.k_p * (ps[:, self.ip] ** 2).sum(axis=1)
        return e

    def _heave(self, ps) -> np.ndarray:
        """Bogie centre heights (N, n_bogie), paper z down."""
        return np.array([self.centres.scm_motion(p)[1] for p in ps])

    def _bogies(self, ds, ps) -> None:
        sv, nq = self.sv, self.kin.nq
        s, s_dot = ps[:, self.iz], ps[:, [nq + i for i in self.iz]]
        heave = self._heave(ps)
        dims = ("time", "bogie")
        ds["bogie_z"] = (dims, heave, {"units": "m", "long_name": "bogie centre height, down +"})
        if self.ip:
            ds["bogie_pitch"] = (dims, ds["pitch"].values[:, None] + pitch_paper(ps[:, self.ip]),
                                 {"units": "rad", "long_name": "bogie pitch, nose up +"})
        ds["spring_deflection"] = (dims, s + sv.d0, {"units": "m", "long_name":
                                                     "spring deflection, > 0 compressed"})
        ds["damper_force"] = (dims, sv.c * s_dot, {"units": "N", "long_name":
                                                   "damper force on the body, up +, both sides"})
        ds["suspension_damper_power"] = (dims, sv.c * s_dot ** 2,
                                          {"units": "W", "long_name": "absorbed, both sides"})

    def _wheel_rates(self, ps) -> np.ndarray:
        """Deflection rates (N, n_w) of the landing wheels."""
        return np.array([self.h.wheels.deflections(p)[1] for p in ps])

    def _wheels_and_drive(self, ds, t, ps, loads2) -> None:
        nq = self.kin.nq
        n_w = loads2.shape[1] // 2
        loads = loads2[:, :n_w]
        ds["landing_wheel_load"] = (("time", "wheel"), loads,
                                    {"units": "N", "long_name": "landing wheel load, one side"})
        ds.coords["wheel"] = ("wheel", np.arange(1, n_w + 1))
        rates = self._wheel_rates(ps)
        x_dot = ps[:, nq]
        for name, val, unit in (("x", ps[:, 0], "m"), ("v", x_dot, "m/s"),
                                ("z_dot", z_paper(ps[:, nq + 1]), "m/s"),
                                ("pitch_dot", pitch_paper(ps[:, nq + 2]), "rad/s"),
                                ("wheel_force", loads2.sum(axis=1), "N"),
                                ("wheel_power", wheel_power(loads, rates), "W")):
            ds[name] = ("time", val, {"units": unit})
        if self.profile is not None:
            roll = rolling_force(self.wheel_params, loads, x_dot)
            fp = self.cfg.vehicle.mass * self.profile.acceleration(t) - ds["drag"].values - roll
            for name, val, unit in (("rolling_force", roll, "N"), ("propulsion_force", fp, "N"),
                                    ("propulsion_power", fp * x_dot, "W")):
                ds[name] = ("time", val, {"units": unit})


class SuspendedRecorder6(SuspendedRecorder):
    """The record of the 6-DOF suspended run (module docstring)."""

    OUTPUTS = ("scm_forces", "scm_forces_xyz", "drag", "joule_power", "magnetic_energy")

    def __init__(self, cfg: Config, diagram, handles, accelerations):
        self.cfg, self.diagram, self.h, self.profile = cfg, diagram, handles, None
        self.kin, self.sv = handles.kinematics, handles.kinematics.sv
        self.accelerations = accelerations
        self.iz = [j.position_start() for j in handles.vehicle.bogie_z]
        self.ip = [j.position_start() for j in handles.vehicle.bogie_pitch if j is not None]
        self.pidx = state_index(diagram, handles.plant)
        if handles.wheels is not None:
            self.OUTPUTS = self.OUTPUTS + ("wheel_loads",)

    def __call__(self, t, ps, steps) -> xr.Dataset:
        ev = self._evaluate(t, self._states(t, ps, steps))
        ds = self._body(t, ps, ev)
        self._bogies(ds, ps)
        self._lateral(ds, ps, ev)
        return ds

    def _spring_energy(self, ps) -> np.ndarray:
        """The vertical and pitch springs' energy (:class:`SuspendedRecorder`) plus the lateral
        joints' (sway 2 k_y, roll k_roll, rest 0): each bogie's chain is its slider, then the
        lateral joints in :func:`~maglev_drake.dynamics.suspension.lateral_joints` order."""
        from maglev_drake.dynamics.suspension import lateral_joints

        e = super()._spring_energy(ps)
        for m, (_, _, k) in enumerate(lateral_joints(self.cfg)):
            e = e + 0.5 * k * (ps[:, [i + 1 + m for i in self.iz]] ** 2).sum(axis=1)
        return e

    def _pose(self, ps, xdot):
        body, rates = self.kin.body_state(ps), self.kin.body_state(xdot)
        kin = paper_kinematics(body, 6)
        return (np.asarray(kin.z, float), np.asarray(kin.pitch, float),
                *self.accelerations(body, rates, 6, 6))

    def _heave(self, ps) -> np.ndarray:
        return np.array([self.kin.centres(p)[:, 2] for p in ps])

    def _lateral(self, ds, ps, ev) -> None:
        """y, roll, yaw, x, v, the lateral force and the guide wheels' loads."""
        nq = self.kin.nq
        kin = paper_kinematics(self.kin.body_state(ps), 6)
        fy = ev["scm_forces_xyz"].reshape(len(ps), -1, 3)[..., 1].sum(axis=1)
        for name, val, unit in (("y", -ps[:, 4], "m"), ("roll", kin.roll, "rad"),
                                ("yaw", kin.yaw, "rad"), ("fy_total", fy, "N"),
                                ("x", ps[:, 3], "m"), ("v", ps[:, nq + 3], "m/s")):
            ds[name] = ("time", np.asarray(val, float), {"units": unit})
        for k in range(ev["wheel_loads"].shape[1] if "wheel_loads" in ev else 0):
            ds[f"wheel_load_{k + 1}"] = ("time", ev["wheel_loads"][:, k], {"units": "N"})
