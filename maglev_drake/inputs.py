"""Shared checks of every command's inputs, output paths and resource needs, and strict JSON.

The contract of every command (and of the study functions it calls): all inputs and output
paths are checked BEFORE any work; a bad one raises :class:`maglev_drake.config.ConfigError`
(``key`` = the option or dotted config key, the value, what is allowed), which the CLI prints
as one line with exit status 2. A run that starts and then stops early for a physical reason
keeps its data and raises :class:`RunStopped` (exit status 1).

Resource limits are inputs too: a force table, run record or sweep whose estimated memory or
wall time exceeds the budget is refused before it starts, with the estimate in the message.
Budgets: memory :func:`memory_budget` = half this machine's RAM (``MAGLEV_DRAKE_MAX_MEMORY_GB``
overrides), wall time :func:`time_budget` = 24 h (``MAGLEV_DRAKE_MAX_WALL_S`` overrides). The
estimates come from the array sizes the computation allocates and from rates measured on the
2-core reference machine (see each estimator); they are meant to catch the absurd (a 13 GiB
table, a 30-year run), not to predict run times.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from maglev_drake.config import Config, ConfigError, check_mmf, check_speed, speed_limit

__all__ = ["ConfigError", "RunStopped", "check_budget", "check_count", "check_duration",
           "check_lateral_offsets",
           "check_mmf", "check_out_dir", "check_out_file", "check_speed", "check_z0",
           "default_workers", "memory_budget", "speed_limit", "time_budget", "to_json"]

DAY_S = 86400.0


class RunStopped(Exception):
    """A run ended early for a physical reason; the data up to then was kept (exit status 1)."""


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(key, value, "must be a number")
    try:
        return float(value)
    except OverflowError:
        raise ConfigError(key, value, "must be a finite number") from None


def check_z0(key: str, z0_mm: Any, cfg: Config) -> float:
    """An initial height (mm, paper z down) inside the force tables' z grid."""
    z = _number(key, z0_mm)
    lo, hi = cfg.numerics.z_grid_mm[0], cfg.numerics.z_grid_mm[-1]
    if not (math.isfinite(z) and lo <= z <= hi):
        raise ConfigError(key, z0_mm, f"must lie in the force table's range [{lo:g}, {hi:g}] mm "
                                      "(numerics.z_grid_mm)")
    return z


def check_lateral_offsets(key: str, value: Any, offsets, cfg: Config, y0_mm: float = 0.0) -> None:
    """Lateral coil offsets ``offsets`` (m, towards the SCMs) that keep every coil wall at least
    half the lateral gap from the magnets: max |d| + |y0| <= ``ground.lateral_gap`` / 2 (the
    initial sway ``--y0-mm``'s own limit); the two-wall circuit's coupling is built for gaps near
    the nominal one, and a wall past the SCM plane is no guideway. :class:`ConfigError` naming
    ``key`` (as the user gave it, ``value``)."""
    d_mm = 1e3 * float(np.max(np.abs(offsets))) if np.size(offsets) else 0.0
    lim = 0.5e3 * cfg.ground.lateral_gap
    if not d_mm + abs(y0_mm) <= lim:
        raise ConfigError(key, value, f"the largest lateral offset {d_mm:.4g} mm (+ |--y0-mm| "
                          f"{abs(y0_mm):g} mm) must be <= half the lateral gap, {lim:.4g} mm: the "
                          "coil wall would come within half the gap of the magnets",
                          {"ground.lateral_gap": cfg.ground.lateral_gap})


def check_duration(key: str, duration: Any, cfg: Config | None = None) -> float:
    """A simulated time (s): finite and > 0; None gives ``cfg.numerics.duration``."""
    if duration is None and cfg is not None:
        return float(cfg.numerics.duration)
    d = _number(key, duration)
    if not (math.isfinite(d) and d > 0):
        raise ConfigError(key, duration, "must be a finite time > 0 s")
    return d


def default_workers() -> int:
    """Local worker processes of a study when none are asked for (sweep, Monte Carlo,
    bifurcation, design maps and the optimiser): one per core this process may run on."""
    return len(os.sched_getaffinity(0))


def check_count(key: str, n: Any, lo: int, hi: int, what: str = "") -> int:
    """An integer in [lo, hi]."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not lo <= n <= hi:
        raise ConfigError(key, n, f"must be an integer in [{lo}, {hi}]{what}")
    return int(n)


def _writable_dir(key: str, path: str, d: Path, why: str) -> None:
    """Refuse ``path`` unless ``d`` is a folder in which an entry can be created: tried by
    creating (and removing) an empty temporary folder there. ``os.access`` is not enough: it
    says yes to root everywhere, also in /proc or on a read-only file system."""
    if not d.is_dir():
        raise ConfigError(key, path, f"{why}: {d} is not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".maglev-drake-probe-", dir=d))
    except OSError as e:
        raise ConfigError(key, path, f"{why}: nothing can be created in folder {d} "
                                     f"({e.strerror or type(e).__name__})") from None


def check_out_file(key: str, path: Any, suffixes: tuple[str, ...] = (".nc",)) -> Path:
    """An output file path: one of ``suffixes``, not a folder, in an existing writable folder."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ConfigError(key, path, "must be a file path")
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ConfigError(key, str(path), f"must end in {' or '.join(suffixes)}")
    if p.is_dir():
        raise ConfigError(key, str(path), "is a folder: must be a file path")
    if p.exists() and not p.is_file():
        raise ConfigError(key, str(path), "exists and is not a regular file")
    _writable_dir(key, str(path), p.parent if str(p.parent) else Path("."), "cannot be written")
    return p


def check_out_dir(key: str, path: Any) -> Path:
    """An output folder: an existing writable folder, or one that can be created (its nearest
    existing ancestor is a writable folder)."""
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ConfigError(key, path, "must be a folder path")
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise ConfigError(key, str(path), "exists and is not a folder")
        _writable_dir(key, str(path), p, "cannot be written")
        return p
    anc = p.absolute().parent
    while not anc.exists():
        anc = anc.parent
    _writable_dir(key, str(path), anc, "cannot be created")
    return p


def memory_budget() -> float:
    """Bytes a single computation may allocate: ``MAGLEV_DRAKE_MAX_MEMORY_GB`` (GB) or half the
    machine's physical memory."""
    env = os.environ.get("MAGLEV_DRAKE_MAX_MEMORY_GB")
    if env:
        return float(env) * 1e9
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError):  # pragma: no cover - not a POSIX system
        return 4e9


def time_budget() -> float:
    """Estimated wall seconds a single command may take: ``MAGLEV_DRAKE_MAX_WALL_S`` or 24 h."""
    env = os.environ.get("MAGLEV_DRAKE_MAX_WALL_S")
    return float(env) if env else DAY_S


def _fmt_bytes(b: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b / 2**10:.3g} KiB"


def _fmt_time(s: float) -> str:
    for unit, scale in (("years", 365 * DAY_S), ("days", DAY_S), ("h", 3600.0), ("min", 60.0)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s:.3g} s"


def check_budget(key: str, value: Any, what: str, nbytes: float = 0.0,
                 seconds: float = 0.0) -> None:
    """Refuse (:class:`ConfigError` naming ``key``) a computation whose estimate exceeds the
    memory or time budget; the message states the estimate and the budget."""
    mem, wall = memory_budget(), time_budget()
    if not nbytes <= mem:
        raise ConfigError(key, value, f"{what} would need ~{_fmt_bytes(nbytes)} of memory, over "
                          f"the limit {_fmt_bytes(mem)} (half this machine's RAM; "
                          "MAGLEV_DRAKE_MAX_MEMORY_GB sets it)")
    if not seconds <= wall:
        raise ConfigError(key, value, f"{what} would take ~{_fmt_time(seconds)} on this machine, "
                          f"over the limit {_fmt_time(wall)} (MAGLEV_DRAKE_MAX_WALL_S sets it)")


def _finite(obj):
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def to_json(obj, **kwargs) -> str:
    """Strict JSON (``allow_nan=False``): numpy values as Python numbers, and a number that does
    not exist (NaN, inf) as null. Producers put the reason next to it (e.g. ``"reason"``)."""
    return json.dumps(_finite(obj), allow_nan=False, **kwargs)
