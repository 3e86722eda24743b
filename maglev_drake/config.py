"""Typed configuration of the vehicle, the coils and the numerics, read from TOML.

Every value is validated on load; a bad one raises :class:`ConfigError`, which names the key
(dotted path), the value and what is allowed. Lengths are in metres, forces in newtons, MMF in
kA-turns, speeds in m/s, times in seconds. Positions follow the paper: x forward along the track,
y lateral (to the right), z DOWN; the body origin is the centre of the plane through the SCM
centre lines.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import numpy as np


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range."""

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"invalid configuration value {key} = {value!r}: {allowed}")


@dataclass(frozen=True)
class VehicleConfig:
    """Rigid car body and its magnets (paper Tables 1 and 2)."""

    mass: float = 2935.0
    inertia: tuple[float, float, float] = (2536.0, 4581.0, 6353.0)
    cg_z: float = -0.118
    scm_x: tuple[float, ...] = (1.35, 0.81, -0.81, -1.35)
    scm_y: float = 1.033
    polarity: tuple[int, ...] = (1, -1, 1, -1)
    gravity: float = 9.81
    touchdown_z: float = 0.095


@dataclass(frozen=True)
class SCMCoilConfig:
    """Superconducting magnet winding as a rectangular filament loop carrying the MMF."""

    length: float = 0.40
    height: float = 0.25


@dataclass(frozen=True)
class GroundCoilConfig:
    """Figure-eight null-flux ground coils on each side wall (single-turn equivalent)."""

    pitch: float = 0.36
    loop_length: float = 0.30
    loop_height: float = 0.20
    loop_separation: float = 0.04
    turns: int = 1
    wire_radius: float = 0.01
    time_constant: float = 0.012
    inductance: float = 0.0
    lateral_gap: float = 0.06
    track_length: float = 200.0

    @property
    def loop_zc(self) -> float:
        """Distance of each loop's centre from the null plane."""
        return 0.5 * (self.loop_height + self.loop_separation)


@dataclass(frozen=True)
class GuideWheelConfig:
    """Compliant guide wheels of the 6-DOF model (body-frame contact points, paper axes)."""

    x: tuple[float, ...] = (1.0, 1.0, -1.0, -1.0)
    y: tuple[float, ...] = (-1.2, 1.2, -1.2, 1.2)
    z: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    lateral_stiffness: float = 2.0e7
    lateral_damping: float = 2.0e4


@dataclass(frozen=True)
class NumericsConfig:
    """Force-table grids, the study grid and the time-domain settings."""

    z_grid_mm: tuple[float, ...] = tuple(float(z) for z in range(0, 101, 2))
    x_points: int = 180
    kernel_step: float = 0.5e-3
    kernel_span: float = 5.0
    speeds: tuple[float, ...] = (13.0, 14.0, 15.0)
    mmfs_kat: tuple[float, ...] = (300.0, 310.0, 320.0)
    harmonics: int = 8
    motional_emf: bool = True
    duration: float = 10.0
    sample_rate: float = 2000.0


@dataclass(frozen=True)
class Config:
    """Everything a model depends on."""

    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    scm: SCMCoilConfig = field(default_factory=SCMCoilConfig)
    ground: GroundCoilConfig = field(default_factory=GroundCoilConfig)
    guide_wheels: GuideWheelConfig = field(default_factory=GuideWheelConfig)
    numerics: NumericsConfig = field(default_factory=NumericsConfig)

    def replace(self, **sections: dict) -> "Config":
        """Copy with some fields changed: ``cfg.replace(ground={"lateral_gap": 0.07})``."""
        data = self.to_dict()
        for name, changes in sections.items():
            if name not in data:
                raise ConfigError(name, changes, f"section must be one of {sorted(data)}")
            data[name] = {**data[name], **changes}
        return from_dict(data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def digest(self, *sections: str) -> str:
        """Stable hash of the named sections (all when none are named)."""
        data = self.to_dict()
        keep = {k: data[k] for k in (sections or data)}
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


_SECTIONS = get_type_hints(Config)


def _coerce(key: str, value: Any, typ: Any) -> Any:
    origin = get_origin(typ)
    if origin is tuple:
        args = get_args(typ)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, "must be a list")
        item = args[0]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, item) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(key, value, f"must be a list of {len(args)} numbers")
        return tuple(_coerce(f"{key}[{i}]", v, t) for i, (v, t) in enumerate(zip(value, args)))
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, value, "must be true or false")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, value, "must be an integer")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, value, "must be a number")
        if not np.isfinite(value):
            raise ConfigError(key, value, "must be finite")
        return float(value)
    raise TypeError(typ)  # pragma: no cover - a dataclass field of an unsupported type


def from_dict(data: dict) -> Config:
    """Build and validate a :class:`Config` from nested dicts (missing keys take defaults)."""
    if not isinstance(data, dict):
        raise ConfigError("<root>", data, "must be a table")
    sections = {}
    for name, value in data.items():
        if name not in _SECTIONS:
            raise ConfigError(name, value, f"unknown section; allowed: {sorted(_SECTIONS)}")
        cls = _SECTIONS[name]
        if not isinstance(value, dict):
            raise ConfigError(name, value, "must be a table")
        hints = get_type_hints(cls)
        kwargs = {}
        for k, v in value.items():
            if k not in hints:
                raise ConfigError(f"{name}.{k}", v, f"unknown key; allowed: {sorted(hints)}")
            kwargs[k] = _coerce(f"{name}.{k}", v, hints[k])
        sections[name] = cls(**kwargs)
    cfg = Config(**sections)
    validate(cfg)
    return cfg


def _positive(key, value):
    if not value > 0:
        raise ConfigError(key, value, "must be > 0")


def validate(cfg: Config) -> None:
    """Check physical plausibility; raise :class:`ConfigError` on the first violation."""
    v, s, g, w, n = cfg.vehicle, cfg.scm, cfg.ground, cfg.guide_wheels, cfg.numerics
    _positive("vehicle.mass", v.mass)
    for i, j in enumerate(v.inertia):
        _positive(f"vehicle.inertia[{i}]", j)
    _positive("vehicle.gravity", v.gravity)
    _positive("vehicle.scm_y", v.scm_y)
    if not 0 < v.touchdown_z < 0.5:
        raise ConfigError("vehicle.touchdown_z", v.touchdown_z, "must be in (0, 0.5) m")
    if not abs(v.cg_z) < 2.0:
        raise ConfigError("vehicle.cg_z", v.cg_z, "must be within (-2, 2) m")
    if len(v.scm_x) < 1:
        raise ConfigError("vehicle.scm_x", v.scm_x, "must list at least one SCM")
    if len(v.polarity) != len(v.scm_x) or any(p not in (1, -1) for p in v.polarity):
        raise ConfigError("vehicle.polarity", v.polarity,
                          f"must be {len(v.scm_x)} entries, each +1 or -1")
    xs = sorted(v.scm_x)
    for key, val in (("scm.length", s.length), ("scm.height", s.height)):
        _positive(key, val)
    gaps = np.diff(xs)
    if len(gaps) and gaps.min() <= s.length:
        raise ConfigError("scm.length", s.length,
                          f"SCMs overlap: must be < the smallest SCM spacing {gaps.min():.3f} m")
    for key in ("pitch", "loop_length", "loop_height", "wire_radius", "time_constant",
                "lateral_gap", "track_length"):
        _positive(f"ground.{key}", getattr(g, key))
    if not g.loop_separation >= 2 * g.wire_radius:
        raise ConfigError("ground.loop_separation", g.loop_separation,
                          f"conductors overlap: must be >= 2 * ground.wire_radius = "
                          f"{2 * g.wire_radius}")
    if g.turns < 1:
        raise ConfigError("ground.turns", g.turns, "must be >= 1")
    if g.loop_length >= g.pitch:
        raise ConfigError("ground.loop_length", g.loop_length,
                          f"adjacent ground coils overlap: must be < ground.pitch = {g.pitch}")
    if g.wire_radius >= 0.25 * min(g.loop_length, g.loop_height):
        raise ConfigError("ground.wire_radius", g.wire_radius,
                          "must be < a quarter of the loop's smaller side")
    if g.inductance < 0:
        raise ConfigError("ground.inductance", g.inductance, "must be >= 0 (0 = Grover formula)")
    if g.lateral_gap > 0.5:
        raise ConfigError("ground.lateral_gap", g.lateral_gap, "must be in (0, 0.5] m")
    if g.track_length <= max(abs(x) for x in v.scm_x) * 2 + g.pitch:
        raise ConfigError("ground.track_length", g.track_length, "must be longer than the vehicle")
    _positive("guide_wheels.lateral_stiffness", w.lateral_stiffness)
    if not w.lateral_damping >= 0:
        raise ConfigError("guide_wheels.lateral_damping", w.lateral_damping, "must be >= 0")
    if not (len(w.x) == len(w.y) == len(w.z) >= 3):
        raise ConfigError("guide_wheels.x", w.x, "x, y, z must have the same length >= 3")
    zg = np.asarray(n.z_grid_mm)
    reach_mm = 1e3 * (g.loop_zc + 0.5 * g.loop_height)
    if len(zg) < 4 or np.any(np.diff(zg) <= 0) or zg[0] != 0:
        raise ConfigError("numerics.z_grid_mm", n.z_grid_mm,
                          "must start at 0 and increase strictly, with at least 4 points")
    if zg[-1] > reach_mm:
        raise ConfigError("numerics.z_grid_mm", n.z_grid_mm,
                          f"must stay within the coil's reach: max <= {reach_mm:.1f} mm "
                          "(bottom edge of the lower loop)")
    if n.x_points < 16:
        raise ConfigError("numerics.x_points", n.x_points, "must be >= 16 per pitch")
    _positive("numerics.kernel_step", n.kernel_step)
    if n.kernel_step > g.pitch / 100:
        raise ConfigError("numerics.kernel_step", n.kernel_step,
                          f"must be <= pitch/100 = {g.pitch / 100:.4f} m")
    need = max(xs) - min(xs) + s.length + g.loop_length
    if n.kernel_span < need:
        raise ConfigError("numerics.kernel_span", n.kernel_span,
                          f"must be >= vehicle length + SCM + loop length = {need:.2f} m")
    for i, sp in enumerate(n.speeds):
        _positive(f"numerics.speeds[{i}]", sp)
    for i, m in enumerate(n.mmfs_kat):
        _positive(f"numerics.mmfs_kat[{i}]", m)
    if not 1 <= n.harmonics < n.x_points // 2:
        raise ConfigError("numerics.harmonics", n.harmonics, f"must be in [1, {n.x_points // 2})")
    _positive("numerics.duration", n.duration)
    _positive("numerics.sample_rate", n.sample_rate)


def reference_path() -> Path:
    """The shipped reference configuration of the paper's CRRC test vehicle."""
    return Path(str(resources.files("maglev_drake") / "data" / "reference.toml"))


def load_config(path: str | Path | None = None) -> Config:
    """Read and validate a TOML file; ``None`` gives the reference vehicle.

    A user file is layered over the reference: keys it leaves out keep their reference values.
    """
    with open(reference_path(), "rb") as f:
        data = tomllib.load(f)
    if path is not None:
        try:
            with open(path, "rb") as f:
                user = tomllib.load(f)
        except FileNotFoundError:
            raise ConfigError("--config", str(path), "file does not exist") from None
        except tomllib.TOMLDecodeError as e:
            raise ConfigError("--config", str(path), f"must be valid TOML ({e})") from None
        for sec, val in user.items():
            if isinstance(val, dict) and isinstance(data.get(sec), dict):
                data[sec] = {**data[sec], **val}
            else:
                data[sec] = val
    return from_dict(data)
