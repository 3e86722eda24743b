"""Typed configuration of the vehicle, the coils and the numerics, read from TOML.

Every value is validated on load; a bad one raises :class:`ConfigError`, which names the key
(dotted path), the value and what is allowed (and, for a rule relating two keys, the other).
The shipped ``data/reference.toml`` is the one source of default values: the dataclasses have
none, and :func:`from_dict` fills what a dict leaves out from the reference.

Why hand-written and not pydantic v2 (weighed for issue 11): the coercion below is ~40 lines,
total over every TOML value and strict (no string or bool taken for a number); what is hard is
the physics, rules relating keys (SCM overlap, coil reach, kernel span vs vehicle length, the
speed rule from pitch x sample rate), which pydantic would leave to hand-written
``model_validator``s like these. Meanwhile the rest of the package relies on frozen, hashable,
picklable dataclasses whose ``dataclasses.asdict`` digests key the force-table cache and the
sweep's case files; a switch would add a compiled dependency and re-implement that contract
for one gain, a JSON Schema of the config, which is not needed yet. Lengths are in metres, forces in newtons, MMF in
kA-turns, speeds in m/s, times in seconds. Positions follow the paper: x forward along the track,
y lateral (to the right), z DOWN; the body origin is the centre of the plane through the SCM
centre lines.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import numpy as np


def shorten(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters (a long list or text keeps its two ends)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    keep = (limit - 5) // 2
    return f"{text[:keep]} ... {text[-keep:]}"


class ConfigError(ValueError):
    """A configuration value or command-line input is missing, of the wrong type or out of range.

    ``key`` names the value (a dotted config path or a ``--option``), ``allowed`` says what is
    allowed; ``others`` names the other values a cross-field rule involves, ``{key: value}``.
    """

    def __init__(self, key: str, value: Any, allowed: str, others: dict | None = None):
        self.key, self.value, self.allowed = key, value, allowed
        self.others = dict(others or {})
        with_ = ", ".join(f"{k} = {shorten(v, 40)}" for k, v in self.others.items())
        with_ = f" (with {with_})" if with_ else ""
        super().__init__(f"invalid value {key} = {shorten(value)}{with_}: {allowed}")


@dataclass(frozen=True)
class VehicleConfig:
    """Rigid car body and its magnets (paper Tables 1 and 2)."""

    mass: float
    inertia: tuple[float, float, float]
    cg_z: float
    scm_x: tuple[float, ...]
    scm_y: float
    polarity: tuple[int, ...]
    gravity: float
    touchdown_z: float


@dataclass(frozen=True)
class SCMCoilConfig:
    """Superconducting magnet winding as a rectangular filament loop carrying the MMF."""

    length: float
    height: float


@dataclass(frozen=True)
class GroundCoilConfig:
    """Figure-eight null-flux ground coils on each side wall (single-turn equivalent)."""

    pitch: float
    loop_length: float
    loop_height: float
    loop_separation: float
    turns: int
    wire_radius: float
    time_constant: float
    inductance: float
    lateral_gap: float
    track_length: float
    cross_connected: bool
    endless: bool

    @property
    def loop_zc(self) -> float:
        """Distance of each loop's centre from the null plane."""
        return 0.5 * (self.loop_height + self.loop_separation)


@dataclass(frozen=True)
class GuideWheelConfig:
    """Compliant guide wheels of the 6-DOF model (body-frame contact points, paper axes)."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    z: tuple[float, ...]
    lateral_stiffness: float
    lateral_damping: float
    enabled: bool


@dataclass(frozen=True)
class LandingWheelConfig:
    """Landing wheels of the coupled model: a unilateral compliant contact at
    ``vehicle.touchdown_z`` (:mod:`maglev_drake.dynamics.landing_wheels`), one wheel per body
    abscissa and side."""

    x: tuple[float, ...]
    stiffness: float
    damping: float
    rolling_resistance: float


@dataclass(frozen=True)
class ProfileConfig:
    """A prescribed speed profile v(t) of the coupled model: (t s, v m/s) breakpoints, piecewise
    linear (:mod:`maglev_drake.speed_profile`); empty = the constant speed ``--v``."""

    points: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class NumericsConfig:
    """Force-table grids, the study grid and the time-domain settings."""

    z_grid_mm: tuple[float, ...]
    x_points: int
    kernel_step: float
    kernel_span: float
    speeds: tuple[float, ...]
    mmfs_kat: tuple[float, ...]
    harmonics: int
    motional_emf: bool
    duration: float
    sample_rate: float


@dataclass(frozen=True)
class SuspensionConfig:
    """Optional secondary suspension: bogie frames carrying the SCMs, hung from the car body.

    ``groups`` lists the SCMs (1-based, as ``vehicle.scm_x``) of each bogie; every SCM in
    exactly one group. Per bogie and side (the planar model doubles them): ``bogie_mass`` (kg),
    ``bogie_inertia`` (pitch, about the bogie centre, kg m^2), vertical spring ``k_z`` (N/m)
    and damper ``c_z`` (N s/m) between the bogie centre and the body, ``k_pitch`` (N m/rad,
    0 = none) between bogie and body pitch; ``bogie_pitch`` false locks the bogie's pitch to
    the body's. ``stroke`` (m) bounds the spring's static deflection (a design constraint).
    Lateral (6 DOF only): spring ``k_y`` (N/m) and damper ``c_y`` (N s/m) per bogie and side,
    along the body's y between the bogie centre and the body; roll spring ``k_roll`` (N m/rad)
    and damper ``c_roll`` (N m s/rad) per bogie (both sides' bogie frame as one, not doubled),
    about the body's x through the bogie centre. ``k_y = 0`` locks the bogie's sway to the
    body's and ``k_roll = 0`` its roll (the laterally rigid bogie; its damper is then unused).
    ``vehicle.mass`` and ``vehicle.inertia`` stay the whole vehicle's: the body gets what the
    bogies leave (:mod:`maglev_drake.studies.suspension`). ``enabled = false``: the rigid
    vehicle, every other key ignored.
    """

    enabled: bool
    groups: tuple[tuple[int, ...], ...]
    bogie_mass: float
    bogie_inertia: float
    k_z: float
    c_z: float
    k_pitch: float
    bogie_pitch: bool
    stroke: float
    k_y: float
    c_y: float
    k_roll: float
    c_roll: float


@dataclass(frozen=True)
class ControlConfig:
    """Optional active damping in the loop (:mod:`maglev_drake.dynamics.control_law`).

    ``kind``: ``"skyhook"`` (force on estimated absolute velocities) or ``"lqg"``. ``where``:
    ``"scm"`` (a damper-coil force on every SCM, both sides), ``"bogie"`` (an actuator between
    each bogie and the body, with ``[suspension]``) or ``"auto"`` (``bogie`` on the suspended
    vehicle, else ``scm``). Actuator: ``force_limit`` (N per actuator and side, saturation),
    ``bandwidth_hz`` (first-order lag), ``delay`` (s, transport delay of the electronics).
    Sensors collocated with the actuators: a gap sensor (rms noise ``gap_noise`` m) and an
    accelerometer (``accel_noise`` m/s^2), sampled at ``sample_rate`` Hz (a zero-order hold:
    half a sample of delay). Gains (N s/m per actuator and side): ``sky_gain`` on the absolute
    velocity of the actuator's body point, ``ground_gain`` on the bogie's absolute velocity
    (``bogie`` only). ``sensors``: ``"ideal"`` (the controller reads the plant's true state: the
    noise-free Kalman filter started on it) or ``"simulated"`` (sampled noisy sensors and the
    Kalman filters as Drake systems in time, :mod:`maglev_drake.dynamics.systems.sensor_system`;
    their noise stream seeded by ``seed``). ``enabled = false``: no controller, every other key
    ignored.
    """

    enabled: bool
    kind: str
    where: str
    force_limit: float
    bandwidth_hz: float
    delay: float
    sample_rate: float
    gap_noise: float
    accel_noise: float
    sky_gain: float
    ground_gain: float
    sensors: str
    seed: int


@dataclass(frozen=True)
class Config:
    """Everything a model depends on."""

    vehicle: VehicleConfig
    scm: SCMCoilConfig
    ground: GroundCoilConfig
    guide_wheels: GuideWheelConfig
    numerics: NumericsConfig
    landing_wheels: LandingWheelConfig
    profile: ProfileConfig
    suspension: SuspensionConfig
    control: ControlConfig

    def replace(self, **sections: dict) -> "Config":
        """Copy with some fields changed: ``cfg.replace(ground={"lateral_gap": 0.07})``."""
        data = self.to_dict()
        for name, changes in sections.items():
            if name not in data:
                raise ConfigError(name, changes, f"unknown section; allowed: {sorted(data)}")
            if not isinstance(changes, dict):
                raise ConfigError(name, changes, "must be a table (dict) of the keys to change")
            data[name] = {**data[name], **changes}
        return from_dict(data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def digest(self, *sections: str) -> str:
        """Stable hash of the named sections (all when none are named; a disabled
        ``[suspension]`` or ``[control]``, on which no result depends, is left out, and so are
        ``ground.endless`` when false and ``control.sensors``, ``control.seed`` when ideal, so
        the digests of configurations from before they existed stay as they were)."""
        data = self.to_dict()
        for name in ("suspension", "control"):
            if not getattr(self, name).enabled and not sections:
                data.pop(name)
        if not self.ground.endless:
            data["ground"].pop("endless")
        if "control" in data and self.control.sensors == "ideal":   # the seed changes nothing
            for key in ("sensors", "seed"):
                data["control"].pop(key)
        keep = {k: data[k] for k in (sections or data)}
        return hashlib.sha256(json.dumps(keep, sort_keys=True, allow_nan=False).encode()).hexdigest()[:16]


_SECTIONS = get_type_hints(Config)
MAX_INT = 2**31 - 1      # integers beyond this are refused (numpy index arithmetic stays exact)
MAX_LIST = 10_000        # entries of any list
MMF_MAX_KAT = 10_000.0   # MMF rule: 0 < MMF <= 10 MA-turns (the paper runs 300-320 kAt)
CONFIG_MAX_BYTES = 1_000_000  # a --config file larger than this is refused unread


def _coerce(key: str, value: Any, typ: Any) -> Any:
    """TOML/Python value -> the field's type, or :class:`ConfigError`; total over all values."""
    if get_origin(typ) is tuple:
        args = get_args(typ)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, "must be a list")
        if len(value) > MAX_LIST:
            raise ConfigError(key, value, f"must have at most {MAX_LIST} entries")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(key, value, f"must be a list of {len(args)} numbers")
        return tuple(_coerce(f"{key}[{i}]", v, t) for i, (v, t) in enumerate(zip(value, args)))
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(key, value, "must be a string")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, value, "must be true or false")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, value, "must be an integer")
        if abs(value) > MAX_INT:
            raise ConfigError(key, value, f"must be an integer of magnitude <= {MAX_INT}")
        return value
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, value, "must be a number")
        try:
            out = float(value)
        except OverflowError:
            out = math.inf
        if not math.isfinite(out):
            raise ConfigError(key, value, "must be a finite number")
        return out
    raise TypeError(typ)  # pragma: no cover - a dataclass field of an unsupported type


@functools.lru_cache(maxsize=1)
def _reference_text() -> str:
    return reference_path().read_text(encoding="utf-8")


def reference_dict() -> dict:
    """The shipped reference configuration as nested dicts (a fresh copy): the one source of
    every default value."""
    return tomllib.loads(_reference_text())


def from_dict(data: dict) -> Config:
    """Build and validate a :class:`Config` from nested dicts.

    Keys and sections left out take the values of the shipped reference
    (:func:`reference_dict`), the one source of defaults.
    """
    if not isinstance(data, dict):
        raise ConfigError("<root>", data, "must be a table")
    merged = reference_dict()
    for name, value in data.items():
        if name not in _SECTIONS:
            raise ConfigError(str(name), value, f"unknown section; allowed: {sorted(_SECTIONS)}")
        if not isinstance(value, dict):
            raise ConfigError(name, value, "must be a table")
        hints = get_type_hints(_SECTIONS[name])
        for k in value:
            if k not in hints:
                raise ConfigError(f"{name}.{k}", value[k], f"unknown key; allowed: {sorted(hints)}")
        merged[name] = {**merged[name], **value}
    sections = {}
    for name, cls in _SECTIONS.items():
        hints = get_type_hints(cls)
        sections[name] = cls(**{k: _coerce(f"{name}.{k}", merged[name][k], t)
                                for k, t in hints.items()})
    cfg = Config(**sections)
    validate(cfg)
    return cfg


def _within(key, value, lo, hi, unit="", lo_open=True):
    """``lo < value <= hi`` (``lo <= value`` with ``lo_open=False``)."""
    if not ((lo < value if lo_open else lo <= value) and value <= hi):
        raise ConfigError(key, value, f"must be {'>' if lo_open else '>='} {lo:g} and <= "
                                      f"{hi:g}{' ' + unit if unit else ''}")


def _positive(key, value):
    if not value > 0:
        raise ConfigError(key, value, "must be > 0")


def _bounded(key, value, hi):
    if not abs(value) <= hi:
        raise ConfigError(key, value, f"must be within [-{hi:g}, {hi:g}] m")


def speed_limit(cfg: Config) -> float:
    """The speed rule of every command: 0 < v <= p fs / 4 (m/s).

    At that speed the force's second harmonic 2 v / p (the dominant excitation, paper §5.1)
    reaches the Nyquist frequency fs / 2 of the record sampled at ``numerics.sample_rate``:
    beyond it the record and its spectra alias the excitation. Reference: 180 m/s (648 km/h).
    """
    return cfg.ground.pitch * cfg.numerics.sample_rate / 4


def check_speed(key: str, v: Any, cfg: Config) -> float:
    """A speed (m/s) obeying :func:`speed_limit`, else :class:`ConfigError` naming ``key``."""
    lim = speed_limit(cfg)
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or \
            not (math.isfinite(v) and 0 < v <= lim):
        raise ConfigError(key, v, f"must be a speed > 0 and <= {lim:g} m/s (ground.pitch x "
                                  "numerics.sample_rate / 4: the force's 2nd harmonic 2v/p below "
                                  "the record's Nyquist frequency)")
    return float(v)


def check_mmf(key: str, mmf: Any) -> float:
    """An MMF (kAt) with 0 < MMF <= :data:`MMF_MAX_KAT`, else :class:`ConfigError`."""
    if isinstance(mmf, bool) or not isinstance(mmf, (int, float, np.floating, np.integer)) or \
            not (math.isfinite(mmf) and 0 < mmf <= MMF_MAX_KAT):
        raise ConfigError(key, mmf, f"must be an MMF > 0 and <= {MMF_MAX_KAT:g} kAt")
    return float(mmf)


# Largest skyhook damping c per damper (N s/m): about half the critical damping of the reference
# heave mode per damper (2 m omega / 8 = 9.2e3 at 2 Hz, 2935 kg; the modes reach zeta ~ 0.5-0.9).
# Past ~8e3 the modes near overdamping are no longer followed by the modal analysis (`stability`,
# `modes --model coupled`: measured converging for v 6-60 m/s x MMF 150-1000 kAt up to 6e3), and
# a skyhook beyond critical damping is no design of this vehicle.
DAMPING_MAX = 5e3


def check_damping(key: str, c: Any) -> float:
    """A skyhook damping c (N s/m per SCM position and side): finite, in [0, DAMPING_MAX]."""
    if isinstance(c, bool) or not isinstance(c, (int, float, np.floating, np.integer)) or \
            not (math.isfinite(c) and 0 <= c <= DAMPING_MAX):
        raise ConfigError(key, c, f"must be a damping c in [0, {DAMPING_MAX:g}] N s/m")
    return float(c)


def _distinct(key, values):
    if not values:
        raise ConfigError(key, values, "must list at least one value")
    if len(set(values)) != len(values):
        dup = next(x for x in values if values.count(x) > 1)
        raise ConfigError(key, values, f"must not repeat a value ({dup!r} appears twice)")


def validate(cfg: Config) -> None:
    """Check physical plausibility; raise :class:`ConfigError` on the first violation.

    Each key's own range is checked first, then the rules relating two keys (their errors
    name both). The bounds are generous: they refuse only values no vehicle of this model has.
    """
    _check_vehicle_keys(cfg.vehicle)
    _check_coil_keys(cfg.scm, cfg.ground)
    _check_wheel_and_numerics_keys(cfg.guide_wheels, cfg.numerics)
    _check_vehicle_rules(cfg.vehicle, cfg.scm)
    _check_guideway_rules(cfg)
    _check_numerics_rules(cfg)
    _validate_landing_wheels(cfg)
    if cfg.profile.points:
        check_profile_points("profile.points", cfg.profile.points, cfg)
    _validate_suspension(cfg)
    _validate_control(cfg.control)


def _check_vehicle_keys(v: VehicleConfig) -> None:
    """The [vehicle] keys, each on its own."""
    _within("vehicle.mass", v.mass, 0, 1e6, "kg")
    for i, j in enumerate(v.inertia):
        _within(f"vehicle.inertia[{i}]", j, 0, 1e12, "kg m^2")
    _within("vehicle.gravity", v.gravity, 0, 100, "m/s^2")
    _within("vehicle.scm_y", v.scm_y, 0, 10, "m")
    if not 0 < v.touchdown_z < 0.5:
        raise ConfigError("vehicle.touchdown_z", v.touchdown_z, "must be in (0, 0.5) m")
    if not abs(v.cg_z) < 2.0:
        raise ConfigError("vehicle.cg_z", v.cg_z, "must be within (-2, 2) m")
    if not 1 <= len(v.scm_x) <= 64:
        raise ConfigError("vehicle.scm_x", v.scm_x, "must list 1 to 64 SCMs")
    for i, x in enumerate(v.scm_x):
        _bounded(f"vehicle.scm_x[{i}]", x, 100)
    if any(p not in (1, -1) for p in v.polarity):
        raise ConfigError("vehicle.polarity", v.polarity, "each entry must be +1 or -1")


def _check_coil_keys(s: SCMCoilConfig, g: GroundCoilConfig) -> None:
    """The [scm] and [ground] keys, each on its own."""
    for key, val in (("scm.length", s.length), ("scm.height", s.height)):
        _within(key, val, 0, 10, "m")
    for key, hi in (("pitch", 100), ("loop_length", 100), ("loop_height", 10),
                    ("wire_radius", 1), ("time_constant", 1e3), ("lateral_gap", 0.5),
                    ("track_length", 1e7)):
        _within(f"ground.{key}", getattr(g, key), 0, hi, {"time_constant": "s"}.get(key, "m"))
    _within("ground.loop_separation", g.loop_separation, 0, 10, "m", lo_open=False)
    _within("ground.turns", g.turns, 1, 10_000, lo_open=False)
    _within("ground.inductance", g.inductance, 0, 1e3, "H (0 = Grover formula)", lo_open=False)


def _check_wheel_and_numerics_keys(w: GuideWheelConfig, n: NumericsConfig) -> None:
    """The [guide_wheels] and [numerics] keys, each on its own."""
    _within("guide_wheels.lateral_stiffness", w.lateral_stiffness, 0, 1e12, "N/m")
    _within("guide_wheels.lateral_damping", w.lateral_damping, 0, 1e12, "N s/m", lo_open=False)
    for axis in ("x", "y", "z"):
        for i, c in enumerate(getattr(w, axis)):
            _bounded(f"guide_wheels.{axis}[{i}]", c, 100)
    zg = np.asarray(n.z_grid_mm)
    if not 4 <= len(zg) <= MAX_LIST or np.any(np.diff(zg) <= 0) or zg[0] != 0:
        raise ConfigError("numerics.z_grid_mm", n.z_grid_mm,
                          "must start at 0 and increase strictly, with at least 4 points")
    if n.x_points < 16:  # the table size (x_points, kernel_step, kernel_span, the grids) is
        # bounded by the memory and time budget when the tables are computed (force_tables)
        raise ConfigError("numerics.x_points", n.x_points, "must be >= 16 per pitch")
    _within("numerics.kernel_step", n.kernel_step, 0, 1, "m")
    _positive("numerics.kernel_span", n.kernel_span)
    _within("numerics.sample_rate", n.sample_rate, 0, 1e6, "Hz")
    _within("numerics.duration", n.duration, 0, 1e9, "s")
    _distinct("numerics.speeds", list(n.speeds))
    _distinct("numerics.mmfs_kat", list(n.mmfs_kat))
    for i, m in enumerate(n.mmfs_kat):
        check_mmf(f"numerics.mmfs_kat[{i}]", m)


def _check_vehicle_rules(v: VehicleConfig, s: SCMCoilConfig) -> None:
    """Rules relating vehicle keys: a rigid body's inertia, one polarity per SCM, no overlap."""
    jx, jy, jz = v.inertia
    if not (jx + jy >= jz and jy + jz >= jx and jz + jx >= jy):
        raise ConfigError("vehicle.inertia", v.inertia, "principal moments of a rigid body "
                          "must satisfy the triangle inequality (each <= the sum of the others)")
    if min(v.inertia) < 1e-6 * v.mass:
        raise ConfigError("vehicle.inertia", v.inertia, "each moment must be >= 1e-6 m^2 x "
                          "vehicle.mass (radius of gyration >= 1 mm)", {"vehicle.mass": v.mass})
    if len(v.polarity) != len(v.scm_x):
        raise ConfigError("vehicle.polarity", v.polarity,
                          f"must have one entry per SCM ({len(v.scm_x)})",
                          {"vehicle.scm_x": v.scm_x})
    xs = sorted(v.scm_x)
    gaps = np.diff(xs)
    if len(gaps) and gaps.min() <= s.length:
        raise ConfigError("scm.length", s.length,
                          f"SCMs overlap: must be < the smallest SCM spacing {gaps.min():.3f} m",
                          {"vehicle.scm_x": v.scm_x})


def _check_guideway_rules(cfg: Config) -> None:
    """Rules relating the coil geometry, the track, the vehicle and its guide wheels."""
    v, g, w = cfg.vehicle, cfg.ground, cfg.guide_wheels
    if not 2 * g.loop_zc - g.loop_height >= 2 * g.wire_radius:  # em/inductance.py's test
        raise ConfigError("ground.loop_separation", g.loop_separation,
                          f"conductors overlap: must be >= 2 * ground.wire_radius = "
                          f"{2 * g.wire_radius}", {"ground.wire_radius": g.wire_radius})
    if g.loop_length >= g.pitch:
        raise ConfigError("ground.loop_length", g.loop_length,
                          f"adjacent ground coils overlap: must be < ground.pitch = {g.pitch}",
                          {"ground.pitch": g.pitch})
    if g.wire_radius >= 0.25 * min(g.loop_length, g.loop_height):
        raise ConfigError("ground.wire_radius", g.wire_radius,
                          "must be < a quarter of the loop's smaller side",
                          {"ground.loop_length": g.loop_length,
                           "ground.loop_height": g.loop_height})
    vehicle_len = max(abs(x) for x in v.scm_x) * 2 + g.pitch
    if g.track_length <= vehicle_len:
        raise ConfigError("ground.track_length", g.track_length,
                          f"must be longer than the vehicle (2 max|vehicle.scm_x| + "
                          f"ground.pitch = {vehicle_len:g} m)",
                          {"ground.pitch": g.pitch, "vehicle.scm_x": v.scm_x})
    if not (len(w.x) == len(w.y) == len(w.z) and 3 <= len(w.x) <= 64):
        raise ConfigError("guide_wheels.x", w.x, "x, y, z must have the same length, 3 to 64",
                          {"guide_wheels.y": w.y, "guide_wheels.z": w.z})


def _check_numerics_rules(cfg: Config) -> None:
    """Rules relating the numerics to the coils and the vehicle: grid reach, kernel step and
    span, harmonics, the speed rule."""
    v, s, g, n = cfg.vehicle, cfg.scm, cfg.ground, cfg.numerics
    zg = np.asarray(n.z_grid_mm)
    reach_mm = 1e3 * (g.loop_zc + 0.5 * g.loop_height)
    if zg[-1] > reach_mm:
        raise ConfigError("numerics.z_grid_mm", n.z_grid_mm,
                          f"must stay within the coil's reach: max <= {reach_mm:.1f} mm "
                          "(bottom edge of the lower loop)",
                          {"ground.loop_height": g.loop_height,
                           "ground.loop_separation": g.loop_separation})
    if n.kernel_step > g.pitch / 100:
        raise ConfigError("numerics.kernel_step", n.kernel_step,
                          f"must be <= ground.pitch/100 = {g.pitch / 100:.4g} m",
                          {"ground.pitch": g.pitch})
    need = max(v.scm_x) - min(v.scm_x) + s.length + g.loop_length
    if n.kernel_span < need:
        raise ConfigError("numerics.kernel_span", n.kernel_span,
                          f"must be >= vehicle length + SCM + loop length = {need:.2f} m",
                          {"vehicle.scm_x": v.scm_x, "scm.length": s.length,
                           "ground.loop_length": g.loop_length})
    if not 1 <= n.harmonics < n.x_points // 2:
        raise ConfigError("numerics.harmonics", n.harmonics,
                          f"must be in [1, numerics.x_points // 2 = {n.x_points // 2})",
                          {"numerics.x_points": n.x_points})
    for i, sp in enumerate(n.speeds):
        if not sp > 0:
            raise ConfigError(f"numerics.speeds[{i}]", sp, "must be > 0 m/s")
        check_speed(f"numerics.speeds[{i}]", sp, cfg)


# A speed profile's breakpoints (maglev_drake.speed_profile): at most this many, and segments
# no shorter than the acceleration ramp the profile spreads each corner over (s)
PROFILE_MAX_POINTS = 1000
PROFILE_RAMP_S = 0.02
# Largest profile acceleration, in units of vehicle.gravity. The feed-forward force m a acts on
# the body's x joint, its moment m a cg_z pitches the body; a passenger maglev drives at about
# 0.1 g, rail adhesion stops near 0.3 g. At 1 g the pitch moment about the C.G. (0.118 m) is
# 12 % of the weight times its arm, held by the magnets; the 9000 m/s^2 of issue 28 (900 g)
# threw the body out of the stroke in 12 ms.
PROFILE_ACCEL_MAX_G = 1.0


def check_profile_points(key: str, points, cfg: Config) -> tuple[tuple, tuple]:
    """``(t, v)`` of speed-profile breakpoints ``[(t s, v m/s), ...]``: 2 to
    :data:`PROFILE_MAX_POINTS`, finite, t from 0 s by steps >= :data:`PROFILE_RAMP_S`,
    0 <= v <= :func:`speed_limit`, |dv/dt| <= :data:`PROFILE_ACCEL_MAX_G` g; else :class:`ConfigError` naming ``key``."""
    try:
        pts = [(float(a), float(b)) for a, b in points]
    except (TypeError, ValueError):
        raise ConfigError(key, points, "must be a list of (t s, v m/s) pairs") from None
    if not 2 <= len(pts) <= PROFILE_MAX_POINTS:
        raise ConfigError(key, points, f"must have 2 to {PROFILE_MAX_POINTS} breakpoints")
    t, v = (np.array(c) for c in zip(*pts))
    lim = speed_limit(cfg)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        raise ConfigError(key, points, "must be finite numbers")
    if t[0] != 0 or np.any(np.diff(t) < PROFILE_RAMP_S):
        raise ConfigError(key, points, f"times must start at 0 s and increase by at least "
                                       f"{PROFILE_RAMP_S:g} s")
    if np.any(v < 0) or np.any(v > lim):
        raise ConfigError(key, points, f"speeds must lie in [0, {lim:g}] m/s")
    a_max, a_lim = float(np.max(np.abs(np.diff(v) / np.diff(t)))), \
        PROFILE_ACCEL_MAX_G * cfg.vehicle.gravity
    if a_max > a_lim:
        raise ConfigError(key, points, f"accelerations must be <= {a_lim:.4g} m/s^2 "
                          f"({PROFILE_ACCEL_MAX_G:g} x vehicle.gravity: the propulsion force m a "
                          f"pitches the body; no passenger vehicle drives harder), not "
                          f"{a_max:.4g} m/s^2")
    return tuple(t.tolist()), tuple(v.tolist())

# The coupled model's fixed RK5 step (studies.run_settings.INTEGRATOR) must resolve the wheel
# contact: h |lambda| <= WHEEL_OMEGA_STEP for every root lambda of M s^2 + C s + K of the body
# on all its wheels (heave: M = m, K = 2 n k, C = 2 n c; pitch: M = vehicle.inertia[1],
# K = 2 k sum x^2, C = 2 c sum x^2). RK5's stability region reaches about 3.3 / h on the
# negative real axis (an overdamped tyre, |lambda| ~ C / M) and about 3.4 / h on the imaginary
# axis (the tyre's oscillation, |lambda| = omega): 1 keeps a margin of 3 and the contact
# resolved, not merely stable (issue 28: c = 1e6 N s/m gave h |lambda| = 8 and a 5.8 MN peak).
WHEEL_OMEGA_STEP = 1.0
WHEEL_STEP_S = 0.005


def wheel_step_load(cfg: Config) -> float:
    """h |lambda|_max of the landing-wheel contact (the rule above), dimensionless."""
    lw, veh = cfg.landing_wheels, cfg.vehicle
    x2 = float(np.sum(np.square(lw.x)))
    modes = ((veh.mass, 2 * len(lw.x)), (veh.inertia[1], 2 * x2))
    lam = max((_fastest_root(m, g * lw.damping, g * lw.stiffness) for m, g in modes if g > 0),
              default=0.0)
    return WHEEL_STEP_S * lam


def _fastest_root(m: float, c: float, k: float) -> float:
    """max |lambda| of m s^2 + c s + k = 0 (m > 0; c, k >= 0) in closed form: the overdamped
    (c + sqrt(c^2 - 4 m k)) / (2 m), else sqrt(k / m); inf where a tiny m overflows it (the
    rule then refuses, rather than the eigenvalue solver failing on an infinite matrix)."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        disc = np.float64(c) * c - 4.0 * np.float64(m) * k
        lam = (c + np.sqrt(disc)) / (2.0 * m) if disc >= 0 else np.sqrt(k / np.float64(m))
    return float(lam) if np.isfinite(lam) else math.inf


def _validate_landing_wheels(cfg: Config) -> None:
    lw, veh = cfg.landing_wheels, cfg.vehicle
    if not 1 <= len(lw.x) <= 16:
        raise ConfigError("landing_wheels.x", lw.x, "must list 1 to 16 wheel abscissas")
    end = max(abs(x) for x in veh.scm_x) + 0.5 * cfg.scm.length
    for i, x in enumerate(lw.x):
        if not abs(x) <= end:
            raise ConfigError(f"landing_wheels.x[{i}]", x, f"must lie under the body, within "
                              f"+-{end:g} m (max |vehicle.scm_x| + scm.length / 2)",
                              {"vehicle.scm_x": veh.scm_x, "scm.length": cfg.scm.length})
    _within("landing_wheels.stiffness", lw.stiffness, 0, 1e10, "N/m")
    _within("landing_wheels.damping", lw.damping, 0, 1e8, "N s/m", lo_open=False)
    _within("landing_wheels.rolling_resistance", lw.rolling_resistance, 0, 0.5, "(force / load)",
            lo_open=False)
    if len(lw.x) == 1 and lw.x[0] != 0:
        raise ConfigError("landing_wheels.x", lw.x, "a single wheel set must sit at x = 0 "
                          "(the C.G.'s abscissa), or the body cannot rest on it")
    load = wheel_step_load(cfg)
    if load > WHEEL_OMEGA_STEP:  # named: the damping past critical, else the stiffness
        over = lw.damping > 2 * math.sqrt(lw.stiffness * veh.mass / (2 * len(lw.x)))
        key, other = (("damping", "stiffness") if over else ("stiffness", "damping"))
        raise ConfigError(f"landing_wheels.{key}", getattr(lw, key),
                          f"the wheel contact's fastest root |lambda| = {load / WHEEL_STEP_S:.4g}"
                          f" 1/s times the coupled model's 5 ms RK5 step is {load:.3g}: must be "
                          f"<= {WHEEL_OMEGA_STEP:g} (RK5's stability region; heave and pitch on "
                          "every wheel)", {"vehicle.mass": veh.mass, "landing_wheels.x": lw.x,
                                           f"landing_wheels.{other}": getattr(lw, other)})


def _validate_suspension(cfg: Config) -> None:
    """The [suspension] rules: groups partition the SCMs, the body keeps a positive mass and
    pitch inertia once the bogies are taken out (its rules need the vehicle keys too)."""
    sp, v = cfg.suspension, cfg.vehicle
    n = len(v.scm_x)
    flat = [k for grp in sp.groups for k in grp]
    if not sp.groups or any(not grp for grp in sp.groups) or sorted(flat) != list(range(1, n + 1)):
        raise ConfigError("suspension.groups", sp.groups, f"must list every SCM 1..{n} in "
                          "exactly one non-empty group", {"vehicle.scm_x": v.scm_x})
    _within("suspension.bogie_mass", sp.bogie_mass, 0, 1e6, "kg")
    _within("suspension.bogie_inertia", sp.bogie_inertia, 0, 1e9, "kg m^2")
    _within("suspension.k_z", sp.k_z, 0, 1e12, "N/m")
    _within("suspension.c_z", sp.c_z, 0, 1e9, "N s/m", lo_open=False)
    _within("suspension.k_pitch", sp.k_pitch, 0, 1e12, "N m/rad", lo_open=False)
    _within("suspension.stroke", sp.stroke, 0, 1, "m")
    _within("suspension.k_y", sp.k_y, 0, 1e12, "N/m (0 = sway locked)", lo_open=False)
    _within("suspension.c_y", sp.c_y, 0, 1e9, "N s/m", lo_open=False)
    _within("suspension.k_roll", sp.k_roll, 0, 1e12, "N m/rad (0 = roll locked)", lo_open=False)
    _within("suspension.c_roll", sp.c_roll, 0, 1e9, "N m s/rad", lo_open=False)
    if sp.bogie_pitch and sp.k_pitch == 0 and any(len(grp) < 2 for grp in sp.groups):
        raise ConfigError("suspension.groups", sp.groups, "a bogie free to pitch "
                          "(suspension.bogie_pitch, no suspension.k_pitch) needs >= 2 SCMs",
                          {"suspension.bogie_pitch": sp.bogie_pitch})
    if not sp.enabled:
        return
    m_bogies = 2 * len(sp.groups) * sp.bogie_mass
    if m_bogies >= 0.95 * v.mass:
        raise ConfigError("suspension.bogie_mass", sp.bogie_mass, f"the bogies (2 sides x "
                          f"{len(sp.groups)}) must weigh < 95 % of vehicle.mass = {v.mass:g} kg",
                          {"vehicle.mass": v.mass})
    j_body = body_pitch_inertia(cfg)
    if not j_body > 1e-6 * (v.mass - m_bogies):
        raise ConfigError("suspension.bogie_inertia", sp.bogie_inertia,
                          f"leaves the car body a pitch inertia {j_body:.4g} kg m^2 <= 0: the "
                          "bogies (mass and inertia, at their centres) must carry less than "
                          "vehicle.inertia[1] + vehicle.mass vehicle.cg_z^2 about the origin",
                          {"suspension.bogie_mass": sp.bogie_mass, "vehicle.inertia": v.inertia})


CONTROL_KINDS = ("skyhook", "lqg")
CONTROL_WHERE = ("auto", "scm", "bogie")
CONTROL_SENSORS = ("ideal", "simulated")


def _validate_control(c: ControlConfig) -> None:
    """The [control] keys' own ranges (the combinations a route serves: vehicle_model.RULES)."""
    if c.kind not in CONTROL_KINDS:
        raise ConfigError("control.kind", c.kind, f"must be one of {CONTROL_KINDS}")
    if c.where not in CONTROL_WHERE:
        raise ConfigError("control.where", c.where, f"must be one of {CONTROL_WHERE}")
    _within("control.force_limit", c.force_limit, 0, 1e6, "N")
    _within("control.bandwidth_hz", c.bandwidth_hz, 0, 1e4, "Hz")
    _within("control.delay", c.delay, 0, 0.05, "s", lo_open=False)
    _within("control.sample_rate", c.sample_rate, 10, 1e5, "Hz")
    _within("control.gap_noise", c.gap_noise, 0, 0.01, "m", lo_open=False)
    _within("control.accel_noise", c.accel_noise, 0, 10, "m/s^2", lo_open=False)
    _within("control.sky_gain", c.sky_gain, 0, 2 * DAMPING_MAX, "N s/m", lo_open=False)
    _within("control.ground_gain", c.ground_gain, 0, 2 * DAMPING_MAX, "N s/m", lo_open=False)
    _validate_sensors(c)


def _validate_sensors(c: ControlConfig) -> None:
    """``control.sensors`` and ``control.seed``: the simulated sensors' Kalman filter needs
    both noises > 0 (its gains scale with (accel_noise / gap_noise)^(1/2))."""
    if c.sensors not in CONTROL_SENSORS:
        raise ConfigError("control.sensors", c.sensors, f"must be one of {CONTROL_SENSORS}")
    if isinstance(c.seed, bool) or not isinstance(c.seed, int) or not 0 <= c.seed <= MAX_INT:
        raise ConfigError("control.seed", c.seed, f"must be an integer in [0, {MAX_INT}]")
    if c.sensors == "simulated":
        for key in ("gap_noise", "accel_noise"):
            if not getattr(c, key) > 0:
                raise ConfigError(f"control.{key}", getattr(c, key), "must be > 0 with "
                                  "control.sensors = \"simulated\" (the Kalman filter's gains)")


def bogie_centres(cfg: Config) -> np.ndarray:
    """X of each suspension group's centre (mean of its SCMs' ``vehicle.scm_x``), m."""
    X = np.asarray(cfg.vehicle.scm_x, float)
    return np.array([X[[k - 1 for k in grp]].mean() for grp in cfg.suspension.groups])


def body_pitch_inertia(cfg: Config) -> float:
    """Pitch inertia of the car body about its own C.G. once the bogies (both sides, each at
    its centre X_b in the SCM plane) are taken out of the whole vehicle, kg m^2."""
    v, sp = cfg.vehicle, cfg.suspension
    xb = bogie_centres(cfg)
    mb = 2 * sp.bogie_mass
    m_body = v.mass - mb * len(xb)
    x_c = -mb * xb.sum() / m_body
    c_b = v.mass * v.cg_z / m_body
    about_origin = v.inertia[1] + v.mass * v.cg_z ** 2
    return float(about_origin - m_body * (x_c ** 2 + c_b ** 2)
                 - (2 * sp.bogie_inertia + mb * xb ** 2).sum())


def reference_path() -> Path:
    """The shipped reference configuration of the paper's CRRC test vehicle."""
    return Path(str(resources.files("maglev_drake") / "data" / "reference.toml"))


def read_toml(path: str | Path, key: str = "--config") -> dict:
    """A TOML file's tables, or :class:`ConfigError` (naming ``key``) for anything that is not a
    readable UTF-8 TOML file of at most :data:`CONFIG_MAX_BYTES` bytes."""
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(key, str(path), "is a directory: must be a TOML file")
        if not p.exists() and not p.is_symlink():
            raise ConfigError(key, str(path), "file does not exist")
        os.stat(p)  # a broken symlink or a symlink loop raises here
        if not p.is_file():  # a FIFO or a device would block or never end
            raise ConfigError(key, str(path), "must be a regular TOML file")
        with open(p, "rb") as f:
            raw = f.read(CONFIG_MAX_BYTES + 1)
    except OSError as e:  # a symlink loop, no permission, a name too long, ...
        raise ConfigError(key, str(path), f"cannot be read ({e.strerror or e})") from None
    if len(raw) > CONFIG_MAX_BYTES:
        raise ConfigError(key, str(path), f"must be a TOML file of at most {CONFIG_MAX_BYTES} "
                                          "bytes (a configuration is a few kB)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(key, str(path), f"must be UTF-8 text (byte 0x{raw[e.start]:02x} at "
                                          f"offset {e.start} is not)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(key, str(path), f"must be valid TOML ({e})") from None


def load_config(path: str | Path | None = None) -> Config:
    """Read and validate a TOML file; ``None`` gives the reference vehicle.

    A user file is layered over the reference: keys it leaves out keep their reference values.
    """
    return from_dict({} if path is None else read_toml(path))
