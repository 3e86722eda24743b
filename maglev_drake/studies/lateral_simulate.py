"""The 6-DOF coupled run with both walls (``simulate --model coupled --dof 6``): its inputs and
its summary. The diagram (:mod:`maglev_drake.dynamics.two_side_builder`) and its record are the
run loop's (:func:`maglev_drake.studies.run_loop.build_two_wall`,
:func:`~maglev_drake.studies.run_loop.two_wall_recorder`).

The record adds, beside the one-side record's z, pitch, accelerations, per-SCM F_z (now each
wall its own), drag and Joule power: ``y`` (m, to the right), ``roll`` (rad, about +x), ``yaw``
(rad, about +z, paper axes), ``fy_total`` (N, the magnets' lateral force on the body) and, with
guide wheels, ``wheel_load_i`` (N, lateral force of wheel i on the body, paper y). Initial
lateral offsets (:func:`check_lateral0`) and the guideway alignment (:func:`alignment_offsets`:
left wall +d, right wall -d towards the SCMs) are its inputs.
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
