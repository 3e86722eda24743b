"""A run as a Meshcat animation saved to one self-contained HTML page (``Meshcat.StaticHtml()``).

Scene (Drake's world axes, z up; paper z down and nose-up pitch are mapped by
:mod:`maglev_drake.dynamics.frames`): the car body (a translucent box over the SCM plane), its
eight SCMs at (X_k, -+scm_y, 0) (on a suspended record on their bogies, with the landing wheels:
each bogie slides along the body's z, and pitches where its record says so, both exaggerated
about their means like the body), and the two side walls of figure-eight ground coils (each loop a
thin plate; the null plane, paper z = 0, is at world z = 0). The view rides with the vehicle:
the body stays at x = 0 and the coil line slides backwards by x(t) mod pitch (x = v t), so the
whole 10 s stay in view at full size; the ground coils shown are the ``window`` nearest the
vehicle. Heave and pitch about their mean values are exaggerated by ``scale`` (the mean height
and mean pitch themselves are true), as the page's caption says.

Coil colours: the current of the coil under each plate, red for + and blue for - (upper
loop; the lower loop carries the opposite), white for zero, scaled by the run's largest
|current|. The currents are those of the coupled circuit along the recorded trajectory
(:func:`maglev_drake.em.coil_replay.replay_currents`, coils at the coupled model's positions):
for a coupled run these are its own state to ~1e-4 of the peak; for a table or mean-force run
they are the currents the circuit behind the tables carries on that trajectory (for a suspended
run the replay moves the SCMs with the car body, not their bogies: the colours are then an
approximation to within the bogies' mm of relative travel).

Quiet and closed: Drake's ``Meshcat`` always starts a websocket server (it has no offline
mode) and logs ``Meshcat listening for connections at ...``. :func:`static_page` builds the
scene in a Meshcat bound to the loopback interface only, with Drake's logger at WARNING while
it starts, and drops it as soon as the page is rendered: its destructor stops the server and
closes the port, so the command prints only its own line and leaves no port open
(``tests/test_animation.py``).
"""

from __future__ import annotations

import html
import logging
import os
import tempfile
from pathlib import Path

import numpy as np

from maglev_drake.config import Config

BODY_RGBA = (0.55, 0.62, 0.72, 0.45)
SCM_RGBA = (0.95, 0.75, 0.1, 1.0)


def _coil_colour(u):
    """RGB of a normalised current u in [-1, 1]: blue - white - red."""
    u = float(np.clip(u, -1.0, 1.0))
    w = 1.0 - abs(u)
    return [1.0, w, w] if u >= 0 else [w, w, 1.0]


def coil_currents(cfg: Config, ds):
    """(coil positions (m), currents (A, n_t x n_c)) of one side along the record ``ds``."""
    from maglev_drake.em.coupled_model import coupled_model
    from maglev_drake.em.coil_replay import replay_currents

    m = coupled_model(cfg, float(ds.attrs["mmf_kat"]))
    t = ds.time.values
    x, v0 = _travel(ds)
    return replay_currents(m.par, m.line.x_first, m.cut, m.scm_x, m.scm_current, t, x,
                           ds.z.values, ds.pitch.values, v0)


def _travel(ds):
    """(x(t) (m), speed before t = 0): the record's own ``x`` and ``v`` (a coupled run: a
    speed profile too), else v t at the constant ``v_mps``."""
    if "x" in ds and "v" in ds:
        return ds["x"].values - float(ds["x"].values[0]), float(ds["v"].values[0])
    v = float(ds.attrs["v_mps"])
    return v * ds.time.values, v


def animation_html(cfg: Config, ds, scale: float = 50.0, fps: float = 30.0,
                   window: int = 9) -> str:
    """The page's HTML for a run record ``ds`` (variables z, pitch; attrs v_mps, mmf_kat)."""
    page, (i_max, wheels) = static_page(
        lambda meshcat: _scene(meshcat, cfg, ds, scale, fps, window))
    v, t = float(ds.attrs["v_mps"]), ds.time.values
    speed = (f"profile {_profile_text(ds)} m/s" if "profile_t_s" in ds.attrs else f"v = {v:g} m/s")
    caption = (f"maglev-drake: {html.escape(str(ds.attrs.get('model', '')))} model, "
               f"{speed}, MMF = {float(ds.attrs['mmf_kat']):g} kAt, "
               f"z(0) = {float(ds.attrs.get('z0_mm', np.nan)):g} mm, {t[-1]:.2f} s. "
               f"Heave and pitch about their means exaggerated x{scale:g}; the view rides with "
               f"the vehicle. Ground coils: red +, blue - current (largest |i| = "
               f"{i_max / 1e3:.1f} kA)." + (" Landing wheels: red while loaded." if wheels
                                            else ""))
    div = ('<div id="maglev-caption" style="position:fixed;top:6px;left:6px;z-index:10;'
           'max-width:60%;padding:4px 8px;background:rgba(255,255,255,0.8);'
           f'font:13px sans-serif;color:#111">{caption}</div>')
    return page.replace("<body>", "<body>" + div, 1) if "<body>" in page else div + page


def static_page(build=None) -> tuple[str, object]:
    """(``Meshcat.StaticHtml()``, what ``build`` returned) of the scene ``build(meshcat)``
    draws (None: an empty scene), from a loopback-only Meshcat started without its log line
    and closed before returning."""
    from pydrake.geometry import Meshcat, MeshcatParams

    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)   # pydrake passes the level on to Drake's C++ logger
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    finally:
        drake_log.setLevel(level)
    try:
        value = None if build is None else build(meshcat)
        return meshcat.StaticHtml(), value
    finally:
        del meshcat  # the last reference: the destructor stops the server and closes the port


def _scene(meshcat, cfg: Config, ds, scale: float, fps: float, window: int):
    """Draw the run ``ds`` into ``meshcat`` (see the module docstring); return (the largest
    |coil current| (A), which sets the colour scale; whether landing wheels are drawn)."""
    from pydrake.geometry import MeshcatAnimation

    t = ds.time.values
    fs = (len(t) - 1) / (t[-1] - t[0])
    frames = np.arange(0, len(t), max(1, int(round(fs / fps))))
    coil_x, cur = coil_currents(cfg, ds)
    i_max = float(np.abs(cur).max()) or 1.0
    meshcat.Delete()
    bogies = _add_vehicle(meshcat, cfg, ds, scale)
    slots = _add_track(meshcat, cfg, window)
    wheels = _add_wheels(meshcat, cfg, ds, scale, ds.z.values.mean())
    motion = (_travel(ds)[0], _exaggerated(ds.z.values, scale),
              _exaggerated(ds.pitch.values, scale))
    anim = MeshcatAnimation(frames_per_second=fps)
    for f, n in enumerate(frames):
        for path, loaded in wheels:
            anim.SetProperty(f, f"{path}/<object>", "material.color",
                             [0.9, 0.1, 0.1] if loaded[n] else [0.2, 0.2, 0.2])
        for path, pose in bogies:
            anim.SetTransform(f, path, pose(n))
        _animate_frame(anim, f, n, cfg, motion, coil_x, cur / i_max, slots)
    anim.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    meshcat.SetAnimation(anim)
    meshcat.SetCameraPose([1.2, -4.2, 1.3], [0.0, 0.0, 0.0])
    return i_max, bool(wheels)


def _exaggerated(values, scale):
    """Mean + scale (values - mean) along axis 0."""
    values = np.asarray(values, float)
    return values.mean(axis=0) + scale * (values - values.mean(axis=0))


def _animate_frame(anim, f, n, cfg: Config, motion, coil_x, u, slots):
    """Frame ``f`` (sample ``n``): the vehicle's pose (``motion``: x, shown z and pitch per
    sample) and the coil line sliding under it (colours from the normalised currents ``u``)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from maglev_drake.dynamics.frames import pitch_paper, z_paper

    p = cfg.ground.pitch
    window = (len(slots) - 1) // 2
    x, z_show, pitch_show = (a[n] for a in motion)
    pose = RigidTransform(RollPitchYaw(0.0, pitch_paper(pitch_show), 0.0),
                          [0.0, 0.0, z_paper(z_show)])
    anim.SetTransform(f, "/vehicle", pose)
    # coil nearest x (the vehicle's origin) sits at slot 0: index j, offset coil_x[j] - x
    j = int(np.round((x - coil_x[0]) / p))
    anim.SetTransform(f, "/track", RigidTransform([coil_x[0] + j * p - x, 0.0, 0.0]))
    for s in slots:
        jj = j + s
        un = u[n, jj] if 0 <= jj < u.shape[1] else 0.0
        for side in ("left", "right"):
            base = f"/track/{side}/coil_{s + window}"
            # the mesh's material lives on the <object> node (an animated "color" on the
            # path's own node has no material to act on)
            anim.SetProperty(f, f"{base}/upper/<object>", "material.color", _coil_colour(un))
            anim.SetProperty(f, f"{base}/lower/<object>", "material.color", _coil_colour(-un))


def _add_vehicle(meshcat, cfg: Config, ds, scale: float):
    """The car body and its SCMs, on bogies for a suspended record (``bogie_z``): each bogie a
    frame under ``/vehicle`` at its centre X_b, its slide along the body's z from its
    attachment point (paper d_b = bogie_z - (z - X_b sin(pitch))) and, where the bogies pitch,
    its pitch relative to the body, both about their means exaggerated by ``scale``. Return
    [(bogie path, sample -> pose in the body frame)] ([] for the rigid vehicle)."""
    from pydrake.geometry import Box, Rgba
    from pydrake.math import RigidTransform, RollPitchYaw

    from maglev_drake.dynamics.frames import pitch_paper, z_paper

    veh = cfg.vehicle
    scm_x = np.asarray(veh.scm_x, float)
    length = scm_x.max() - scm_x.min() + cfg.scm.length + 0.4
    meshcat.SetObject("/vehicle/body", Box(length, 2 * veh.scm_y - 0.2, 0.5), Rgba(*BODY_RGBA))
    meshcat.SetTransform("/vehicle/body", RigidTransform([0.0, 0.0, 0.3]))
    parent, centre, poses = ["/vehicle"] * len(scm_x), np.zeros(len(scm_x)), []
    if "bogie_z" in ds:
        from maglev_drake.config import bogie_centres

        xb, th = bogie_centres(cfg), ds.pitch.values[:, None]
        slide = _exaggerated(ds.bogie_z.values - (ds.z.values[:, None] - xb * np.sin(th)), scale)
        rel = (_exaggerated(ds.bogie_pitch.values - th, scale) if "bogie_pitch" in ds
               else np.zeros_like(slide))
        for b, grp in enumerate(cfg.suspension.groups):
            path = f"/vehicle/bogie_{b + 1}"
            for k in grp:
                parent[k - 1], centre[k - 1] = path, xb[b]
            meshcat.SetObject(f"{path}/frame", Box(0.9 * np.ptp(scm_x[[k - 1 for k in grp]])
                                                   + cfg.scm.length, 2 * veh.scm_y, 0.04),
                              Rgba(0.3, 0.3, 0.35, 1.0))
            poses.append((path, lambda n, b=b: RigidTransform(
                RollPitchYaw(0.0, pitch_paper(rel[n, b]), 0.0),
                [xb[b], 0.0, z_paper(slide[n, b])])))
    for side, y in (("left", veh.scm_y), ("right", -veh.scm_y)):  # Drake y = -paper y
        for k, X in enumerate(scm_x):
            path = f"{parent[k]}/scm_{side}_{k + 1}"
            meshcat.SetObject(path, Box(cfg.scm.length, 0.06, cfg.scm.height), Rgba(*SCM_RGBA))
            meshcat.SetTransform(path, RigidTransform([X - centre[k], y, 0.0]))
    return poses


def _add_track(meshcat, cfg: Config, window: int):
    """The two walls of figure-eight coils, ``window`` slots each side of the vehicle; return
    the slot numbers."""
    from pydrake.geometry import Box, Rgba
    from pydrake.math import RigidTransform

    from maglev_drake.dynamics.frames import z_paper

    g = cfg.ground
    wall_y = cfg.vehicle.scm_y + g.lateral_gap
    upper_zc = g.loop_zc  # paper z (down) of the lower loop's centre is +loop_zc
    slots = np.arange(-window, window + 1)
    for side, y in (("left", wall_y), ("right", -wall_y)):
        for s in slots:
            for loop, zc in (("upper", -upper_zc), ("lower", upper_zc)):
                path = f"/track/{side}/coil_{s + window}/{loop}"
                meshcat.SetObject(path, Box(g.loop_length, 0.02, g.loop_height),
                                  Rgba(0.9, 0.9, 0.9, 1.0))
                meshcat.SetTransform(path, RigidTransform([s * g.pitch, y, z_paper(zc)]))
    return slots


def _profile_text(ds) -> str:
    return ",".join(f"{a:g}:{b:g}" for a, b in zip(np.ravel(ds.attrs["profile_t_s"]),
                                                   np.ravel(ds.attrs["profile_v_mps"])))


def _add_wheels(meshcat, cfg: Config, ds, scale: float, z_mean: float):
    """The landing wheels on the body and the running surface they land on (a record with
    ``wheel_force``): [(meshcat path, loaded per sample)], [] otherwise. A wheel's lowest point
    is its contact point on the SCM plane (body z = 0, the model's wheel point); the surface
    sits at the touchdown height as drawn (the heave exaggeration about the mean applied), so a
    level body at the touchdown height just touches it."""
    from pydrake.geometry import Box, Cylinder, Rgba
    from pydrake.math import RigidTransform, RollPitchYaw

    from maglev_drake.dynamics.frames import z_paper

    if "wheel_force" not in ds:
        return []
    td = cfg.vehicle.touchdown_z
    radius = 0.06
    surface = z_mean + scale * (td - z_mean)              # where a touching wheel is drawn
    y_w = cfg.vehicle.scm_y - 0.25
    meshcat.SetObject("/track/surface", Box(2 * 20.0, 2 * y_w + 0.4, 0.02),
                      Rgba(0.5, 0.5, 0.5, 0.6))
    meshcat.SetTransform("/track/surface", RigidTransform([0.0, 0.0, z_paper(surface)]))
    loaded = np.asarray(ds["wheel_force"].values) > 0
    out = []
    parents = _wheel_parents(cfg, ds)
    for i, X in enumerate(cfg.landing_wheels.x):
        for side, y in (("left", y_w), ("right", -y_w)):
            path = f"{parents[i][0]}/wheel_{side}_{i + 1}"
            meshcat.SetObject(path, Cylinder(radius, 0.08), Rgba(0.2, 0.2, 0.2, 1.0))
            meshcat.SetTransform(path, RigidTransform(RollPitchYaw(np.pi / 2, 0.0, 0.0),
                                                      [X - parents[i][1], y, radius]))
            out.append((path, loaded))
    return out


def _wheel_parents(cfg: Config, ds):
    """(parent path, its body abscissa) of each landing wheel: the body, or on a suspended
    record the bogie that carries it
    (:func:`maglev_drake.dynamics.suspended_builder.wheel_bogies`)."""
    if "bogie_z" not in ds:
        return [("/vehicle", 0.0)] * len(cfg.landing_wheels.x)
    from maglev_drake.config import bogie_centres
    from maglev_drake.dynamics.systems.bogie_wheel_system import wheel_bogies

    xb = bogie_centres(cfg)
    return [(f"/vehicle/bogie_{b + 1}", float(xb[b])) for b in wheel_bogies(cfg)]


def write_animation(cfg: Config, ds, path, scale: float = 50.0, fps: float = 30.0) -> int:
    """Write :func:`animation_html` to ``path`` atomically; return its size in bytes."""
    path = Path(path)
    text = animation_html(cfg, ds, scale, fps)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".html.part")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path.stat().st_size
