"""The Validation page, computed at build time: nothing on it is typed by hand.

1. The paper's claims: the report's own stages (:mod:`maglev_drake.output.report`: force tables,
   modes, beat runs, the 189-case table sweep) judged by :func:`maglev_drake.output.claims.
   evaluate_claims`, the function ``make reproduce`` uses.
2. Independent checks, computed now with the test suite's own oracles (imported from
   ``tests/``): closed-form inductance against magpylib's Biot-Savart field and Neumann's
   double integral, Drake's ``Linearize`` against the hand 2-DOF eigen solution, the
   electromechanical modes three ways (moving-frame H(Omega), Floquet of the Drake diagram,
   free vibration of the same diagram).
3. Results of the analyses committed in ``analyses/results/`` (calibration, input fuzzing,
   resumed sweeps), read from their JSON.
4. The catalogue of the test suite: every test module's docstring and its tests, read from
   ``tests/`` (what each checks; tolerances are asserted there).
"""

from __future__ import annotations

import ast
import contextlib
import io
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def paper_claims(cfg, work: Path) -> tuple[list[str], dict]:
    from maglev_drake.output.claims import BEAT_CASE, claims_table, evaluate_claims
    from maglev_drake.output.report import stage_beat, stage_modes, stage_sweep, write_forces

    t0 = time.perf_counter()
    res = {"forces": write_forces(cfg, work / "forces", progress=False), "modes": stage_modes(cfg)}
    m = next(r for r in res["modes"] if (r["v_mps"], r["mmf_kat"]) == (BEAT_CASE["v"],
                                                                       BEAT_CASE["mmf"]))
    modal_hz = [mm["freq_hz"] for mm in m["modes"]]
    res["beat"] = stage_beat(cfg, work, modal_hz, cfg.numerics.duration)
    res["sweep"] = stage_sweep(cfg, work, False, cfg.numerics.duration)
    claims = evaluate_claims(res)
    lines = ["## The paper's claims", "",
             f"The stages of `make reproduce` (force tables, modes, the beat runs of "
             f"{cfg.numerics.duration:g} s, the {np.asarray(res['sweep']['status']).size}-case "
             f"table sweep) run by this build in {time.perf_counter() - t0:.0f} s, judged by "
             "`maglev_drake.output.claims.evaluate_claims`: "
             f"**{sum(c['holds'] for c in claims)} of {len(claims)} claims hold**.", "",
             *claims_table([{k: v.replace("|", "\\|") if isinstance(v, str) else v
                              for k, v in c.items()} for c in claims]), ""]
    return lines, res


def beat_comparison(res: dict) -> list[str]:
    """The table and coupled beat runs side by side, and their ride comfort (the report's
    comfort lines, :mod:`maglev_drake.output.report_scenarios`)."""
    from maglev_drake.output.report_scenarios import _comfort_lines

    t, c = res["beat"]["table"], res["beat"]["coupled"]

    def row(label, get, fmt):
        vals = []
        for d in (t, c):
            try:
                vals.append(fmt.format(get(d)))
            except (KeyError, TypeError):
                vals.append("—")
        return f"| {label} | {vals[0]} | {vals[1]} |"

    return ["## The coupled model against the paper's decoupled table model", "",
            "Same vehicle, v = 14 m/s, 310 kAt, z(0) = 40 mm, 10 s (the report's beat runs).", "",
            "| | table (paper's method) | coupled (coil currents as state) |", "|---|---|---|",
            row("z_mean (mm)", lambda d: 1e3 * d["z_mean"], "{:.2f}"),
            row("z_amp (mm)", lambda d: 1e3 * d["z_amp"], "{:.2f}"),
            row("pitch_mean (mrad)", lambda d: 1e3 * d["pitch_mean"], "{:.2f}"),
            row("pitch_amp (mrad)", lambda d: 1e3 * d["pitch_amp"], "{:.2f}"),
            row("modal peaks of z'' (Hz)", lambda d: ", ".join(
                f"{p['freq_hz']:.3f}" for p in sorted(d["modal_peaks"]["z_ddot"],
                                                       key=lambda p: p["freq_hz"])), "{}"),
            row("beat frequency of z (Hz)", lambda d: d["beat_hz"]["z"], "{:.3f}"),
            row("envelope growth rate of z (1/s)", lambda d: d["envelope_rate_per_s"]["z"],
                "{:+.4f}"),
            row("mean F_x, both sides (N; drag < 0)", lambda d: d["drag_mean_n"], "{:.0f}"),
            row("mean Joule power, both sides (kW)", lambda d: 1e-3 * d["joule_power_mean_w"],
                "{:.1f}"), "", *_comfort_lines(res["beat"])]


def stability_section(cfg, work: Path) -> list[str]:
    """The report's stability section (:mod:`maglev_drake.output.report_stability`)."""
    from maglev_drake.output.report_stability import section_lines, stage_stability

    return section_lines(stage_stability(cfg, work / "stability"))


def modes_check(res: dict) -> list[str]:
    rows = res["modes"]
    diff = max(_rel(a["freq_hz"], b) for r in rows for a, b in zip(r["modes"], r["hand_freq_hz"]))
    f1 = [r["modes"][0]["freq_hz"] for r in rows]
    f2 = [r["modes"][1]["freq_hz"] for r in rows]
    return ["### Drake `Linearize` against the hand 2-DOF eigen solution", "",
            f"Mean-force model at the {len(rows)} (v, MMF) of the paper: f1 = {min(f1):.3f}–"
            f"{max(f1):.3f} Hz, f2 = {min(f2):.3f}–{max(f2):.3f} Hz; largest relative "
            f"difference between the two routes **{diff:.1e}** (`tests/test_modes.py`).", ""]


def inductance_check(root: Path) -> list[str]:
    sys.path.insert(0, str(root / "tests"))
    try:
        import test_inductance as ti
    finally:
        sys.path.pop(0)
    from maglev_drake.em import inductance as ind

    mag, neu = [], []
    for dx, dy, dz, w1, h1, w2, h2 in ti.random_geometries(5, dy_range=(0.05, 0.3), seed=7):
        m = ind.rect_mutual(dx, dy, dz, w1, h1, w2, h2, grad=False)
        loop1 = ti.corners((0, 0, 0), w1, h1)
        mag.append(_rel(m, ti.magpylib_flux(loop1, (dx, dy, dz), w2, h2, panel=abs(dy) / 2)))
        n, scale = ti.neumann(loop1, ti.corners((dx, dy, dz), w2, h2), panel=abs(dy) / 2)
        neu.append(abs(m - n) / scale)
    return ["### Mutual inductance: closed form against two independent integrals", "",
            "Five random pairs of rectangular loops (the test suite's seeded geometries): the "
            "closed-form sum over edge pairs (`em/inductance.py`) against the flux of "
            "magpylib's Biot–Savart field through the other loop (Gauss–Legendre panels) and "
            "against Neumann's double line integral.", "",
            "| oracle | largest difference |", "|---|---|",
            f"| magpylib flux (relative) | {max(mag):.1e} |",
            f"| Neumann integral (relative to the sum of edge terms) | {max(neu):.1e} |", "",
            "(`tests/test_inductance.py`)", ""]


def three_ways(cfg) -> list[str]:
    from maglev_drake.studies.floquet import floquet_modes
    from maglev_drake.studies.free_vibration import free_vibration
    from maglev_drake.studies.stability import harmonic_modes

    v, mmf = 14.0, 310.0
    h = harmonic_modes(cfg, v, mmf)
    fl = floquet_modes(cfg, v, mmf)
    fv = free_vibration(cfg, v, mmf, duration=10.0, floquet=fl)
    lines = ["### Electromechanical modes three ways (14 m/s, 310 kAt)", "",
             "The moving-frame H(Ω) route (numpy, no Drake, no time stepping), the Floquet "
             "analysis of the coupled Drake diagram (monodromy over one coil period) and a "
             "10 s free vibration of the same diagram fitted by the matrix pencil.", "",
             "| route | f1 (Hz) | σ1 (1/s) | f2 (Hz) | σ2 (1/s) |", "|---|---|---|---|---|"]
    for name, modes in (("moving-frame H(Ω), `stability.harmonic_modes`", h),
                        ("Floquet, `floquet.floquet_modes`", fl.modes),
                        ("free vibration, `free_vibration.free_vibration`", fv.modes)):
        a, b = modes[:2]
        lines.append(f"| {name} | {a['f_hz']:.5f} | {a['sigma_per_s']:+.5f} | {b['f_hz']:.5f} "
                     f"| {b['sigma_per_s']:+.5f} |")
    df = max(_rel(a["f_hz"], b["f_hz"]) for a, b in zip(h, fl.modes))
    ds = max(_rel(a["sigma_per_s"], b["sigma_per_s"]) for a, b in zip(h, fl.modes))
    return lines + ["", f"H(Ω) against Floquet: f to **{df:.1e}**, σ to **{ds:.1e}** relative "
                    "(`tests/test_three_way_modes.py`, `tests/test_floquet.py`).", ""]


def analyses(root: Path) -> list[str]:
    res = root / "analyses" / "results"
    cal = json.loads((res / "calibration.json").read_text())
    fz = json.loads((res / "fuzz_inputs.json").read_text())
    rk = json.loads((res / "resume_kills.json").read_text())
    z = cal["model_z0_mm"]["300kAt"]
    return ["## Committed analyses", "",
            "| analysis | result |", "|---|---|",
            f"| calibration (`analyses/calibrate.py`): two parameters fitted to the paper's "
            f"z0 at 300 kAt | lateral gap {cal['lateral_gap_m'] * 1e3:.2f} mm, τ = "
            f"{cal['time_constant_s'] * 1e3:.2f} ms; z0 = "
            + ", ".join(f"{x:.2f}" for x in z) + " mm against "
            + ", ".join(f"{x:g}" for x in cal["target_z0_mm_300kAt"]) + " mm |",
            f"| input contract fuzzing (`analyses/fuzz_inputs.py`) | {fz['inputs']} inputs, "
            f"**{fz['violations']} violations**; exit codes "
            + ", ".join(f"{k}: {v}" for k, v in sorted(fz["exit"].items())) + " |",
            f"| resumed sweeps (`analyses/resume_kills.py`) | {rk['kills']} {rk['model']} "
            f"sweeps killed at random and resumed: {rk['bitwise_identical']} bitwise "
            "identical to the uninterrupted one |", ""]


def _plain_markdown(text: str) -> str:
    """``text`` with ``$`` and ``<`` escaped outside code spans (no math, no HTML)."""
    parts = re.split(r"(`+[^`]*`+)", text)
    return "".join(p if p.startswith("`") else p.replace("$", "\\$").replace("<", "&lt;")
                   for p in parts)


def catalogue(root: Path) -> list[str]:
    lines = ["## Every check of the test suite", "",
             "Read from `tests/` by this build: each module's docstring and its tests "
             "(tolerances and their reasons are in the tests).", ""]
    for path in sorted((root / "tests").glob("test_*.py")):
        tree = ast.parse(path.read_text())
        doc = (ast.get_docstring(tree) or "").strip()
        tests = [n for n in tree.body if isinstance(n, ast.FunctionDef)
                 and n.name.startswith("test_")]
        lines += [f"### `tests/{path.name}` ({len(tests)} tests)", ""]
        if doc:
            lines += ["```text", doc, "```", ""]
        for t in tests:
            first = (ast.get_docstring(t) or "").strip().split("\n\n")[0].replace("\n", " ")
            first = _plain_markdown(first)
            lines.append(f"- `{t.name}`" + (f": {first}" if first else ""))
        lines.append("")
    return lines


def page(root: Path) -> str:
    from maglev_drake.config import load_config

    cfg = load_config()
    # the report's stages draw progress bars on stderr (a command's progress): not in the log
    # of the build, which sets TQDM_DISABLE (a bar asked for explicitly overrides it)
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()):
        claims, res = paper_claims(cfg, Path(tmp))
        stability = stability_section(cfg, Path(tmp))
    lines = ["<!-- generated by docs/_scripts/validation.py at build time -->", "",
             f"Computed {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC by this build.", "",
             *claims, *beat_comparison(res), *stability,
             "## Independent checks, computed by this build", "",
             *modes_check(res), *inductance_check(root), *three_ways(cfg),
             *analyses(root), *catalogue(root)]
    return "\n".join(lines) + "\n"
