"""Configuration: the reference vehicle loads, bad values fail with the key named."""


import pytest
from conftest import run_cli

from maglev_drake.config import ConfigError, from_dict, load_config


def test_reference_holds_the_paper_vehicle(ref_cfg):
    v = ref_cfg.vehicle
    assert (v.mass, v.inertia) == (2935.0, (2536.0, 4581.0, 6353.0))
    assert v.scm_x == (1.35, 0.81, -0.81, -1.35)
    assert ref_cfg.ground.pitch == 0.36


@pytest.mark.parametrize("section, key, value, words", [
    ("vehicle", "mass", -1.0, "must be > 0"),
    ("vehicle", "mass", "heavy", "must be a number"),
    ("vehicle", "polarity", [1, 2, 1, -1], r"\+1 or -1"),
    ("scm", "length", 0.6, "SCMs overlap"),
    ("ground", "lateral_gap", 0.0, "must be > 0"),
    ("ground", "loop_length", 0.4, "adjacent ground coils overlap"),
    ("ground", "loop_separation", 0.005, "conductors overlap"),
    ("ground", "turns", 1.5, "must be an integer"),
    ("ground", "colour", "red", "unknown key"),
    ("numerics", "z_grid_mm", [0.0, 50.0, 100.0, 300.0], "coil's reach"),
    ("numerics", "speeds", [14.0, 0.0], "must be > 0"),
    ("numerics", "motional_emf", 1, "true or false"),
])
def test_bad_values_name_the_key(ref_cfg, section, key, value, words):
    data = ref_cfg.to_dict()
    data[section][key] = value
    with pytest.raises(ConfigError, match=words) as e:
        from_dict(data)
    assert e.value.key.startswith(f"{section}.{key}")


def test_unknown_section():
    with pytest.raises(ConfigError, match="unknown section"):
        from_dict({"bogie": {}})


def test_user_file_layers_over_reference(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[vehicle]\nmass = 3000.0\n")
    cfg = load_config(f)
    assert cfg.vehicle.mass == 3000.0 and cfg.vehicle.inertia == (2536.0, 4581.0, 6353.0)


def test_cli_bad_config_exits_2_without_traceback(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[ground]\nlateral_gap = -0.1\n")
    r = run_cli("equilibrium", "--config", f)
    assert r.returncode == 2
    assert "ground.lateral_gap" in r.stderr and "must be > 0" in r.stderr
    assert "Traceback" not in r.stderr
    r = run_cli("equilibrium", "--config", tmp_path / "missing.toml")
    assert r.returncode == 2 and "does not exist" in r.stderr
