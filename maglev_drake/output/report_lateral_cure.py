"""Report section "The lateral cure": the designs of ``design --optimize --dof 6``.

The designs take ~30 min to search (two variants x 11 speeds, surrogate response per speed, then
the exact moving-frame route), too long for the report itself: they are stored with the command
that made them in ``analyses/results/lateral_design_<variant>.json`` (variants ``guided``: the
guide wheels on, unconnected coils; ``cross``: no guide wheels, cross-connected null-flux
guidance, :data:`maglev_drake.studies.optimize.VARIANTS`). The section tabulates per variant the
lateral keys, the least damping ratio and worst growth rate of every mode over the speeds (exact
route), the least zeta of each named mode, the speeds where no passive lateral spring can help
(the locked bogies statically unstable) and the guide-wheel stiffness those speeds would need.
A root the moving-frame route leaves unresolved is checked by Floquet of the two-wall Drake
diagram at its speed, stored as ``lateral_design_<variant>_floquet.json`` with its command.
``quick``: the same table from the same files (reading them is cheap); without them the section
names the command to run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from maglev_drake.config import Config

RESULTS = Path(__file__).resolve().parents[2] / "analyses" / "results"
VARIANT_TEXT = {"guided": "guide wheels, unconnected coils",
                "cross": "no guide wheels, cross-connected coils"}
COMMAND = ("maglev-drake design --optimize --dof 6 --v 10:30:2 --mmf 310 "
           "--out analyses/results")


def load_designs(folder: Path = RESULTS) -> dict:
    """{variant: stored result} of the variants found in ``folder``."""
    out = {}
    for key in VARIANT_TEXT:
        p = Path(folder) / f"lateral_design_{key}.json"
        if p.exists():
            out[key] = json.loads(p.read_text())
    return out


def _fmt(x, spec: str) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def design_rows(key: str, d: dict) -> list[str]:
    """Markdown table rows of one variant: its keys, margins and per-mode least zeta."""
    ex, v = d["exact"], d["values"]
    keys = (f"k_y {v['suspension.k_y'] / 1e3:.0f} kN/m, c_y {v['suspension.c_y'] / 1e3:.2f} "
            f"kN s/m, k_roll {v['suspension.k_roll'] / 1e3:.0f} kN m/rad, c_roll "
            f"{v['suspension.c_roll'] / 1e3:.1f} kN m s/rad")
    rows = [f"| {VARIANT_TEXT[key]} | {keys} | {_fmt(ex['worst_sigma_per_s'], '+.3f')} | "
            f"{_fmt(ex['min_zeta'], '.4f')} | {'yes' if ex['all_decay'] else 'no'} |"]
    modes = ", ".join(f"{n} {_fmt(m['min_zeta'], '.3f')}" for n, m in ex["modes"].items())
    rows.append(f"|  | least zeta per mode: {modes} | | | |")
    if ex["no_mode"]:
        rows.append("|  | no mode: " + ", ".join(f"{r['name']} at {r['v_mps']:g} m/s"
                                                for r in ex["no_mode"]) + " | | | |")
    return rows


def load_floquet(key: str, folder: Path = RESULTS) -> dict | None:
    """The stored Floquet check of variant ``key``'s unresolved roots, or None."""
    p = Path(folder) / f"lateral_design_{key}_floquet.json"
    return json.loads(p.read_text()) if p.exists() else None


def floquet_lines(key: str, check: dict) -> list[str]:
    """One paragraph: the Floquet modes at the speeds the moving-frame route left open."""
    rows = [(r["v_mps"], m) for r in check["results"] for m in r["modes"]]
    worst = max(m["sigma_per_s"] for _, m in rows)
    speeds = ", ".join(f"{r['v_mps']:g}" for r in check["results"])
    return ["", f"{VARIANT_TEXT[key]}, the unresolved root checked by Floquet of the two-wall "
            f"Drake diagram at {speeds} m/s (`{check['command']}`): {len(rows)} lateral modes, "
            f"{'every one decays' if worst < 0 else 'not every one decays'} (worst sigma "
            f"{worst:+.3f} 1/s; " + ", ".join(f"{m['name']} {m['sigma_per_s']:+.2f}"
                                               for _, m in rows) + ")."]


def section_lines(designs: dict) -> list[str]:
    """Markdown of the section."""
    lines = ["", "## The lateral cure (lateral and roll suspension)", ""]
    if not designs:
        return lines + [f"No stored lateral designs: run `{COMMAND}` (~30 min) and reproduce "
                        "again."]
    any_d = next(iter(designs.values()))
    lines += [f"`{any_d['command']}`: per variant the lateral suspension keys (per bogie and "
              "side k_y, c_y; per bogie k_roll, c_roll) that maximise the least damping ratio, "
              f"judged by the exact moving-frame route over {any_d['speeds_mps'][0]:g}-"
              f"{any_d['speeds_mps'][-1]:g} m/s at {any_d['mmf_kat']:g} kAt (every mode: heave, "
              "pitch, sway, roll, yaw and the bogies').", "",
              "| variant | design | worst sigma (1/s) | least zeta | every mode decays |",
              "|---|---|---:|---:|:---:|"]
    for key, d in designs.items():
        lines += design_rows(key, d)
    for key in designs:
        check = load_floquet(key)
        if check:
            lines += floquet_lines(key, check)
    for key, d in designs.items():
        bad = d.get("statically_unstable_mps") or []
        if bad:
            w = d.get("wheel_stiffness_needed") or {}
            need = w.get("per_wheel_n_per_m")
            lines += ["", f"{VARIANT_TEXT[key]}: at {', '.join(f'{v:g}' for v in bad)} m/s the "
                      "vehicle with its bogies locked to the body is statically unstable "
                      "laterally, and no lateral spring changes that (a motion with every bogie "
                      "at rest relative to the body sees the rigid vehicle's K(0)), nor any "
                      "damper, a skyhook included (a static instability needs a stiffness); "
                      "guide wheels "
                      f"of {_fmt(need, '.3g')} N/m each at the reference wheels' places would "
                      "hold it statically."]
    return lines


def lateral_cure_section(cfg: Config, out: Path, res: dict, quick: bool) -> None:
    """The report's section hook (``output.report.SECTIONS``): the stored designs' table
    appended to ``out/report.md``, their summary in ``res["lateral_cure"]``. ``cfg`` and
    ``quick`` do not change it (the designs are the stored ones, module docstring)."""
    designs = load_designs()
    res["lateral_cure"] = {k: {"values": d["values"], "worst_sigma_per_s":
                               d["exact"]["worst_sigma_per_s"],
                               "min_zeta": d["exact"]["min_zeta"]} for k, d in designs.items()}
    with open(Path(out) / "report.md", "a") as f:
        f.write("\n".join(section_lines(designs)) + "\n")
