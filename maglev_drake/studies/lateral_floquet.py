"""The five modes of the two-wall Drake model by Floquet analysis; sway, roll, yaw also by free
vibration.

The time-domain checks of the moving-frame lateral modes (:mod:`studies.lateral_stability`), on
the diagram of :mod:`maglev_drake.dynamics.two_side_builder` (both walls' mesh currents as
state, the 6-DOF plant, guide wheels as a force system), integrated by Drake's Simulator with
the fixed-step RK5 of :func:`studies.floquet.fixed_step_config` (N >= 8 steps per coil period).

Period map with index shift (as :mod:`studies.floquet`): after T = p / v the body has advanced
one pitch and every mesh current of coil j is taken by coil j + 1. Reduced state u: the plant's
state (x relative to x0) and the mesh currents (kA) of coils j_lo .. j_hi, [a_L, a_R(, g)].

Mirror symmetry splits the linearisation about the symmetric orbit: with sym(u) the vertical
plant coordinates (pitch, x, z and rates) and (a_L + a_R) / 2, and anti(u) the lateral ones
(roll, yaw, y and rates), (a_L - a_R) / 2 and g, the monodromy is block diagonal. So:

* the orbit by Newton (chord) shooting in the symmetric subspace (``floquet.periodic_orbit`` on
  a map restricted to it), started from the moving-frame coupled trim with the steady currents;
* the lateral monodromy Phi_anti by central differences along the antisymmetric basis only
  (steps of ``floquet.FD_STEP``), its exponents lambda = ln(mu) / T
  (``floquet.exponents``); the three oscillatory ones with the largest real parts are the
  lateral modes, named by their shares (y, b roll, l yaw) one to one;
* with ``vertical`` (:func:`two_wall_modes`, ``modes --dof 6 --model coupled``) also the
  symmetric monodromy Phi_sym about the same orbit, its two oscillatory exponents with the
  largest real parts the heave and pitch modes, named by their shares (heave, l pitch);
* the suspended vehicle (``suspension.enabled``; the diagram of
  :func:`maglev_drake.dynamics.suspended_builder.build_suspended_two_wall_diagram`): the bogie
  sliders (and bogie pitch joints) are symmetric coordinates (the bogies follow the body's
  sway, roll and yaw), so the antisymmetric block keeps the body's roll, yaw and y; the orbit
  starts from the rigid vehicle's coupled trim with every slider at s_b = 0 (the SCMs where
  the rigid body puts them, as :mod:`maglev_drake.studies.suspension_checks`). The bogies'
  sway and roll joints (``suspension.k_y``, ``k_roll`` > 0,
  :mod:`maglev_drake.dynamics.suspended_plant_6dof`) are antisymmetric coordinates: the
  lateral block then holds the bogies' lateral modes too: one oscillatory exponent per
  lateral coordinate is reported (the least damped), named by the shares (y, b roll, l yaw,
  sum |u_b|, b sum |r_b|) as the moving-frame route names them
  (:func:`~maglev_drake.studies.lateral_stability.names_by_shares`); a mode above half the
  coil-passing frequency v / p appears aliased (its frequency modulo v / p). Only the lateral
  modes are named: the symmetric block holds the bogies' modes too and is the 3-DOF suspended
  vehicle's Floquet problem (``modes --dof 3``: a centred orbit carries each wall the one-side
  currents);
* free vibration: from the orbit kicked by ``kick`` (y m, roll rad, yaw rad), the lateral
  coordinates sampled once per period (on the symmetric orbit they are exactly zero, so the
  samples are the free motion) and fitted by the matrix pencil (``free_vibration.matrix_pencil``,
  three channels y, b roll, l yaw sharing 6 poles) after ``skip`` s.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.optimize
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from maglev_drake.config import Config
from maglev_drake.dynamics.frames import pitch_paper, z_paper
from maglev_drake.dynamics.two_side_builder import build_two_side_diagram
from maglev_drake.studies.floquet import (FD_STEP, TRIVIAL, NoLevitation, PeriodMap, exponents,
                                          fixed_step_config, period_window, periodic_orbit)
from maglev_drake.studies.lateral_stability import LATERAL, VERTICAL, names_by_shares

# plant state indices (RpyFloatingJoint: q = [roll, pitch, yaw, x, y, z], v = [w, v])
LATERAL_PLANT = np.array([0, 2, 4, 6, 8, 10])


def plant_blocks(plant):
    """(vertical, lateral, kinds) of a floating body (its six first) and the bogies' joints:
    plant-state indices (positions then rates) with the body's roll, yaw, y and every bogie's
    sway and roll joint (``bogie_<b>_y``, ``bogie_<b>_roll``) antisymmetric, the rest
    symmetric; ``kinds`` the lateral positions' "y" or "roll" after the body's three."""
    nq = plant.num_positions()
    kind = {j.position_start(): j.name().rsplit("_", 1)[1]
            for j in (plant.get_joint(i) for i in plant.GetJointIndices())
            if j.name().startswith("bogie_") and j.name().endswith(("_y", "_roll"))}
    lat = [0, 2, 4] + sorted(kind)
    pos = np.array([k for k in range(nq) if k not in lat])
    lat = np.array(lat)
    return (np.concatenate([pos, nq + pos]), np.concatenate([lat, nq + lat]),
            [kind[k] for k in lat[3:]])


class TwoSidePeriodMap:
    """One-period map with the coil-index shift of the two-wall diagram (module docstring)."""

    def __init__(self, cfg: Config, v: float, mmf_kat: float, x0: float = 0.0):
        from maglev_drake.em.coupled_model import coils_reached

        from maglev_drake.dynamics.suspended_builder import build_suspended_two_wall_diagram

        self.cfg, self.v = cfg, float(v)
        # the line cut after the coils one period from x0 can reach (short state vectors)
        build = (build_suspended_two_wall_diagram if cfg.suspension.enabled
                 else build_two_side_diagram)
        self.diagram, self.handles = build(
            cfg, v, mmf_kat, n_coils=coils_reached(cfg, v, (abs(x0) + cfg.ground.pitch) / v))
        self.n_plant = self.handles.plant.num_multibody_states()
        self.blocks = plant_blocks(self.handles.plant)
        model = self.handles.coils.model
        self.model, self.x0, self.pitch = model, float(x0), model.line.pitch
        self.period = self.pitch / v
        self.steps, sim_config = fixed_step_config(self.period)
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(sim_config, self.simulator)
        self.context = self.simulator.get_mutable_context()
        self.pctx = self.handles.plant.GetMyMutableContextFromRoot(self.context)
        self.cctx = self.handles.coils.GetMyMutableContextFromRoot(self.context)
        # yaw moves the SCMs by mm: one spare coil
        self.j_lo, self.j_hi = period_window(model, model.points[0, :, 0], x0, spare=1)
        self.nc = self.j_hi - self.j_lo + 1
        self.n_mesh = model.mesh.n_mesh
        self.runs = 0

    def __call__(self, u, record=None):
        """S(X(T)) from reduced state u (plant + n_mesh * nc currents)."""
        self.context.SetTime(0.0)
        plant = np.array(u[:self.n_plant], float)
        plant[3] += self.x0
        self.pctx.get_mutable_continuous_state_vector().SetFromVector(plant)
        n = self.model.line.n_coils
        i = np.zeros(self.n_mesh * n)
        cur = np.asarray(u[self.n_plant:]).reshape(self.n_mesh, self.nc)
        for m in range(self.n_mesh):
            i[m * n + self.j_lo:m * n + self.j_hi + 1] = cur[m]
        self.cctx.get_mutable_continuous_state_vector().SetFromVector(i)
        if record is not None:
            self.simulator.set_monitor(lambda ctx: record(
                ctx.get_time(), self.handles.plant.GetPositionsAndVelocities(
                    self.handles.plant.GetMyContextFromRoot(ctx)).copy()))
        self.simulator.Initialize()
        self.simulator.AdvanceTo(self.period)
        if record is not None:
            self.simulator.clear_monitor()
        self.runs += 1
        out = self.handles.plant.GetPositionsAndVelocities(self.pctx).copy()
        out[3] -= self.x0 + self.pitch
        i = self.cctx.get_continuous_state_vector().CopyToVector().reshape(self.n_mesh, n)
        return np.concatenate([out, i[:, self.j_lo + 1:self.j_hi + 2].ravel()])

    def basis(self, part: str):
        """(E, P, steps): reduced state u = u* + E r of the ``"sym"`` or ``"anti"`` subspace,
        its projection r = P u and the finite-difference steps of r."""
        nc, nm, n0 = self.nc, self.n_mesh, self.n_plant
        size = n0 + nm * nc
        plant = self.blocks[0] if part == "sym" else self.blocks[1]
        npl = len(plant)
        blocks = [(1.0, 1.0)] if part == "sym" else [(1.0, -1.0)]
        extra = [] if part == "sym" or nm < 3 else [2]
        n_r = npl + nc * (len(blocks) + len(extra))
        E, P = np.zeros((size, n_r)), np.zeros((n_r, size))
        for k, j in enumerate(plant):
            E[j, k] = P[k, j] = 1.0
        for j in range(nc):
            r = npl + j
            for m, s in enumerate(blocks[0]):
                E[n0 + m * nc + j, r] = s
                P[r, n0 + m * nc + j] = 0.5 * s
            for e, m in enumerate(extra):
                r2 = npl + nc * (1 + e) + j
                E[n0 + m * nc + j, r2] = P[r2, n0 + m * nc + j] = 1.0
        steps = np.concatenate([np.full(npl // 2, FD_STEP[0]), np.full(npl // 2, FD_STEP[1]),
                                np.full(n_r - npl, FD_STEP[2])])
        return E, P, steps


class _SubspaceMap:
    """The period map restricted to a subspace about ``u0`` (for ``floquet.periodic_orbit``)."""

    def __init__(self, pmap: TwoSidePeriodMap, part: str, u0):
        self.pmap, self.u0 = pmap, np.asarray(u0, float)
        self.E, self.P, self.fd_step = pmap.basis(part)
        self.size = self.E.shape[1]
        # x and x_dot in the vertical block (pitch, x, z, bogies..., their rates)
        self.x_index, self.xdot_index = 1, len(pmap.blocks[0]) // 2 + 1

    def __call__(self, r):
        """The map in subspace coordinates about u0: r -> P (map(u0 + E r) - u0)."""
        return self.P @ (self.pmap(self.u0 + self.E @ r) - self.u0)

    monodromy = PeriodMap.monodromy    # central differences along the subspace basis


def symmetric_orbit(cfg: Config, v: float, mmf_kat: float, pmap: TwoSidePeriodMap):
    """Reduced state of the periodic orbit (symmetric), from the moving-frame coupled trim."""
    from maglev_drake.dynamics.vehicle import paper_state
    from maglev_drake.studies.stability import coupled_trim

    suspended = cfg.suspension.enabled
    tr = coupled_trim(cfg.replace(suspension={"enabled": False}) if suspended else cfg, v,
                      mmf_kat)
    if not tr["levitates"]:
        raise NoLevitation(tr.get("reason", "no coupled trim"))
    plant = (pmap.handles.kinematics.plant_state(tr["z_m"], tr["pitch_rad"], x_dot=v)
             if suspended else paper_state(6, tr["z_m"], tr["pitch_rad"], x_dot=v))
    i = pmap.handles.coils.steady_state(tr["z_m"], v, tr["pitch_rad"], pmap.x0)
    n = pmap.model.line.n_coils
    cur = i.reshape(pmap.n_mesh, n)[:, pmap.j_lo:pmap.j_hi + 1].ravel()
    u0 = np.concatenate([plant, cur])
    sub = _SubspaceMap(pmap, "sym", u0)
    r, iterations, residual = periodic_orbit(sub, np.zeros(sub.size))
    return u0 + sub.E @ r, iterations, residual


def _block_modes(pmap: TwoSidePeriodMap, part: str, orbit, names, shape):
    """Modes of one symmetry block: its monodromy about ``orbit``, the ``len(names)``
    oscillatory non-trivial exponents with the largest real parts, named one to one by the
    shares ``shape(eigenvector)`` (paper units, rotations scaled by their lever arms);
    ``names`` a count instead: that many, unnamed, each with its ``shares``."""
    count = names if isinstance(names, int) else len(names)
    sub = _SubspaceMap(pmap, part, orbit)
    _, lam, vec = exponents(sub.monodromy(np.zeros(sub.size)), sub.fd_step, pmap.period)
    osc = [k for k in range(len(lam)) if lam[k].imag > 0 and abs(lam[k]) > TRIVIAL]
    osc = sorted(osc, key=lambda k: -lam[k].real)[:count]
    if len(osc) < count:
        raise RuntimeError(f"found {len(osc)} oscillatory {part} Floquet exponents, "
                           f"need {count}")
    shares = np.abs(np.array([shape(vec[:, k]) for k in osc]))
    if isinstance(names, int):       # named by the caller from the shares
        return [{"f_hz": float(lam[k].imag / (2 * np.pi)), "sigma_per_s": float(lam[k].real),
                 "zeta": float(-lam[k].real / abs(lam[k])), "shares": sh}
                for k, sh in zip(osc, shares)]
    rows, cols = scipy.optimize.linear_sum_assignment(-shares)
    return [{"name": names[c], "f_hz": float(lam[osc[r]].imag / (2 * np.pi)),
             "sigma_per_s": float(lam[osc[r]].real),
             "zeta": float(-lam[osc[r]].real / abs(lam[osc[r]]))} for r, c in zip(rows, cols)]


def _lateral_shares(cfg: Config):
    """Shares (y, b roll, l yaw) of an antisymmetric eigenvector: Drake (roll_d, yaw_d, y_d)
    are (roll, -yaw, -y) in paper axes (frames.py)."""
    scale = np.array([1.0, cfg.vehicle.scm_y, max(abs(x) for x in cfg.vehicle.scm_x)])
    return lambda w: w[[2, 0, 1]] * np.array([-1.0, 1.0, -1.0]) * scale


def _lateral_block(pmap: TwoSidePeriodMap, orbit) -> list:
    """The lateral block's modes: the rigid (or laterally locked) body's three by
    :func:`_block_modes`; with the bogies' sway and roll joints one per lateral coordinate,
    named as the moving-frame route's (:func:`lateral_stability.names_by_shares`)."""
    cfg, kinds = pmap.cfg, pmap.blocks[2]
    if not kinds:
        return _block_modes(pmap, "anti", orbit, LATERAL, _lateral_shares(cfg))
    body = _lateral_shares(cfg)
    b = cfg.vehicle.scm_y
    n_y = kinds.count("y")

    def shares(w):
        a = np.abs(w[3:3 + len(kinds)])
        u = sum(x for x, k in zip(a, kinds) if k == "y")
        return np.concatenate([body(w), [u, b * (a.sum() - u)]])
    modes = _block_modes(pmap, "anti", orbit, 3 + len(kinds), shares)
    names = names_by_shares([m.pop("shares") for m in modes], n_y, len(kinds) - n_y,
                            [m["f_hz"] for m in modes])
    return [{"name": n, **m} for n, m in zip(names, modes)]


def _vertical_shares(cfg: Config):
    """Shares (heave, l pitch) of a symmetric eigenvector (vertical block: pitch, x, z, ...)."""
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    return lambda w: np.array([w[2], lever * w[0]])


def floquet_lateral(cfg: Config, v: float, mmf_kat: float, x0: float = 0.0,
                    vertical: bool = False) -> dict:
    """Lateral Floquet modes: ``modes`` (``name``, ``f_hz``, ``sigma_per_s``, ``zeta``),
    ``orbit`` (reduced state), ``period_map``, ``newton_iterations``, ``period_runs``,
    ``wall_time_s``. ``vertical``: also the heave and pitch modes (the symmetric block's
    monodromy), listed first."""
    t0 = time.perf_counter()
    pmap = TwoSidePeriodMap(cfg, v, mmf_kat, x0)
    orbit, iterations, _ = symmetric_orbit(cfg, v, mmf_kat, pmap)
    modes = _block_modes(pmap, "sym", orbit, VERTICAL, _vertical_shares(cfg)) if vertical else []
    modes += _lateral_block(pmap, orbit)
    return {"modes": modes, "orbit": orbit, "period_map": pmap,
            "newton_iterations": iterations, "period_runs": pmap.runs,
            "wall_time_s": time.perf_counter() - t0}


def two_wall_modes(cfg: Config, v: float, mmf_kat: float) -> dict:
    """The five named modes (heave, pitch, sway, roll, yaw) of the two-wall Drake diagram by
    Floquet analysis: the JSON of ``modes --dof 6 --model coupled``; the suspended vehicle's
    sway, roll and yaw (module docstring). Raises :class:`floquet.NoLevitation` where the
    coupled trim does not levitate."""
    from maglev_drake.studies.stability import _check

    _check(cfg, v, mmf_kat)
    fl = floquet_lateral(cfg, v, mmf_kat, vertical=not cfg.suspension.enabled)
    pmap = fl["period_map"]
    orbit = fl["orbit"]                               # plant state: q[1] pitch, q[5] z
    return {"v_mps": float(v), "mmf_kat": float(mmf_kat), "dof": 6, "levitates": True,
            "model": "coupled, two walls (Floquet, Drake Simulator)",
            "cross_connected": cfg.ground.cross_connected,
            "guide_wheels": cfg.guide_wheels.enabled, "suspended": cfg.suspension.enabled,
            "trim": {"z_m": float(z_paper(orbit[5])), "pitch_rad": float(pitch_paper(orbit[1])),
                     "at_x_m": pmap.x0},
            "modes": fl["modes"], "period_s": pmap.period, "steps_per_period": pmap.steps,
            "newton_iterations": fl["newton_iterations"], "period_runs": fl["period_runs"],
            "wall_time_s": fl["wall_time_s"]}


def free_vibration_lateral(fl: dict, kick=(1e-4, 1e-4, 1e-4), duration: float = 3.0,
                           skip: float = 0.3) -> dict:
    """Free lateral vibration from the Floquet orbit ``fl`` kicked by ``kick`` (y m, roll rad,
    yaw rad, paper axes) and its matrix-pencil fit (module docstring): ``modes``."""
    from maglev_drake.studies.free_vibration import matrix_pencil

    pmap = fl["period_map"]
    cfg = pmap.cfg
    u = np.array(fl["orbit"], float)
    u[4], u[0], u[2] = -kick[0], kick[1], -kick[2]          # Drake y_d, roll_d, yaw_d
    samples = []
    n_per = int(round(duration / pmap.period))
    for _ in range(n_per):
        samples.append(u[LATERAL_PLANT[:3]].copy())
        u = pmap(u)
    s = np.asarray(samples)
    lever = max(abs(x) for x in cfg.vehicle.scm_x)
    y = np.column_stack([-s[:, 2], cfg.vehicle.scm_y * s[:, 0], -lever * s[:, 1]])
    t = pmap.period * np.arange(len(s))
    poles = matrix_pencil(y[t >= skip], 6)
    lam = np.log(poles.astype(complex)) / pmap.period
    lam = sorted((e for e in lam if e.imag > 1e-6), key=lambda e: e.imag)
    return {"modes": [{"f_hz": float(e.imag / (2 * np.pi)), "sigma_per_s": float(e.real),
                       "zeta": float(-e.real / abs(e))} for e in lam],
            "samples": len(s)}
