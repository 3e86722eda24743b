"""Fuzz the CLI's error boundary: mutated configurations and arguments against the contract.

Every input is a command line of ``maglev-drake`` (``check``, ``equilibrium``, ``forces``,
``modes``, ``simulate``, ``sweep``, ``stability``, ``animate``, ``montecarlo``, ``design``,
``bifurcation``: every command of the CLI's parser but ``reproduce``, :data:`NOT_FUZZED`;
every option of each, tested against the parser by tests/test_input_contract.py, with
``simulate``'s scenario flags ``--quench``, ``--coil-offsets-mm``, ``--coil-offsets FILE``,
``--damping`` and the lateral ones ``--y0-mm``, ``--roll0-mrad``, ``--yaw0-mrad``,
``--lateral-offsets(-mm)``; ``--profile`` of simulate and animate; ``stability --dof``)
with mutated options (numbers tiny, huge, non-finite, negative, not numbers,
overlong; output paths of every kind, also where nothing can be created; input files of every
kind: offsets CSVs and run records good, malformed, binary, missing) and, often, a
``--config`` file: the reference
configuration mutated (a key set to another type, a huge/tiny/non-finite number, an empty,
duplicated or resized list; keys and sections removed or unknown ones added), or a file of
another kind (a folder, missing, a symlink loop, a FIFO, binary, Latin-1, invalid TOML, too big).
Issue 28's classes: physically unstable or cross-option values (:data:`PHYSICS`: landing-wheel
stiffness and damping past RK5's region at the 5 ms step, wheels beyond the body, the wheels
outside the coupled stroke, profile accelerations over 1 g, a narrow lateral gap, the suspended
vehicle, the endless line), options a route does not use (``--v`` with ``--profile``, ``--v``,
``--profile``, ``--z0-mm``, ``--duration`` with ``animate --from``) and ``--engine``.

Contract (:func:`violation`): ``maglev_drake.cli.main(argv)`` returns 0, 1 or 2 and never
raises; no traceback and no warning is printed; a failure ends with one line
``maglev-drake: error: ...`` (2) or ``maglev-drake: run stopped: ...`` (1); ``--json``
output parses as strict JSON (no NaN/Infinity); an input that is certainly bad (wrong type,
non-finite number, unknown key, bad file) exits 2; nothing takes longer than 120 s.

Expensive paths are refused early, as the limits are inputs: the wall-time budget is set to
3 s (``MAGLEV_DRAKE_MAX_WALL_S``), so mutated force tables (estimated 4.4 s per speed), long
runs and sweeps are refused with their estimate, and the mutations of vehicle keys run the real
models on the cached reference tables.

    python analyses/fuzz_inputs.py --n 5000          # writes analyses/results/fuzz_inputs.json

``tests/test_input_contract.py`` runs the same strategies (without ``forces``) with 120 examples.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
NOWHERE = "/proc/maglev-drake-fuzz"  # a folder in which nothing can be created, even by root
WALL_BUDGET_S = "3"
TIMEOUT_S = 120

# ----------------------------------------------------------------------------- TOML writing


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_text(data: dict) -> str:
    lines = []
    for sec, body in data.items():
        if isinstance(body, dict):
            lines.append(f"[{json.dumps(str(sec))}]")
            lines += [f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in body.items()]
        else:
            lines.insert(0, f"{json.dumps(str(sec))} = {toml_value(body)}")
    return "\n".join(lines) + "\n"


def reference() -> dict:
    return tomllib.loads((ROOT / "maglev_drake" / "data" / "reference.toml").read_text())


REF = reference()
KEYS = [(s, k) for s, body in REF.items() for k in body]
# keys the force tables do not depend on: their mutations run the models on cached tables
VEHICLE_KEYS = [("vehicle", k) for k in ("mass", "inertia", "cg_z", "scm_y", "gravity",
                                         "touchdown_z")] + [("numerics", "duration"),
                                                            ("numerics", "sample_rate")]

# ----------------------------------------------------------------------------- strategies

# (overlay, certainly bad) of issue 28's physical and cross-option classes; "bad" = refused on
# load by every command (the others are refused by the routes that use them, and by check)
PHYSICS = [
    ({"landing_wheels": {"damping": 1.0e6}}, True),     # h |lambda| = 8: RK5 unstable
    ({"landing_wheels": {"damping": 1.0e8}}, True),
    ({"landing_wheels": {"stiffness": 1.0e9}}, True),
    ({"landing_wheels": {"x": [100.0, -100.0]}}, True),  # wheels beyond the body
    ({"landing_wheels": {"stiffness": 1.0}}, False),    # at rest 7000 km down: coupled, check
    ({"vehicle": {"touchdown_z": 0.2}}, False),         # past the coupled stroke (160 mm)
    ({"vehicle": {"touchdown_z": 0.49}}, False),
    ({"profile": {"points": [[0.0, 0.0], [0.02, 180.0]]}}, True),   # 9000 m/s^2
    ({"profile": {"points": [[0.0, 0.0], [0.3, 2.0]]}}, False),
    ({"profile": {"points": [[0.0, 0.0], [6.0, 14.0]]}}, False),
    ({"ground": {"lateral_gap": 0.03}}, False),
    ({"suspension": {"enabled": True}}, False),
    ({"ground": {"endless": True}}, False),
    ({"ground": {"cross_connected": True}, "guide_wheels": {"enabled": False}}, False),
]

NASTY_NUMBERS = [0, -1, 1e-300, -1e-300, 1e300, -1e300, math.inf, -math.inf, math.nan,
                 10**20, 10**400, -(10**30), 2**63, 5e-324, 1e9, 1e6, 1e-9]
NASTY_TEXT = ["", "nan", "inf", "-inf", "-1", "0", "1e9", "1e400", "abc", "1,2", "1" * 500,
              "1e-300", "0x10", " ", "14,14", "13,,14", "30:50:1", "50:30:1", "0:100:1e-9",
              "1:2:0", "1e308:1e308:1", "\u00e9", "1:1:1"]


def scalar_values():
    return st.one_of(
        st.sampled_from(NASTY_NUMBERS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**30), max_value=10**30),
        st.booleans(),
        st.text(max_size=20),
        st.none().map(lambda _: []),
        st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
    )


@st.composite
def value_for(draw, section, key):
    """A mutation of the reference value of section.key: its kind says if it is certainly bad."""
    ref = REF[section][key]
    kind = draw(st.sampled_from(["scale", "scale", "nasty", "other_type", "list_op"]))
    if kind == "scale" and isinstance(ref, (int, float)) and not isinstance(ref, bool):
        f = draw(st.sampled_from([0.5, 0.9, 1.1, 2.0, 10.0, -1.0, 0.0, 1e-6, 1e6]))
        return (type(ref)(ref * f) if isinstance(ref, float) else int(ref * f)), False
    if kind == "list_op" and isinstance(ref, list):
        op = draw(st.sampled_from(["empty", "dup", "drop", "extend", "reverse", "huge"]))
        val = {"empty": [], "dup": ref + ref[:1], "drop": ref[:-1], "extend": ref + ref,
               "reverse": ref[::-1], "huge": [ref[0] if ref else [0.0, 0.0]] * 20000}[op]
        return val, op == "huge"
    v = draw(scalar_values())
    certainly_bad = (
        (isinstance(ref, float) and (isinstance(v, bool) or not isinstance(v, (int, float))
                                     or (isinstance(v, float) and not math.isfinite(v))))
        or (isinstance(ref, bool) and not isinstance(v, bool))
        or (isinstance(ref, int) and not isinstance(ref, bool)
            and (isinstance(v, bool) or not isinstance(v, int)))
        or (isinstance(ref, list) and not isinstance(v, list)))
    return v, certainly_bad


@st.composite
def mutated_config(draw, path: Path):
    """(path, certainly bad) of the reference mutated: 1 to 3 keys set, dropped or unknown."""
    data, bad_keys = {}, {}
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["set"] * 6 + ["unknown_key", "drop_key", "drop_section"]))
        sec, key = draw(st.sampled_from(KEYS + VEHICLE_KEYS * 3))
        if op == "set":
            val, b = draw(value_for(sec, key))
        elif op == "unknown_key":
            key, val, b = draw(st.sampled_from(["colour", "Mass", "mass "])), 1, True
        elif op == "drop_key":  # the reference fills it: a valid file
            data.setdefault(sec, {}).pop(key, None)
            bad_keys.pop((sec, key), None)
            continue
        else:
            data.pop(sec, None)
            bad_keys = {k: v for k, v in bad_keys.items() if k[0] != sec}
            continue
        data.setdefault(sec, {})[key] = val
        bad_keys[(sec, key)] = b
    path.write_text(toml_text(data), encoding="utf-8")
    return str(path), any(bad_keys.values())


@st.composite
def config_file(draw, folder: Path):
    """(path or None, certainly bad) of a --config file."""
    kind = draw(st.sampled_from(["mutate"] * 10 + ["none"] * 8 + ["physics"] * 3 + [
        "missing", "folder", "loop", "fifo", "binary", "latin1", "invalid", "empty", "big",
        "unknown_section", "not_a_table"]))
    path = folder / "c.toml"
    if kind == "none":
        return None, False
    if kind == "mutate":
        return draw(mutated_config(path))
    if kind == "physics":
        data, bad = draw(st.sampled_from(PHYSICS))
        path.write_text(toml_text(data), encoding="utf-8")
        return str(path), bad
    if kind == "missing":
        return str(folder / "missing.toml"), True
    if kind == "folder":
        return str(folder), True
    if kind == "loop":
        os.symlink(folder / "loop.toml", folder / "loop.toml")
        return str(folder / "loop.toml"), True
    if kind == "fifo":
        os.mkfifo(folder / "fifo.toml")
        return str(folder / "fifo.toml"), True
    if kind == "binary":
        path.write_bytes(draw(st.binary(min_size=1, max_size=200)) + b"\xff")
        return str(path), True
    if kind == "latin1":
        path.write_bytes("# r\u00e9glage\n[vehicle]\nmass = 3000.0\n".encode("latin-1"))
        return str(path), True
    if kind == "invalid":
        path.write_text(draw(st.sampled_from(["[vehicle\n", "mass = = 1\n", "[a]\nx=1\n[a]\n",
                                              "[vehicle]\nmass = 1\nmass = 2\n"])))
        return str(path), True
    if kind == "empty":
        path.write_text("")
        return str(path), False
    if kind == "big":
        path.write_text("# " + "x" * 1_100_000 + "\n")
        return str(path), True
    if kind == "unknown_section":
        path.write_text("[bogie]\nwheels = 4\n")
        return str(path), True
    path.write_text("vehicle = 3\n")
    return str(path), True


PLAUSIBLE = {"--v": ["13", "14", "15", "14.5", "30"], "--mmf": ["300", "310", "320", "150", "600"],
             "--z0-mm": ["40", "30", "50", "60", "94", "30:50:10"],
             "--duration": ["0.05", "0.2", "0.5", "1"],
             # montecarlo, design, bifurcation
             "--n": ["1", "2", "0", "-3", "100001"], "--maxiter": ["1", "2", "0", "-1"],
             "--popsize": ["2", "5", "1", "0"], "--seed": ["0", "7", "-1"],
             "--zeta-target": ["0.05", "0", "1", "-0.1"],
             "--verify-duration": ["0", "4", "10", "3", "601"],
             "--height-mm": ["30:50", "40:40", "50:30", "x"], "--drag-max": ["5000", "0", "-1"],
             "--car-length": ["12", "0", "-1"]}
VARY = ["suspension.k_z=1e5:2e5:2", "ground.time_constant=0.02:0.03:2", "suspension.c_z=0:5000:2",
        "bogie_spacing=0.9:1.1:2", "nosuch.key=1:2:2", "suspension.k_z=2e5:1e5:2",
        "suspension.k_z=1e5:2e5:0", "suspension.k_z", "=1:2:3", "suspension.k_z=nan:1:2"]
STARTS = ["trim+1mm", "trim+0mm", "trim+1mm+2mrad", "trim-1mm", "trim+xmm", "rest", ""]


def number_text(opt):
    return st.one_of(st.sampled_from(PLAUSIBLE.get(opt, ["14"])),
                     st.sampled_from(PLAUSIBLE.get(opt, ["14"])),
                     st.sampled_from(NASTY_TEXT),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr))


SUFFIX = {"file": "run.nc", "html": "page.html", "dir": "outdir"}


@st.composite
def out_path(draw, folder: Path, kind: str):
    """An output path of ``kind`` ("file": a run record, "html": a page, "dir": a folder)."""
    choice = draw(st.sampled_from(["good", "good", "missing_parent", "folder", "wrong_suffix",
                                   "file_for_dir", "empty", "nowhere"]))
    name = SUFFIX[kind]
    if choice == "good":
        return str(folder / name)
    if choice == "missing_parent":
        return str(folder / "no" / "such" / (name if kind != "dir" else "d"))
    if choice == "folder":
        return str(folder)
    if choice == "wrong_suffix":
        return str(folder / "run.txt")
    if choice == "file_for_dir":
        (folder / "afile").write_text("x")
        return str(folder / "afile")
    if choice == "nowhere":
        return NOWHERE + ("" if kind == "dir" else "/" + name)
    return ""


QUENCH = ["1:0.05", "2:0.1:0.05", "4:0:1", "3:0.2", "5:1", "0:1", "1:-1", "1:1:0", "1:x",
          "1:1:1:1", "", "1:inf", "1:nan:1", "1", "x:1"]
OFFSETS_MM = ["1", "1:3", "0", "0.5:7", "20", "21", "-1", "1:-1", "x", "1:2:3", "nan", "inf", ""]
PROFILES = ["0:0,0.5:14,1:14", "0:14,1:14", "0:0,1:1", "0:0,0.2:5,0.4:0", "0:0", "x", "",
            "0:0,1:1e9", "0:0,-1:14", "0:0,1:nan", "1:0,0:14", "0:0,1e9:14", "0:0:0"]
DAMPING = ["0", "450", "529", "5000", "5001", "1e12", "-1", "nan", "inf", "1e-300"]


@st.composite
def offsets_file(draw, folder: Path):
    """(path, certainly bad) of a --coil-offsets CSV."""
    kind = draw(st.sampled_from(["named", "plain", "named", "header_abc", "no_header",
                                 "coil_range", "coil_dup", "binary", "empty", "missing",
                                 "folder", "huge", "nan", "short_row"]))
    p = folder / "offsets.csv"
    good = {"named": "coil,offset_mm\n3,-1.5\n0,0.5\n", "plain": "offset_mm\n1\n-2\n0.5\n"}
    bad = {"header_abc": "a,b,c\n1,2,3\n", "no_header": "1\n2\n", "coil_range":
           "coil,offset_mm\n-5,1\n", "coil_dup": "coil,offset_mm\n1,1\n1,2\n",
           "empty": "", "huge": "offset_mm\n1e300\n", "nan": "offset_mm\nnan\n",
           "short_row": "coil,offset_mm\n1\n"}
    if kind in good or kind in bad:
        p.write_text(good.get(kind, bad.get(kind)))
    elif kind == "binary":
        p.write_bytes(draw(st.binary(min_size=1, max_size=200)) + b"\xff\x00")
    elif kind == "missing":
        return str(folder / "none.csv"), True
    elif kind == "folder":
        return str(folder), True
    return str(p), kind not in good


def _run_record(path: Path, n: int = 401, fs: float = 2000.0, **changes) -> None:
    """A synthetic run record like ``simulate --out`` writes (0.2 s by default)."""
    import numpy as np
    import xarray as xr

    t = np.arange(n) / fs
    ds = xr.Dataset({"z": ("time", 0.038 + 0.002 * np.sin(12.7 * t)),
                     "pitch": ("time", -0.002 + 0.002 * np.sin(14.8 * t))},
                    coords={"time": t}, attrs={"v_mps": 14.0, "mmf_kat": 310.0,
                                               "model": "synthetic", "z0_mm": 40.0})
    for k, v in changes.items():
        if k in ds:
            ds[k] = ("time", v)
        else:
            ds.attrs[k] = v
    ds.to_netcdf(path, engine="h5netcdf")


@st.composite
def run_record(draw, folder: Path):
    """(path, certainly bad) of an ``animate --from`` file."""
    kind = draw(st.sampled_from(["good", "good", "text", "binary", "missing", "folder",
                                 "other_netcdf", "nan", "one_sample", "flat_time", "bad_attr",
                                 "fast", "negative_mmf"]))
    p = folder / "record.nc"
    if kind == "good":
        _run_record(p)
    elif kind == "text":
        p.write_text("time,z,pitch\n0,0.04,0\n")
    elif kind == "binary":
        p.write_bytes(draw(st.binary(min_size=1, max_size=300)))
    elif kind == "missing":
        return str(folder / "none.nc"), True
    elif kind == "folder":
        return str(folder), True
    elif kind == "other_netcdf":
        import xarray as xr
        xr.Dataset({"a": ("t", [1.0, 2.0])}).to_netcdf(p, engine="h5netcdf")
    elif kind == "nan":
        import numpy as np
        _run_record(p, z=np.full(401, np.nan))
    elif kind == "one_sample":
        _run_record(p, n=1)
    elif kind == "flat_time":
        import numpy as np
        _run_record(p, n=3, time=np.zeros(3))
    elif kind == "fast":
        _run_record(p, v_mps=draw(st.sampled_from([1e9, 181.0, 0.0, -14.0])))
    elif kind == "negative_mmf":
        _run_record(p, mmf_kat=draw(st.sampled_from([-5.0, 0.0, 1e12])))
    else:
        _run_record(p, v_mps="fast")
    return str(p), kind != "good"


OPTIONS = {
    "check": [], "equilibrium": [], "forces": ["--out"],
    "modes": ["--v", "--mmf", "--dof", "--model", "--damping"],
    "simulate": ["--v", "--mmf", "--z0-mm", "--duration", "--dof", "--model", "--out", "--engine",
                 "--damping", "--quench", "--coil-offsets-mm", "--coil-offsets", "--y0-mm",
                 "--roll0-mrad", "--yaw0-mrad", "--lateral-offsets-mm", "--lateral-offsets",
                 "--profile"],
    "sweep": ["--v", "--mmf", "--z0-mm", "--duration", "--workers", "--scheduler", "--out",
              "--model", "--engine"],
    "stability": ["--v", "--mmf", "--damping", "--out", "--dof"],
    "animate": ["--model", "--v", "--mmf", "--z0-mm", "--duration", "--from", "--scale",
                "--profile", "--out"],
    "montecarlo": ["--n", "--coil-offsets-mm", "--v", "--mmf", "--z0-mm", "--duration",
                   "--engine", "--workers", "--out"],
    "design": ["--vary", "--v", "--mmf", "--out", "--workers", "--scheduler", "--height-mm",
               "--drag-max", "--car-length", "--optimize", "--maxiter", "--popsize", "--seed",
               "--zeta-target", "--verify-duration", "--dof", "--verify", "--engine"],
    "bifurcation": ["--v", "--mmf", "--duration", "--start", "--engine", "--workers", "--out"],
}
# options without a value, and the options every command has (drawn apart: --config, --json)
FLAGS = {"--keep-series", "--optimize", "--verify"}
COMMON = {"--help", "--config", "--debug", "--json"}
# not fuzzed: `reproduce` runs the whole report (minutes even with --quick); its options are
# checked by tests/test_cli.py
NOT_FUZZED = {"reproduce"}
OPTIONS["sweep"].append("--keep-series")


def parser_options() -> dict:
    """{command: its options} of the CLI's own parser (:func:`maglev_drake.cli.build_parser`)."""
    from maglev_drake.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for a in p._actions for o in a.option_strings if o.startswith("--")}
            for name, p in sub.choices.items()}


JSON_COMMANDS = {cmd for cmd, opts in parser_options().items() if "--json" in opts}
# required options, always drawn (the command refuses a line without them, exit 2: covered)
# (and montecarlo's --n: its default of 100 lines is over the fuzz's budget; design's --vary:
# without it, or --optimize with it, a map has no axes)
REQUIRED = {"stability": ["--v"], "montecarlo": ["--coil-offsets-mm", "--out", "--n"],
            "design": ["--vary", "--out"], "bifurcation": ["--v", "--out"], "sweep": ["--out"],
            "animate": ["--out"]}
PLAUSIBLE_STABILITY_V = ["14", "8,14", "10:20:5", "13", "0:1000:0.001", "20:10:2", "5"]


def _option_value(draw, folder: Path, cmd: str, opt: str):
    """(value text, certainly bad) of one option of ``cmd``."""
    if opt == "--dof":
        return draw(st.sampled_from(["3", "6", "4", "x"])), False
    if opt == "--engine":
        return draw(st.sampled_from(["drake", "compiled", "compiled", "jit"])), False
    if opt == "--model":
        return draw(st.sampled_from(["table", "mean", "coupled", "magic"])), False
    if opt == "--out":
        kind = {"simulate": "file", "animate": "html"}.get(cmd, "dir")
        return draw(out_path(folder, kind)), False
    if opt == "--workers":
        return draw(st.sampled_from(["1", "2", "0", "-1", "10000000", "x"])), False
    if opt == "--scheduler":
        return draw(st.sampled_from(["tcp://127.0.0.1:9", "tcp://x:y", "", "inproc://"])), False
    if opt == "--damping":
        v = draw(st.one_of(st.sampled_from(DAMPING), number_text(opt)))
        return v, v in ("5001", "1e12", "-1", "nan", "inf")
    if opt == "--quench":
        return draw(st.one_of(st.sampled_from(QUENCH), st.text(max_size=12))), False
    if opt == "--coil-offsets-mm":
        return draw(st.one_of(st.sampled_from(OFFSETS_MM), st.text(max_size=12))), False
    if opt in ("--coil-offsets", "--lateral-offsets"):
        return draw(offsets_file(folder))
    if opt == "--profile":
        return draw(st.one_of(st.sampled_from(PROFILES), st.text(max_size=16))), False
    if opt == "--lateral-offsets-mm":
        return draw(st.one_of(st.sampled_from(OFFSETS_MM), st.text(max_size=12))), False
    if opt in ("--y0-mm", "--roll0-mrad", "--yaw0-mrad"):
        return draw(st.one_of(st.sampled_from(["0", "1", "-2", "5", "30", "1e9", "nan"]),
                              number_text(opt))), False
    if opt == "--from":
        return draw(run_record(folder))
    if opt == "--scale":
        v = draw(st.one_of(st.sampled_from(["50", "1", "20", "1000", "1001", "0"]),
                           number_text(opt)))
        return v, v in ("inf", "-inf", "nan", "1e400", "0", "-1", "1001")
    if opt == "--vary":
        return draw(st.one_of(st.sampled_from(VARY), st.text(max_size=24))), False
    if opt == "--start":
        return draw(st.one_of(st.sampled_from(STARTS), run_record(folder).map(lambda r: r[0]))), \
            False
    if cmd in ("stability", "design", "bifurcation") and opt == "--v":
        return draw(st.one_of(st.sampled_from(PLAUSIBLE_STABILITY_V), number_text(opt))), False
    return draw(number_text(opt)), False


def _unused(cmd: str, opt: str, value: str, chosen) -> bool:
    """Certainly bad by issue 28: a run's ``--v`` that is no speed (checked even when a profile
    or a replay does not use it), and options ``animate --from`` does not use."""
    if cmd == "animate" and "--from" in chosen and opt in ("--profile", "--z0-mm", "--duration"):
        return True
    if cmd in ("simulate", "animate") and opt == "--v":
        try:
            v = float(value)
        except ValueError:
            return False  # argparse's usage error: exit 2 too, but not this rule's
        return not (math.isfinite(v) and v > 0)
    return False


# commands drawn, with their weights
COMMANDS = (["check"] * 4 + ["equilibrium", "modes", "modes", "simulate", "simulate", "simulate",
                             "sweep", "stability", "stability", "animate", "animate", "forces",
                             "montecarlo", "design", "bifurcation"])
# the test suite's share (tests/test_input_contract.py): without `forces`, whose every success
# writes the 8 MB tables and three figures (~5 s); its inputs are the shared --config and
# --out strategies, exercised here by the other commands and by the full run of this script
TEST_COMMANDS = [c for c in COMMANDS if c != "forces"]


@st.composite
def cli_input(draw, folder: Path, commands=tuple(COMMANDS)):
    """(argv, certainly bad) of one command line of one of ``commands``."""
    cmd = draw(st.sampled_from(list(commands)))
    argv = [cmd]
    cfg, bad = draw(config_file(folder))
    if cfg is not None:
        argv += ["--config", cfg]
    opts = OPTIONS[cmd]
    chosen = draw(st.lists(st.sampled_from(opts), unique=True, max_size=4)) if opts else []
    if cmd in ("simulate", "animate", "montecarlo") and "--duration" not in chosen \
            and "--from" not in chosen:  # mostly short runs
        chosen.append("--duration")
    chosen += [o for o in REQUIRED.get(cmd, []) if o not in chosen]
    for opt in chosen:
        if opt in FLAGS:
            argv.append(opt)
            continue
        value, certainly_bad = _option_value(draw, folder, cmd, opt)
        argv.append(f"{opt}={value}")  # one token: a value starting with - is not an option
        bad = bad or certainly_bad or _unused(cmd, opt, value, chosen)
    if cmd in JSON_COMMANDS and draw(st.booleans()):
        argv.append("--json")
    return argv, bad


# ----------------------------------------------------------------------------- the contract


class Hang(Exception):
    pass


def run(argv) -> tuple[object, str, str, float]:
    """(exit status or the exception main raised, stdout, stderr, seconds) of main(argv)."""
    from maglev_drake.cli import main

    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()

    def alarm(*_):
        raise Hang(f"no result after {TIMEOUT_S} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(TIMEOUT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    except BaseException as e:  # noqa: BLE001 - anything escaping main is a violation
        rc = e
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return rc, out.getvalue(), err.getvalue(), time.perf_counter() - t0


def _strict(text):
    def bad(c):
        raise ValueError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def violation(argv, bad, rc, out, err) -> str | None:
    """What breaks the contract, or None."""
    if not isinstance(rc, int):
        return f"main raised {type(rc).__name__}: {str(rc)[:200]}"
    if rc not in (0, 1, 2):
        return f"exit status {rc}: {err.strip().splitlines()[-1:] if err.strip() else ''}"
    if "Traceback" in err:
        return "traceback printed"
    if "Warning" in err:
        return "warning printed"
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    if rc:
        head = "maglev-drake" + (": run stopped:" if rc == 1 else "")
        if not lines or not lines[-1].startswith(head) or (rc == 2 and "error:" not in lines[-1]):
            return f"exit {rc} without its one line: {lines[-1:]}"
        if len(lines[-1]) > 700:
            return f"message of {len(lines[-1])} characters"
    if bad and rc != 2:
        return f"certainly bad input exited {rc}"
    if rc == 0 and "--json" in argv:
        try:
            _strict(out)
        except ValueError as e:
            return f"--json output is not strict JSON: {e}"
    return None


def check_one(draw_input):
    """Draw one input in a fresh folder, run it; (argv, violation, exit status, seconds,
    stderr, the --config text or None)."""
    with tempfile.TemporaryDirectory() as tmp:
        argv, bad = draw_input(Path(tmp))
        rc, out, err, dt = run(argv)
        cfg = Path(tmp) / "c.toml"
        text = cfg.read_text(errors="replace")[:2000] if cfg.is_file() else None
        return argv, violation(argv, bad, rc, out, err), rc, dt, err, text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=5000, help="number of inputs")
    ap.add_argument("--out", default=str(ROOT / "analyses" / "results" / "fuzz_inputs.json"))
    args = ap.parse_args(argv)
    os.environ["MAGLEV_DRAKE_MAX_WALL_S"] = WALL_BUDGET_S
    os.environ.setdefault("MAGLEV_DRAKE_CACHE", str(ROOT / ".cache" / "tables"))
    stats = {"inputs": 0, "violations": 0, "exit": {}, "examples": [], "seconds": 0.0,
             "outcomes": {}}
    t0 = time.perf_counter()

    @settings(max_examples=args.n, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def fuzz(data):
        argv_, why, rc, dt, err, text = check_one(lambda folder: data.draw(cli_input(folder)))
        stats["inputs"] += 1
        key = str(rc if isinstance(rc, int) else type(rc).__name__)
        stats["exit"][key] = stats["exit"].get(key, 0) + 1
        last = err.strip().splitlines()[-1] if err.strip() else ""
        what = last.split(" = ")[0].replace("maglev-drake: error: invalid value ", "") \
            if rc == 2 else (last[:40] if rc == 1 else argv_[0])
        stats["outcomes"][f"{key} {what}"] = stats["outcomes"].get(f"{key} {what}", 0) + 1
        if why:
            stats["violations"] += 1
            if len(stats["examples"]) < 50:
                stats["examples"].append({"argv": argv_, "violation": why, "config": text,
                                          "stderr_tail": err[-500:]})
            print(f"VIOLATION {why}: {argv_}", file=sys.__stderr__, flush=True)
        if stats["inputs"] % 250 == 0:
            print(f"{stats['inputs']} inputs, {stats['violations']} violations, "
                  f"{time.perf_counter() - t0:.0f} s", file=sys.__stderr__, flush=True)

    fuzz()
    stats["seconds"] = round(time.perf_counter() - t0, 1)
    stats["wall_budget_s"] = float(WALL_BUDGET_S)
    stats["outcomes"] = dict(sorted(stats["outcomes"].items(), key=lambda kv: -kv[1]))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(stats, indent=1) + "\n")
    print(f"{stats['inputs']} inputs, {stats['violations']} violations, exit statuses "
          f"{stats['exit']}, {stats['seconds']} s -> {args.out}")
    return 1 if stats["violations"] else 0


if __name__ == "__main__":
    sys.exit(main())
