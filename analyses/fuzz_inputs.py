"""Fuzz the CLI's error boundary: mutated configurations and arguments against the contract.

Every input is a command line of ``maglev-drake`` (``check``, ``equilibrium``, ``modes``,
``simulate``, ``sweep``) with mutated options (numbers tiny, huge, non-finite, negative, not
numbers, overlong; output paths of every kind) and, often, a ``--config`` file: the reference
configuration mutated (a key set to another type, a huge/tiny/non-finite number, an empty,
duplicated or resized list; keys and sections removed or unknown ones added), or a file of
another kind (a folder, missing, a symlink loop, a FIFO, binary, Latin-1, invalid TOML, too big).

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

``tests/test_input_contract.py`` runs the same strategies with a few hundred examples.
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
def config_file(draw, folder: Path):
    """(path or None, certainly bad) of a --config file."""
    kind = draw(st.sampled_from(["mutate"] * 10 + ["none"] * 8 + [
        "missing", "folder", "loop", "fifo", "binary", "latin1", "invalid", "empty", "big",
        "unknown_section", "not_a_table"]))
    path = folder / "c.toml"
    if kind == "none":
        return None, False
    if kind == "mutate":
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
             "--duration": ["0.05", "0.2", "0.5", "1"]}


def number_text(opt):
    return st.one_of(st.sampled_from(PLAUSIBLE.get(opt, ["14"])),
                     st.sampled_from(PLAUSIBLE.get(opt, ["14"])),
                     st.sampled_from(NASTY_TEXT),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr))


@st.composite
def out_path(draw, folder: Path, kind: str):
    choice = draw(st.sampled_from(["good", "good", "missing_parent", "folder", "wrong_suffix",
                                   "file_for_dir", "empty"]))
    if choice == "good":
        return str(folder / ("run.nc" if kind == "file" else "outdir"))
    if choice == "missing_parent":
        return str(folder / "no" / "such" / ("run.nc" if kind == "file" else "d"))
    if choice == "folder":
        return str(folder)
    if choice == "wrong_suffix":
        return str(folder / "run.txt")
    if choice == "file_for_dir":
        (folder / "afile").write_text("x")
        return str(folder / "afile")
    return ""


@st.composite
def cli_input(draw, folder: Path):
    """(argv, certainly bad) of one command line."""
    cmd = draw(st.sampled_from(["check"] * 4 + ["equilibrium", "modes", "modes", "simulate",
                                                "simulate", "sweep"]))
    argv = [cmd]
    cfg, bad = draw(config_file(folder))
    if cfg is not None:
        argv += ["--config", cfg]
    opts = {"check": [], "equilibrium": [], "modes": ["--v", "--mmf", "--dof"],
            "simulate": ["--v", "--mmf", "--z0-mm", "--duration", "--dof", "--model", "--out"],
            "sweep": ["--v", "--mmf", "--z0-mm", "--duration", "--workers", "--scheduler",
                      "--out"]}[cmd]
    chosen = draw(st.lists(st.sampled_from(opts), unique=True, max_size=3)) if opts else []
    if cmd == "simulate" and "--duration" not in chosen:  # mostly short runs, so some succeed
        chosen.append("--duration")
    for opt in chosen:
        if opt == "--dof":
            argv += [opt, draw(st.sampled_from(["3", "6", "4", "x"]))]
        elif opt == "--model":
            argv += [opt, draw(st.sampled_from(["table", "mean", "coupled", "magic"]))]
        elif opt == "--out":
            argv += [opt, draw(out_path(folder, "file" if cmd == "simulate" else "dir"))]
        elif opt == "--workers":
            argv += [opt, draw(st.sampled_from(["1", "2", "0", "-1", "10000000", "x"]))]
        elif opt == "--scheduler":
            argv += [opt, draw(st.sampled_from(["tcp://127.0.0.1:9", "tcp://x:y", "", "inproc://"]))]
        else:
            argv += [opt, draw(number_text(opt))]
    if cmd in ("check", "equilibrium", "modes", "simulate") and draw(st.booleans()):
        argv.append("--json")
    if cmd == "sweep" and "--out" not in argv:
        argv += ["--out", str(folder / "sweep")]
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
