"""The 6-DOF coupled run with both walls (``simulate --model coupled --dof 6``): the diagram of
:mod:`maglev_drake.dynamics.two_side_builder` in :func:`maglev_drake.studies.simulate.simulate`.

The record adds, beside the one-side record's z, pitch, accelerations, per-SCM F_z (now each
wall its own), drag and Joule power: ``y`` (m, to the right), ``roll`` (rad, about +x), ``yaw``
(rad, about +z, paper axes), ``fy_total`` (N, the magnets' lateral force on the body) and, with
guide wheels, ``wheel_load_i`` (N, lateral force of wheel i on the body, paper y). Forces at the
samples come from the numpy model (:func:`maglev_drake.em.two_side_circuit.evaluate`) with the
mesh currents interpolated from the step log by the cubic Hermite of the other states.
"""

from __future__ import annotations

import numpy as np

from maglev_drake.config import Config, ConfigError

# bounds of the initial lateral offsets (CLI --y0-mm, --roll0-mrad, --yaw0-mrad)
Y0_MAX_MM = 20.0
ANGLE0_MAX_MRAD = 20.0


def check_lateral0(cfg: Config, model: str, dof: int, y0_mm, roll0_mrad, yaw0_mrad):
    """(y0 m, roll0 rad, yaw0 rad) or ConfigError naming the option: finite, within
    +-:data:`Y0_MAX_MM` (and below the lateral gap) / +-:data:`ANGLE0_MAX_MRAD`, and nonzero only
    with the coupled 6-DOF model."""
    lim_y = min(Y0_MAX_MM, 0.5e3 * cfg.ground.lateral_gap)
    vals = []
    for key, val, lim, unit in (("--y0-mm", y0_mm, lim_y, "mm"),
                                ("--roll0-mrad", roll0_mrad, ANGLE0_MAX_MRAD, "mrad"),
                                ("--yaw0-mrad", yaw0_mrad, ANGLE0_MAX_MRAD, "mrad")):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val) \
                or abs(val) > lim:
            raise ConfigError(key, val, f"must be a finite offset within +-{lim:g} {unit}")
        if val != 0 and not (model == "coupled" and dof == 6):
            raise ConfigError(key, val, "needs --model coupled --dof 6 (0 otherwise)")
        vals.append(1e-3 * float(val))
    return tuple(vals)


def build_model(cfg: Config, v, mmf_kat, coil_offsets, duration, lateral0, model_cls,
                lateral_offsets=None):
    """The ``simulate._Model`` of the two-side diagram (``model_cls``: simulate's _Model)."""
    from maglev_drake.em.coupled_model import coils_reached
    from maglev_drake.dynamics.two_side_builder import build_two_side_diagram

    n_coils = None if duration is None else coils_reached(cfg, v, duration)
    diagram, handles = build_two_side_diagram(cfg, v, mmf_kat, coil_offsets=coil_offsets,
                                              lateral_offsets=lateral_offsets, n_coils=n_coils)
    coils = handles.coils
    ctx = diagram.CreateDefaultContext()
    ctx.SetContinuousState(np.arange(ctx.num_continuous_states(), dtype=float))
    cidx = coils.GetMyContextFromRoot(ctx).get_continuous_state_vector().CopyToVector()
    assert np.array_equal(cidx, cidx[0] + np.arange(len(cidx)))

    def initialize(context, z0, pitch0):
        handles.initialize(context, z0, pitch0, *lateral0)

    return model_cls(diagram, handles.plant, record=recorder(cfg, coils, int(cidx[0])),
                     initialize=initialize)


def recorder(cfg: Config, coils, coil0: int):
    """``record(t, plant states, t_log, x_log, xd_log) -> (fz (N, 2n), tau (N, 6), extra)``."""
    from maglev_drake.dynamics.two_side_builder import wheel_loads
    from maglev_drake.dynamics.systems.two_side_coil_current_system import generalized_force
    from maglev_drake.dynamics.vehicle import paper_kinematics
    from maglev_drake.em.two_side_circuit import joule_power
    from maglev_drake.studies.step_log import hermite_step

    model = coils.model
    ns = model.n_state

    def record(t, ps, t_log, x_log, xd_log):
        if len(t_log) < 2:
            t_log, x_log, xd_log = (np.concatenate([a, a]) for a in (t_log, x_log, xd_log))
            t_log = t_log + np.array([0.0, 1.0])
        seg = np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, len(t_log) - 2)
        fz = np.empty((len(t), 2 * model.n_scm))
        tau = np.empty((len(t), 6))
        drag, joule, fy = (np.empty(len(t)) for _ in range(3))
        for i in range(len(t)):
            q = seg[i]
            r = (t[i] - t_log[q]) / (t_log[q + 1] - t_log[q])
            i_ka = hermite_step(x_log, xd_log, t_log, q, r)[coil0:coil0 + ns]
            e = coils.evaluate(ps[i], i_ka)
            fz[i] = e.forces[..., 2].ravel()
            tau[i] = generalized_force(e)
            drag[i], fy[i] = e.forces[..., 0].sum(), e.forces[..., 1].sum()
            joule[i] = joule_power(model, i_ka)
        kin = paper_kinematics(ps, 6)
        y = -np.asarray(ps[:, 4], float)
        extra = {"y": y, "roll": np.asarray(kin.roll, float), "yaw": np.asarray(kin.yaw, float),
                 "drag": drag, "joule_power": joule, "fy_total": fy}
        loads = wheel_loads(cfg, ps)
        for k in range(loads.shape[1]):
            extra[f"wheel_load_{k + 1}"] = loads[:, k]
        return fz, tau, extra

    return record


def alignment_offsets(text: str | None, n_coils: int, path=None) -> np.ndarray:
    """A guideway alignment, coil pair j shifted by d_j to the right (both walls together), as
    the (2, n_coils) offsets towards the SCMs: (+d, -d) (the left wall nears its SCMs). d from
    ``--lateral-offsets-mm SIGMA[:SEED]`` (``text``: the draw of ``scenarios.random_offsets``)
    or ``--lateral-offsets FILE.csv`` (``path``: ``scenarios.read_offsets``' format, mm)."""
    from maglev_drake.studies.scenarios import parse_offsets, read_offsets

    key, value = (("--lateral-offsets-mm", text) if path is None
                  else ("--lateral-offsets", str(path)))
    try:
        d = parse_offsets(text, n_coils) if path is None else read_offsets(path, n_coils)
    except ConfigError as e:
        raise ConfigError(key, value, e.allowed) from None
    return np.stack([d, -d])


def lateral_summary(ds) -> dict:
    """Peaks of the lateral motion and the guide-wheel loads of a 6-DOF coupled record:
    ``roll_max_mrad``, ``yaw_max_mrad``, ``y_max_mm`` (max |.|), ``wheel_load_peak_n`` and
    ``wheel_load_mean_n`` per wheel (empty without wheels)."""
    names = sorted(k for k in ds.data_vars if k.startswith("wheel_load_"))
    return {"roll_max_mrad": 1e3 * float(np.abs(ds["roll"]).max()),
            "yaw_max_mrad": 1e3 * float(np.abs(ds["yaw"]).max()),
            "y_max_mm": 1e3 * float(np.abs(ds["y"]).max()),
            "wheel_load_peak_n": [float(np.abs(ds[k]).max()) for k in names],
            "wheel_load_mean_n": [float(ds[k].mean()) for k in names]}
