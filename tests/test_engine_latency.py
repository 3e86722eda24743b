"""Where users wait: bad input is reported before the heavy imports; the compiled route runs
without pydrake.

Not timed (timings are bench/'s): what makes a command slow to answer is which modules it
imports before it answers, and that is exact. Each check runs in a fresh interpreter (the test
process has everything imported already).
"""

from __future__ import annotations

import json
import subprocess
import sys

from maglev_drake import cli

# Modules that cost a user >= 0.3 s each to import on the 2-core machine (python -X importtime)
HEAVY = ("pydrake", "xarray", "scipy", "numba", "dask", "matplotlib", "pandas", "distributed")
# The least command line of each command: its required options, nothing else.
MINIMAL = {"check": [], "forces": [], "equilibrium": [], "modes": [], "simulate": [],
           "animate": ["--out", "x.html"], "reproduce": [], "sweep": ["--out", "x"],
           "bifurcation": ["--v", "14", "--out", "x"], "stability": ["--v", "14"],
           "design": ["--vary", "a=1:2:2", "--out", "x"],
           "montecarlo": ["--coil-offsets-mm", "1", "--out", "x"]}


def _fresh(code: str) -> dict:
    """The JSON the snippet ``code`` prints as its last line, run in a fresh interpreter."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _imports_after(argv_list) -> dict:
    """Per command line: (exit status, heavy modules imported by then), one fresh process."""
    return _fresh(f"""
import contextlib, io, json, sys
from maglev_drake.cli import main
out = {{}}
for argv in {argv_list!r}:
    with contextlib.redirect_stderr(io.StringIO()) as err:
        code = main(argv)
    out[argv[0]] = [code, [m for m in {HEAVY!r} if m in sys.modules], err.getvalue()]
print(json.dumps(out))
""")


def test_every_command_reports_a_config_typo_before_any_heavy_import(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nmas = 3\n")
    assert set(MINIMAL) >= set(cli.COMMANDS), "give the new command its MINIMAL line"
    argvs = [[name, *MINIMAL[name], "--config", str(bad)] for name in cli.COMMANDS]
    for name, (code, heavy, err) in _imports_after(argvs).items():
        assert code == 2, name
        assert heavy == [], (name, heavy)
        assert "vehicle.mas" in err and len(err.strip().splitlines()) == 1, (name, err)


def test_simulate_checks_its_options_before_the_run_modules():
    argvs = [["simulate", "--model", "coupled", "--v", "-3"],
             ["simulate", "--model", "coupled", "--profile", "0:0,6:14,4:0"]]
    for code, heavy, err in _imports_after(argvs).values():
        assert code == 2 and heavy == [], (heavy, err)


def test_compiled_route_imports_no_pydrake_and_stamps_its_engine():
    """A whole run (profile, wheels) on the compiled engine, 2 s of it: no pydrake module is
    loaded, and the record and the summary say which engine made them."""
    res = _fresh("""
import json, sys
from maglev_drake.config import load_config
from maglev_drake.speed_profile import SpeedProfile
from maglev_drake.studies.simulate import run_summary, run_vehicle
from maglev_drake.vehicle_model import describe
cfg = load_config()
m = describe(cfg, "coupled", 3, profile=SpeedProfile.parse("--profile", "0:0,2:3", cfg),
             engine="compiled")
r = run_vehicle(m, 310.0, None, 2.0)
print(json.dumps({"pydrake": [k for k in sys.modules if k.split(".")[0] == "pydrake"],
                  "attrs": r.dataset.attrs["engine"], "stats": run_summary(r)["engine"]}))
""")
    assert res == {"pydrake": [], "attrs": "compiled", "stats": "compiled"}


def test_report_names_the_engine_of_every_figure_it_draws():
    """Each figure of the report's own stages is listed with the engine of the record that
    made it (the beat runs' ``attrs["engine"]``, carried in their summaries)."""
    from maglev_drake.output.report import figure_engines

    lines = figure_engines({"beat": {"table": {"engine": "drake"},
                                     "coupled": {"engine": "compiled"}}})
    figures = ("fig09_time_response", "fig10_accelerations", "fig11_spectra.png",
               "fig11_spectra_coupled", "compare_table_coupled", "fig12_mmf300", "fig14_mmf320")
    for name in figures:
        line = next(x for x in lines if name in x)
        assert "engine" in line, line
    assert "coupled model, compiled engine" in next(x for x in lines if "compare_table" in x)
