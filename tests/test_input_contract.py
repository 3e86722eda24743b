"""The error boundary: every input ends in exit 0, 1 or 2 with one line, never a traceback.

A property-based test (hypothesis) over mutated configurations and command lines, the
strategies of ``analyses/fuzz_inputs.py`` (which runs thousands of them); the wall-time budget
is lowered to 3 s there and here, so expensive inputs are refused with their estimate. And the
examples of issue 11, each with the exit status and the words its one line must carry.
"""

import importlib.util
import io
import json
import os
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maglev_drake.cli import main
from maglev_drake.config import ConfigError, from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "analyses" / "fuzz_inputs.py")
fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz)


@pytest.fixture(autouse=True)
def _small_wall_budget(monkeypatch, ref_tables):
    """The fuzz's small wall budget, once the reference force tables exist (``ref_tables``
    builds them on an empty cache, which the budget would refuse)."""
    monkeypatch.setenv("MAGLEV_DRAKE_MAX_WALL_S", fuzz.WALL_BUDGET_S)


def test_the_fuzz_draws_every_command_and_option_of_the_parser():
    """A command or option added to the CLI without the fuzz knowing it fails here: every
    command of the parser is fuzzed (or named in NOT_FUZZED with its reason), with every one
    of its options (the shared ones, --config and --json, are drawn apart)."""
    for cmd, opts in fuzz.parser_options().items():
        if cmd in fuzz.NOT_FUZZED:
            continue
        assert cmd in fuzz.COMMANDS, cmd
        assert opts - fuzz.COMMON == set(fuzz.OPTIONS[cmd]), cmd


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.slow
@settings(max_examples=120, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_every_input_meets_the_contract(data):
    """120 inputs of every command but `forces` (analyses/fuzz_inputs.py runs 5000 of all)."""
    argv, why, rc, _, err, text = fuzz.check_one(
        lambda folder: data.draw(fuzz.cli_input(folder, fuzz.TEST_COMMANDS)))
    assert why is None, f"{argv}: {why}\n{err[-1500:]}\n--config:\n{text}"


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return str(p)


# (argv builder, exit status, words in the one line) for each example of the issue
EXAMPLES = {
    "int >= 2**64 for a float": (lambda t: ["check", "--config", _write(
        t, "[vehicle]\nmass = 100000000000000000000\n")], 2, "vehicle.mass"),
    "--config a directory": (lambda t: ["check", "--config", str(t)], 2, "is a directory"),
    "--config a symlink loop": (lambda t: (os.symlink(t / "l.toml", t / "l.toml"),
                                           ["check", "--config", str(t / "l.toml")])[1],
                                2, "symbolic links"),
    "--config binary": (lambda t: ["check", "--config", _write(t, bytes(range(256)))], 2,
                        "UTF-8"),
    "--config Latin-1 comment": (lambda t: ["check", "--config", _write(
        t, "# caf\xe9\n[vehicle]\nmass = 3000.0\n".encode("latin-1"))], 2, "UTF-8"),
    "speeds = []": (lambda t: ["check", "--config", _write(t, "[numerics]\nspeeds = []\n")], 2,
                    "numerics.speeds"),
    "mmfs_kat = []": (lambda t: ["check", "--config", _write(t, "[numerics]\nmmfs_kat = []\n")],
                      2, "numerics.mmfs_kat"),
    "duplicate speeds": (lambda t: ["check", "--config", _write(
        t, "[numerics]\nspeeds = [14.0, 14.0]\n")], 2, "must not repeat"),
    "duplicate MMFs": (lambda t: ["check", "--config", _write(
        t, "[numerics]\nmmfs_kat = [300.0, 300.0]\n")], 2, "must not repeat"),
    "turns = 10**400": (lambda t: ["check", "--config", _write(
        t, "[ground]\nturns = 1" + "0" * 400 + "\n")], 2, "ground.turns"),
    "kernel_step = 1e-300": (lambda t: ["check", "--config", _write(
        t, "[numerics]\nkernel_step = 1e-300\n")], 2, "of memory"),
    "kernel_span = 1e300": (lambda t: ["check", "--config", _write(
        t, "[numerics]\nkernel_span = 1e300\n")], 2, "of memory"),
    "x_points = 1000000": (lambda t: ["check", "--config", _write(
        t, "[numerics]\nx_points = 1000000\n")], 2, "GiB of memory"),
    "modes --mmf 1": (lambda t: ["modes", "--mmf", "1"], 2, "cannot carry the weight"),
    "modes --mmf 1e6": (lambda t: ["modes", "--mmf", "1e6"], 2, "--mmf"),
    "modes --mmf inf": (lambda t: ["modes", "--mmf", "inf"], 2, "--mmf = inf"),
    "modes mass = 4000": (lambda t: ["modes", "--config", _write(
        t, "[vehicle]\nmass = 4000.0\n")], 2, "no trim found"),
    "modes inertia 1e-300": (lambda t: ["modes", "--config", _write(
        t, "[vehicle]\ninertia = [1e-300, 1e-300, 1e-300]\n")], 2, "vehicle.inertia"),
    "modes --json inertia 1e300": (lambda t: ["modes", "--json", "--config", _write(
        t, "[vehicle]\ninertia = [1e300, 1e300, 1e300]\n")], 2, "vehicle.inertia"),
    "simulate --out in a missing folder": (lambda t: ["simulate", "--out",
                                                      "/nonexistent/dir/run.nc"], 2, "--out"),
    "simulate --out a folder": (lambda t: ["simulate", "--out", str(t)], 2, "--out"),
    "forces --out a file": (lambda t: ["forces", "--out", _write(t, "x", "f.txt")], 2,
                            "not a folder"),
    "sweep --out a file": (lambda t: ["sweep", "--out", _write(t, "x", "f.txt")], 2,
                           "not a folder"),
    "simulate --duration 1e9": (lambda t: ["simulate", "--duration", "1e9"], 2, "of memory"),
    "sweep --duration 1e9": (lambda t: ["sweep", "--duration", "1e9", "--out", str(t / "s")],
                             2, "of memory"),
    "sweep --duration inf": (lambda t: ["sweep", "--duration", "inf", "--out", str(t / "s")], 2,
                             "--duration"),
    "sweep --scheduler nobody": (lambda t: ["sweep", "--scheduler", "tcp://127.0.0.1:9",
                                            "--out", str(t / "s")], 2, "no scheduler answers"),
    "simulate --v 1e9": (lambda t: ["simulate", "--v", "1e9"], 2, "<= 180 m/s"),
    "modes --v 1e9": (lambda t: ["modes", "--v", "1e9"], 2, "<= 180 m/s"),
    "scm_x of 3 entries": (lambda t: ["check", "--config", _write(
        t, "[vehicle]\nscm_x = [1.35, 0.0, -1.35]\n")], 2, "vehicle.scm_x"),
    "a run that touches down": (lambda t: ["simulate", "--mmf", "150", "--z0-mm", "94",
                                           "--duration", "0.5", "--out", str(t / "r.nc")], 1,
                                "run stopped: touchdown"),
    "a sweep naming its option": (lambda t: ["sweep", "--v", "14,14", "--out", str(t / "s")], 2,
                                  "--v"),
    "x_points = 17": (lambda t: ["check", "--config", _write(t, "[numerics]\nx_points = 17\n")],
                      2, "numerics.x_points = 17"),
}


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_issue_example(name, tmp_path):
    build, status, words = EXAMPLES[name]
    rc, _, err = _run(build(tmp_path))
    lines = err.strip().splitlines()
    assert rc == status, err
    assert "Traceback" not in err and lines[-1].startswith("maglev-drake")
    assert words in lines[-1]
    assert len(lines[-1]) < 400  # long values are shortened


def test_equilibrium_json_is_strict_with_reasons(tmp_path):
    """A heavier vehicle has no equilibrium at the low MMFs: null with the reason, strict JSON."""
    rc, out, _ = _run(["equilibrium", "--json", "--config",
                       _write(tmp_path, "[vehicle]\nmass = 4000.0\n")])
    assert rc == 0
    eq = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    missing = [r for r in eq["z0_mm"] if r["z0_mm"] is None]
    assert missing and all(r["reason"] for r in missing)


def test_api_replace_with_a_non_table(ref_cfg):
    with pytest.raises(ConfigError, match="must be a table"):
        ref_cfg.replace(scm=1)


def test_reference_is_the_one_source_of_defaults(ref_cfg):
    """from_dict fills from reference.toml; digests (cache and sweep keys) are unchanged."""
    assert from_dict({}) == ref_cfg == load_config()
    part = from_dict({"scm": {"height": 0.25}, "ground": {"turns": 1}})
    assert part.scm.length == 0.30 and part.ground.time_constant == 0.02562
    # the digest of the reference (changed by issue 18's keys ground.cross_connected and
    # guide_wheels.enabled and by issue 15's sections landing_wheels and profile: sweep case
    # keys are new) and the force-table cache key, which neither changes (one side's tables do
    # not depend on them)
    from maglev_drake.em.force_tables import table_key
    assert ref_cfg.digest() == "704bc9389b036368"
    assert table_key(ref_cfg) == "1-0061601ef20f5582"
    assert table_key(ref_cfg.replace(ground={"cross_connected": True})) == table_key(ref_cfg)


def test_long_values_are_shortened():
    with pytest.raises(ConfigError) as e:
        from_dict({"numerics": {"z_grid_mm": [float(i) for i in range(1000)]}})
    assert len(str(e.value)) < 400 and " ... " in str(e.value)


def test_cross_field_errors_name_both_keys():
    with pytest.raises(ConfigError) as e:
        from_dict({"ground": {"loop_length": 0.5}})
    assert e.value.key == "ground.loop_length" and "ground.pitch" in str(e.value)


def test_usage_errors_are_one_line(capsys):
    rc, _, err = _run(["simulate", "--v", "fast"])
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--v" in err


def test_debug_shows_the_traceback(tmp_path):
    rc, _, err = _run(["check", "--debug", "--config", str(tmp_path / "missing.toml")])
    assert rc == 2 and "Traceback" in err and err.strip().splitlines()[-1].startswith(
        "maglev-drake: error:")
