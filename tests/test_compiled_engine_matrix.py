"""Engine = Drake over the capability matrix: every combination the declaration
(:data:`maglev_drake.vehicle_model.RULES`) lets ``simulate --engine compiled`` serve, run on
both engines (short runs: 20 steps of 5 ms, the records at every step time) and compared as
tests/test_compiled_engine_suspended.py does (states 1e-9, the rest 1e-9 of its largest
value: the same equations and steps, round-off apart). The 1 s comparisons of each feature are
in tests/test_compiled_engine.py, tests/test_compiled_engine_suspended.py,
tests/test_compiled_two_side.py and tests/test_compiled_two_side_suspended.py; this one shows
that no served combination is left out, the matrix's axes taken from the declaration itself.
"""

import pytest

from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.scenarios import Quench, line_coils, random_offsets
from maglev_drake.studies.simulate import run_vehicle
from maglev_drake.vehicle_model import combinations, describe, scenario_of

from test_compiled_engine_suspended import assert_same_record

CFG = load_config().replace(numerics={"sample_rate": 200.0})
DURATION = 0.1
SERVED = [m for m in combinations(CFG) if m.engine == "compiled" and m.applies("simulate")
          and m.refusal("simulate") is None]


def _id(m):
    return f"{m.body}-{m.dof}-{m.drive}-{scenario_of(m)}"


def _run(m, engine):
    """The combination's run on ``engine`` with real scenario data (the matrix holds
    placeholders): a quench at 20 ms, 1 mm coil offsets (vertical, or lateral on both walls),
    500 N s/m dampers, a profile from rest on the wheels."""
    cfg, scenario = m.cfg.replace(numerics={"sample_rate": 200.0}), scenario_of(m)
    n = line_coils(cfg)[1]
    data = {"quench": {"quench": Quench(2, 0.02, 0.2)},
            "offsets": {"offsets": 1e-3 * random_offsets(1.0, 3, n)},
            "lateral_offsets": {"lateral_offsets": 1e-3 * random_offsets(1.0, 4, n)},
            "damping": {"damping": 500.0}}.get(scenario, {})
    profile, z0 = None, 40.0
    if m.drive == "profile":
        profile, z0 = SpeedProfile.parse("p", f"0:0,{DURATION}:0.5", cfg), None
    vehicle = describe(cfg, m.force, m.dof, v=14.0, profile=profile, engine=engine, **data)
    return run_vehicle(vehicle, 310.0, z0, DURATION)


def test_the_matrix_serves_the_suspended_vehicle_on_the_engine():
    bodies = {m.body for m in SERVED}
    assert bodies == {"rigid", "suspended"} and {m.dof for m in SERVED} == {3, 6}
    assert {m.body for m in SERVED if m.dof == 6} == {"rigid", "suspended"}
    assert {scenario_of(m) for m in SERVED if m.suspended and m.dof == 3} == {
        "none", "quench", "offsets"}
    assert {scenario_of(m) for m in SERVED if m.suspended and m.dof == 6} == {
        "none", "offsets", "lateral_offsets"}


@pytest.mark.slow     # 26 combinations, ~40 s; each feature's 1 s comparison is not slow
@pytest.mark.parametrize("m", SERVED, ids=_id)
def test_engine_equals_drake_for_every_served_combination(m):
    drake, compiled = _run(m, "drake"), _run(m, "compiled")
    assert_same_record(drake, compiled)
    assert compiled.stats["steps"] == drake.stats["steps"] == 20
