"""What a vehicle *is*, as data: the one description every route consumes (DESIGN.md §12).

A :class:`VehicleModel` names, for one run or one analysis,

* ``force``: the force model, ``table`` (the paper's per-SCM steady-state force tables),
  ``mean`` (their Fourier mean over a coil period) or ``coupled`` (ground-coil currents as
  state);
* ``body``: ``rigid`` (the car body carries the SCMs) or ``suspended`` (bogies under a car body on
  the ``[suspension]`` springs and dampers), and ``dof``: 3 (x, heave, pitch; guide wheels as
  joints) or 6 (a free body);
* ``walls``: ``one-wall`` (one side's circuit, its vertical forces doubled: left = right, the
  3-DOF routes), ``two-wall`` (left and right walls as their own circuits) or
  ``cross-connected`` (the two walls joined by null-flux cables, ``ground.cross_connected``);
* ``contacts``: the landing wheels (a unilateral contact at ``vehicle.touchdown_z``) and the
  guide wheels (``guide_wheels.enabled``, 6 DOF);
* ``drive``: ``constant`` speed ``v`` or a speed ``profile`` v(t);
* the coil line's scenario: vertical coil ``offsets`` (m, paper z down, one per coil), lateral
  ``lateral_offsets``, a ``quench`` of one SCM pair;
* added ``damping``: ideal skyhook dampers, c (N s/m) per SCM position and side;
* ``control``: active damping in the loop (``[control] enabled``, its ``kind``, actuator
  site and ``sensors``: :mod:`maglev_drake.dynamics.control_law`);
* the ``engine`` that integrates a time-domain run: ``drake`` (the Drake diagram) or
  ``compiled`` (:mod:`maglev_drake.dynamics.compiled_engine`: the same equations and steps on a
  moving coil window), and whether the coil line is ``endless`` (``ground.endless``).

Which combinations a route supports is declared once, in :data:`RULES`: each rule names the
routes it binds, the combinations it refuses, the option that makes the combination (as the
user gave it: a flag or a dotted config key) and the reason. :meth:`VehicleModel.require` applies
them before any work and raises :class:`~maglev_drake.config.ConfigError` with one line; the
capability matrix of the documentation and its test are generated from the same rules
(:func:`capability_matrix`). This module is pure data: no numpy physics, no Drake.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from typing import Callable

from maglev_drake.config import Config, ConfigError

FORCES = ("table", "mean", "coupled")
BODIES = ("rigid", "suspended")
DOFS = (3, 6)
DRIVES = ("constant", "profile")
SCENARIOS = ("none", "quench", "offsets", "damping", "lateral_offsets")
ROUTES = ("simulate", "animate", "sweep", "modes", "stability", "design", "montecarlo")
ENGINES = ("drake", "compiled")

# The option that sets each feature, as the CLI names it (the caller may override a name with
# the spelling the user gave, e.g. ``profile.points`` for a profile from the config).
OPTIONS = {
    "force": "--model", "body": "suspension.enabled", "dof": "--dof",
    "walls": "ground.cross_connected", "guide_wheels": "guide_wheels.enabled",
    "drive": "--profile", "quench": "--quench", "offsets": "--coil-offsets-mm",
    "lateral_offsets": "--lateral-offsets-mm", "damping": "--damping", "engine": "--engine",
    "endless": "ground.endless", "control": "control.enabled", "control_kind": "control.kind",
    "control_site": "control.where", "control_sensors": "control.sensors",
}


# The features each command can express (its flags, or a config key); any other feature of a
# combination must keep its default for the command to apply (the matrix shows "n/a").
TAKES = {
    "simulate": {"force", "body", "dof", "walls", "drive", "quench", "offsets", "damping",
                 "lateral_offsets", "engine", "endless", "control", "control_kind",
                 "control_site", "control_sensors"},
    "animate": {"force", "body", "drive"},
    "sweep": {"force", "body", "engine", "control", "control_kind", "control_site",
              "control_sensors"},
    "modes": {"force", "body", "dof", "walls", "damping", "control", "control_kind",
              "control_site"},
    "stability": {"body", "dof", "walls", "damping", "control", "control_kind", "control_site"},
    "design": {"body", "engine", "control", "control_kind", "control_site", "control_sensors"},
    "montecarlo": {"body", "offsets", "engine", "endless", "control", "control_kind",
                   "control_site", "control_sensors"},
}
DEFAULTS = {"force": "coupled", "body": "rigid", "dof": 3, "walls": "one-wall",
            "guide_wheels": False, "drive": "constant", "quench": False, "offsets": False,
            "lateral_offsets": False, "damping": False, "engine": "drake", "endless": False,
            "control": False, "control_kind": "skyhook", "control_site": "scm",
            "control_sensors": "ideal"}


@dataclass(frozen=True)
class VehicleModel:
    """One vehicle and guideway (module docstring). Build it with :func:`describe`."""

    cfg: Config
    force: str = "coupled"
    dof: int = 3
    v: float | None = None
    profile: object = None          # maglev_drake.speed_profile.SpeedProfile, or None
    quench: object = None           # maglev_drake.studies.scenarios.Quench, or None
    offsets: object = None          # (n_coils,) vertical coil offsets (m, paper z down), or None
    lateral_offsets: object = None  # (n_coils,) lateral coil offsets (m), or None
    damping: float = 0.0
    engine: str = "drake"
    names: dict = field(default_factory=dict, compare=False)  # feature -> (option, value) given

    @property
    def body(self) -> str:
        return "suspended" if self.cfg.suspension.enabled else "rigid"

    @property
    def walls(self) -> str:
        if self.dof == 3:
            return "one-wall"
        return "cross-connected" if self.cfg.ground.cross_connected else "two-wall"

    @property
    def guide_wheels(self) -> bool:
        return self.dof == 6 and bool(self.cfg.guide_wheels.enabled)

    @property
    def landing_wheels(self) -> bool:
        """The coupled model holds its whole stroke and lands on the wheels; the table and mean
        models stop at their force table's range."""
        return self.force == "coupled"

    @property
    def drive(self) -> str:
        return "constant" if self.profile is None else "profile"

    @property
    def suspended(self) -> bool:
        return self.body == "suspended"

    def features(self) -> dict:
        """The feature values the rules read: name -> value."""
        return {"force": self.force, "body": self.body, "dof": self.dof, "walls": self.walls,
                "guide_wheels": self.guide_wheels, "drive": self.drive,
                "quench": self.quench is not None, "offsets": self.offsets is not None,
                "lateral_offsets": self.lateral_offsets is not None,
                "damping": self.damping > 0, "engine": self.engine,
                "endless": bool(self.cfg.ground.endless), **self._control()}

    def _control(self) -> dict:
        c = self.cfg.control
        site = c.where if c.where != "auto" else "bogie" if self.suspended else "scm"
        on = bool(c.enabled)
        return {"control": on, "control_kind": c.kind if on else "skyhook",
                "control_site": site if on else "scm",
                "control_sensors": c.sensors if on else "ideal"}

    def given(self, feature: str) -> tuple[str, object]:
        """(option or config key, value) that set ``feature``, as the user gave them."""
        if feature in self.names:
            return self.names[feature]
        values = {"force": self.force, "body": self.cfg.suspension.enabled, "dof": self.dof,
                  "walls": self.cfg.ground.cross_connected,
                  "guide_wheels": self.cfg.guide_wheels.enabled, "drive": "given",
                  "quench": "given", "offsets": "given", "lateral_offsets": "given",
                  "damping": self.damping, "engine": self.engine,
                  "endless": self.cfg.ground.endless, "control": self.cfg.control.enabled,
                  "control_kind": self.cfg.control.kind, "control_site": self.cfg.control.where,
                  "control_sensors": self.cfg.control.sensors}
        return OPTIONS[feature], values[feature]

    def applies(self, route: str) -> bool:
        """Whether command ``route`` can express this model (:data:`TAKES`)."""
        return all(k in TAKES[route] or k == "guide_wheels" or v == DEFAULTS[k]
                   for k, v in self.features().items())

    def refusal(self, route: str) -> Rule | None:
        """The first rule of :data:`RULES` that refuses this model on ``route``, or None."""
        f = self.features()
        return next((r for r in RULES if route in r.routes and r.when(f)), None)

    def require(self, route: str) -> VehicleModel:
        """Raise :class:`ConfigError` (one line: the option, its value, why) if ``route`` cannot
        serve this model; return the model."""
        if route not in ROUTES:
            raise ValueError(f"route must be one of {ROUTES}, got {route!r}")
        rule = self.refusal(route)
        if rule is not None:
            raise ConfigError(*self.given(rule.feature), f"{rule.why} ({route})")
        return self


@dataclass(frozen=True)
class Rule:
    """One refused combination: on ``routes``, when ``when(features)`` holds, the option of
    ``feature`` is refused for ``why``."""

    routes: tuple
    feature: str
    when: Callable[[dict], bool]
    why: str


TIME = ("simulate", "animate", "sweep", "montecarlo")

RULES: tuple[Rule, ...] = (
    # force models that do not exist on a route
    Rule(("sweep",), "force", lambda f: f["force"] == "mean",
         "must be table or coupled (the sweep's metrics come from the force harmonics)"),
    Rule(("modes",), "force", lambda f: f["force"] == "table",
         "must be mean or coupled (a table has no single equilibrium to linearise)"),
    # the body
    Rule(("modes",), "body",
         lambda f: f["body"] == "suspended" and f["dof"] == 6 and f["force"] != "coupled",
         "the suspended vehicle's 6-DOF modes need --model coupled (two-wall Floquet); "
         "or use --dof 3"),
    # the drive
    Rule(TIME, "drive", lambda f: f["drive"] == "profile" and f["force"] != "coupled",
         "needs --model coupled (the table and mean models are built per constant speed)"),
    Rule(TIME, "drive", lambda f: f["drive"] == "profile" and f["dof"] == 6,
         "needs --dof 3 (the 6-DOF coupled model has no landing wheels)"),
    # the suspended vehicle in time (after the drive, before the scenario: the commands'
    # order of checks)
    Rule(TIME, "force", lambda f: f["body"] == "suspended" and f["force"] != "coupled",
         "must be coupled for the suspended vehicle (suspension.enabled: its SCMs ride on the "
         "bogies)"),
    Rule(TIME, "damping", lambda f: f["body"] == "suspended" and f["damping"],
         "skyhook dampers act on the rigid body's SCMs; the suspended vehicle "
         "(suspension.enabled) has its own, suspension.c_z"),
    # the coil line's scenario
    Rule(TIME, "quench", lambda f: f["quench"] and f["force"] != "coupled",
         "needs --model coupled (SCM currents as input)"),
    Rule(TIME, "quench", lambda f: f["quench"] and f["dof"] == 6,
         "needs --dof 3 (the two-wall model takes no quench)"),
    Rule(TIME, "offsets", lambda f: f["offsets"] and f["force"] == "mean",
         "needs --model coupled or table"),
    Rule(TIME, "lateral_offsets",
         lambda f: f["lateral_offsets"] and not (f["force"] == "coupled" and f["dof"] == 6),
         "needs --model coupled --dof 6"),
    Rule(TIME + ("modes",), "damping", lambda f: f["damping"] and f["force"] != "coupled",
         "skyhook dampers exist in the coupled model only"),
    Rule(TIME + ("modes", "stability"), "damping", lambda f: f["damping"] and f["dof"] == 6,
         "needs --dof 3 (the two-wall model takes no dampers)"),
    # the compiled engine: the coupled vehicle, rigid or suspended, in 3 and 6 DOF
    # (dynamics/compiled_engine.py, compiled_suspended.py, compiled_two_side.py,
    # compiled_two_side_suspended.py)
    Rule(("simulate", "sweep"), "engine",
         lambda f: f["engine"] == "compiled" and f["force"] != "coupled",
         "compiled runs the coupled model; use --engine drake for the table and mean models"),
    Rule(TIME, "endless", lambda f: f["endless"] and f["engine"] != "compiled",
         "needs --engine compiled (the Drake diagram holds every coil of the line as state)"),
    Rule(("modes",), "damping", lambda f: f["damping"] and f["body"] == "suspended",
         "the suspended vehicle's Floquet modes take no skyhook dampers (stability does)"),
    # active damping in the loop (dynamics/control_law.py): stability and simulate
    Rule(("stability", "simulate", "modes"), "control", lambda f: f["control"] and f["dof"] == 6,
         "the controller acts on the 3-DOF vehicle; use --dof 3"),
    Rule(("modes",), "control", lambda f: f["control"] and f["force"] != "coupled",
         "the controller's Floquet modes need --model coupled"),
    Rule(ROUTES, "control_site",
         lambda f: f["control"] and f["control_site"] == "bogie" and f["body"] == "rigid",
         "a bogie actuator needs suspension.enabled = true; use control.where = \"scm\""),
    Rule(TIME, "control", lambda f: f["control"] and f["force"] != "coupled",
         "the controller runs in the coupled model only; use --model coupled"),
    Rule(TIME + ("modes",), "control_site",
         lambda f: f["control"] and f["body"] == "suspended" and f["control_site"] == "scm",
         "the suspended Drake diagram has its actuators at the bogies; use control.where = "
         "\"bogie\" (or \"auto\")"),
    Rule(TIME + ("design",), "control_sensors",
         lambda f: (f["control"] and f["control_sensors"] == "simulated"
                    and f["engine"] == "compiled"),
         "simulated sensors are Drake systems (sampled, seeded noise); use --engine drake or "
         "control.sensors = \"ideal\""),
)


def describe(cfg: Config, force: str = "coupled", dof: int = 3, *, v=None, profile=None,
             quench=None, offsets=None, lateral_offsets=None, damping: float = 0.0,
             engine: str = "drake", names: dict | None = None) -> VehicleModel:
    """The :class:`VehicleModel` of ``cfg`` and a route's options; ``names`` maps a feature
    to the (option, value) the user gave (e.g. ``{"drive": ("profile.points", pts)}``). Checks the feature
    values themselves (not the combination: :meth:`VehicleModel.require`)."""
    names = dict(names or {})
    if force not in FORCES:
        raise ConfigError(names.get("force", (OPTIONS["force"],))[0], force,
                          f"must be one of {FORCES}")
    if dof not in DOFS:
        raise ConfigError(names.get("dof", (OPTIONS["dof"],))[0], dof, f"must be one of {DOFS}")
    if engine not in ENGINES:
        raise ConfigError(names.get("engine", (OPTIONS["engine"],))[0], engine,
                          f"must be one of {ENGINES}")
    return VehicleModel(cfg, force, int(dof), v, profile, quench, offsets, lateral_offsets,
                        float(damping), engine, names)


# --- the capability matrix (the docs page and the test are generated from RULES) ----------

def combinations(cfg: Config):
    """Every combination of the matrix's axes as a :class:`VehicleModel` with placeholder
    scenario data (``True`` stands for an offsets array or a quench): force x body x dof x
    walls (6 DOF) x drive x scenario x engine (the coupled model's two)."""
    for force, body, dof, drive, scenario in itertools.product(FORCES, BODIES, DOFS, DRIVES,
                                                                SCENARIOS):
        for cross, engine in itertools.product((False,) if dof == 3 else (False, True),
                                               ENGINES if force == "coupled" else ENGINES[:1]):
            c = replace(cfg, suspension=replace(cfg.suspension, enabled=body == "suspended"),
                        ground=replace(cfg.ground, cross_connected=cross))
            yield VehicleModel(
                c, force, dof, profile=True if drive == "profile" else None,
                quench=True if scenario == "quench" else None,
                offsets=True if scenario == "offsets" else None,
                lateral_offsets=True if scenario == "lateral_offsets" else None,
                damping=500.0 if scenario == "damping" else 0.0, engine=engine)


def scenario_of(m: VehicleModel) -> str:
    """The matrix's scenario axis value of a :func:`combinations` model."""
    f = m.features()
    return next((s for s in SCENARIOS[1:] if f[s]), "none")


def capability_matrix(cfg: Config) -> list[dict]:
    """One row per combination: its axes, and per route ``"yes"``, ``"n/a"`` (the command
    cannot express it) or the refusal's option and reason."""
    rows = []
    for m in combinations(cfg):
        row = {"force": m.force, "body": m.body, "dof": m.dof, "walls": m.walls,
               "drive": m.drive, "scenario": scenario_of(m), "engine": m.engine}
        for route in ROUTES:
            rule = m.refusal(route)
            row[route] = ("n/a" if not m.applies(route) else "yes" if rule is None
                          else f"{m.given(rule.feature)[0]}: {rule.why}")
        rows.append(row)
    return rows
