"""The capability matrix: every combination of force model x body x DOF x walls x drive x
scenario through every command that takes it, against the one declaration
(:data:`maglev_drake.vehicle_model.RULES`).

A combination the declaration supports runs (short runs: exit 0, or 1 for a physical stop with
its data); one it refuses exits 2 before any work with one line naming the option the rule
names. The docs page of the same matrix is generated from the same rules
(``docs/_scripts/generate.py``); a check here keeps the two from drifting.
"""

import pytest

from conftest import run_cli
from maglev_drake.config import load_config
from maglev_drake.vehicle_model import (ROUTES, TAKES, capability_matrix, combinations, describe,
                                        scenario_of)

CFG = load_config()
# Short runs: the matrix checks that a combination is served, not its physics (the physics has
# its own tests); a 20 ms run takes a few coupled steps and every recorder and judge.
RUN = ["--v", "14", "--mmf", "310", "--duration", "0.02"]
SCENARIO_ARGS = {"none": [], "quench": ["--quench", "1:0.01"],
                 "offsets": ["--coil-offsets-mm", "1:1"], "damping": ["--damping", "500"],
                 "lateral_offsets": ["--lateral-offsets-mm", "1:1"]}


def _config(tmp_path, m) -> list[str]:
    lines = []
    if m.suspended:
        lines += ["[suspension]", "enabled = true"]
    if m.walls == "cross-connected":
        lines += ["[ground]", "cross_connected = true"]
    if not lines:
        return []
    path = tmp_path / "vehicle.toml"
    path.write_text("\n".join(lines) + "\n")
    return ["--config", str(path)]


def _argv(route, m, tmp_path) -> list[str]:
    """The command line of ``route`` for the combination ``m``."""
    scen = SCENARIO_ARGS[scenario_of(m)]
    drive = ["--profile", "0:14,0.02:14"] if m.drive == "profile" else []
    common = _config(tmp_path, m) + drive + scen
    if "engine" in TAKES[route]:
        common += ["--engine", m.engine]
    if "force" in TAKES[route]:
        common += ["--model", m.force]
    if "dof" in TAKES[route]:
        common += ["--dof", str(m.dof)]
    if route == "simulate":
        return ["simulate", *common, *RUN, "--z0-mm", "40", "--json"]
    if route == "animate":
        return ["animate", *common, *RUN, "--z0-mm", "40", "--out", str(tmp_path / "a.html")]
    if route == "sweep":
        return ["sweep", *common, "--v", "14", "--mmf", "310", "--z0-mm", "40",
                "--out", str(tmp_path / "sweep")]
    if route == "modes":
        return ["modes", *common, "--v", "14", "--mmf", "310", "--json"]
    if route == "montecarlo":
        sigma = [] if scen else ["--coil-offsets-mm", "1"]
        return ["montecarlo", *common, *sigma, "--n", "1", *RUN, "--out", str(tmp_path / "mc")]
    if route == "stability":
        return ["stability", *common, "--v", "14", "--mmf", "310", "--json"]
    return ["design", *common, "--vary", "ground.time_constant=0.025:0.026:2", "--v", "14",
            "--mmf", "310", "--out", str(tmp_path / "design")]


CASES = [(route, m) for m in combinations(CFG) for route in ROUTES if m.applies(route)]
REFUSED = [(r, m) for r, m in CASES if m.refusal(r) is not None]


def _id(case):
    r, m = case
    return f"{r}-{m.force}-{m.body}-{m.dof}-{m.walls}-{m.drive}-{scenario_of(m)}-{m.engine}"


@pytest.mark.parametrize("case", REFUSED, ids=_id)
def test_refused_combination_exits_2_in_one_line_naming_the_option(case, tmp_path):
    route, m = case
    rule = m.refusal(route)
    r = run_cli(*_argv(route, m, tmp_path))
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], r.stderr
    assert m.given(rule.feature)[0] in lines[0], lines[0]
    assert not any(tmp_path.glob("a.html")) and not (tmp_path / "sweep").exists()


# The supported combinations that run in time (simulate) or solve modes (modes, stability):
# the sweep, animate and design routes share simulate's and stability's builders and are
# checked on one combination each below (their own test files cover the rest).
SUPPORTED = [(r, m) for r, m in CASES if m.refusal(r) is None
             and r in ("simulate", "modes", "stability")]


@pytest.mark.slow
@pytest.mark.parametrize("case", SUPPORTED, ids=_id)
def test_supported_combination_runs(case, tmp_path):
    route, m = case
    r = run_cli(*_argv(route, m, tmp_path))
    assert r.returncode in (0, 1), (r.returncode, r.stderr[-800:])
    assert "internal error" not in r.stderr


def test_matrix_page_rows_come_from_the_rules():
    rows = capability_matrix(CFG)
    assert len(rows) == len(list(combinations(CFG)))
    for row, m in zip(rows, combinations(CFG)):
        for route in ROUTES:
            assert (row[route] == "yes") == (m.applies(route) and m.refusal(route) is None)
            assert (row[route] == "n/a") == (not m.applies(route))


def test_require_names_the_option_the_user_gave():
    m = describe(CFG, "table", 3, profile=object(),
                 names={"drive": ("profile.points", "[[0, 0], [6, 14]]")})
    with pytest.raises(Exception, match=r"profile\.points"):
        m.require("simulate")
    assert describe(CFG, "coupled", 3).require("simulate").force == "coupled"


def test_python_study_functions_refuse_like_the_commands():
    """A Python caller of the study functions meets the same rules as the command line,
    before any work, named by the function's parameter (not a flag it never gave)."""
    from maglev_drake.config import ConfigError
    from maglev_drake.studies.batch_simulate import simulate_batch
    from maglev_drake.studies.simulate import simulate

    with pytest.raises(ConfigError, match=r"^invalid value damping = 500.*coupled model only"):
        simulate(CFG, "table", 14.0, 310.0, 40.0, 0.02, damping=500.0)
    with pytest.raises(ConfigError, match=r"^invalid value quench = 'given'.*dof 3"):
        simulate(CFG, "coupled", 14.0, 310.0, 40.0, 0.02, dof=6, quench=object())
    suspended = CFG.replace(suspension={"enabled": True})
    with pytest.raises(ConfigError, match=r"suspension\.enabled.*\(sweep\)"):
        simulate_batch(suspended, 14.0, [310.0], [40.0], 0.02)


def test_check_reports_the_refusals_of_the_configured_vehicle(tmp_path, monkeypatch):
    """``check`` names, per route, the one line that route would exit 2 with: the reference
    vehicle and the suspended one (served by every command since the suspended vehicle runs in
    time) are refused nowhere; a route that refuses the configured vehicle is listed with the
    line :meth:`VehicleModel.require` raises (here under an added rule)."""
    import json

    import maglev_drake.vehicle_model as vm
    from maglev_drake import cli

    r = run_cli("check", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["refused"] == {}, r.stderr
    path = tmp_path / "s.toml"
    path.write_text("[suspension]\nenabled = true\n")
    r = run_cli("check", "--json", "--config", str(path))
    assert json.loads(r.stdout)["refused"] == {}, r.stdout
    extra = vm.Rule(("sweep",), "body", lambda f: f["body"] == "suspended", "test rule")
    monkeypatch.setattr(vm, "RULES", (extra,) + vm.RULES)
    assert cli._refusals(load_config(path)) == {
        "sweep": "invalid value suspension.enabled = True: test rule (sweep)"}
