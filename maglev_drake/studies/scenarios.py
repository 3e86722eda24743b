"""Fault and guideway scenarios of the coupled model: SCM quench and ground-coil irregularity.

**Quench** (:class:`Quench`, ``simulate --quench SCM:T_Q[:TAU]``): SCM k's current decays from
its MMF to 0 as exp(-(t - t_q)/tau) from t_q (default tau = 0.5 s; a real HTS quench takes
seconds), fed to the coil-current system's ``scm_currents`` input by
:class:`maglev_drake.dynamics.systems.quench_source.QuenchSource`. The coupled model keeps left
= right, so "SCM k" is the pair k of both sides. :func:`quench_metrics` reduces a run to: the
mean height and pitch before (the 2 s before t_q) and after (the last ``settle_s`` of the record,
once the current has decayed), the peak heave and pitch excursions from the pre-quench means,
whether an SCM touched down (the run then stops, status ``"touchdown"``), and the peak change
of the drag (reported as a positive force, -F_x of both sides) from its pre-quench mean. The runs
of every single-SCM quench are :func:`maglev_drake.studies.quench_runs.quench_study`'s (this
module imports no run loop, so that the runs can import its parsers).

**Irregularity** (``simulate --coil-offsets-mm SIGMA[:SEED]`` or ``--coil-offsets FILE.csv``):
each ground coil j of the line is shifted vertically by delta_j (paper z down), drawn
independently from N(0, sigma^2) with a seeded generator (numpy default_rng(seed)), or read
from a CSV whose header names its columns: ``offset_mm`` and optionally ``coil`` (the coil
index, 0 = the rearmost coil of the line; without it the rows are coils 0, 1, ...; coils not
listed stay at 0; :func:`read_offsets`). Both sides get the same offsets (left = right).
The coupled model uses M_jk = M(x_k - x_j, z_k - delta_j) exactly. The table model has no
coils; its approximation (:class:`maglev_drake.em.coil_offsets.OffsetProfile`) shifts each
SCM's table height by the offset interpolated linearly between the two coils around it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maglev_drake.config import Config, ConfigError

QUENCH_TAU_S = 0.5


@dataclass(frozen=True)
class Quench:
    """SCM ``scm`` (1-based, front to rear, both sides) quenches at ``t_q`` s, decay ``tau`` s."""

    scm: int
    t_q: float
    tau: float = QUENCH_TAU_S


def parse_quench(text: str, n_scm: int) -> Quench:
    """``"SCM:T_Q[:TAU]"`` -> :class:`Quench`; :class:`ConfigError` for anything else."""
    form = f"must be SCM:T_Q[:TAU] with SCM in 1..{n_scm}, T_Q >= 0 s and TAU > 0 s"
    parts = str(text).split(":")
    try:
        scm = int(parts[0])
        t_q = float(parts[1])
        tau = float(parts[2]) if len(parts) == 3 else QUENCH_TAU_S
    except (ValueError, IndexError):
        raise ConfigError("--quench", text, form) from None
    if len(parts) > 3 or not (1 <= scm <= n_scm and math.isfinite(t_q) and t_q >= 0
                              and math.isfinite(tau) and tau > 0):
        raise ConfigError("--quench", text, form)
    return Quench(scm, t_q, tau)


def random_offsets(sigma_mm: float, seed: int, n_coils: int) -> np.ndarray:
    """Offsets delta_j (m) drawn from N(0, sigma^2), ``numpy.random.default_rng(seed)``."""
    return 1e-3 * sigma_mm * np.random.default_rng(seed).standard_normal(n_coils)


def parse_offsets(text: str, n_coils: int) -> np.ndarray:
    """``"SIGMA[:SEED]"`` (mm, seed default 0) -> offsets (m) for ``n_coils`` coils."""
    form = "must be SIGMA[:SEED] with SIGMA >= 0 mm (at most 20) and SEED an integer >= 0"
    parts = str(text).split(":")
    try:
        sigma = float(parts[0])
        seed = int(parts[1]) if len(parts) == 2 else 0
    except (ValueError, IndexError):
        raise ConfigError("--coil-offsets-mm", text, form) from None
    if len(parts) > 2 or not (math.isfinite(sigma) and 0 <= sigma <= 20 and seed >= 0):
        raise ConfigError("--coil-offsets-mm", text, form)
    return random_offsets(sigma, seed, n_coils)


OFFSET_COLUMNS = ("coil", "offset_mm")
OFFSET_FILE_MAX_BYTES = 1_000_000


def _offset_rows(path) -> list[list[str]]:
    """The CSV rows of an offsets file (blank and ``#`` lines left out), header first; a
    missing, binary, non-UTF-8 or oversized file is refused."""
    key = "--coil-offsets"
    p = Path(path)
    if not p.is_file():
        raise ConfigError(key, str(path), "must be an existing CSV file")
    if p.stat().st_size > OFFSET_FILE_MAX_BYTES:
        raise ConfigError(key, str(path), f"is over {OFFSET_FILE_MAX_BYTES // 1000} kB: "
                                          "not an offsets CSV")
    data = p.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = None
    if text is None or "\x00" in text:
        raise ConfigError(key, str(path), "is not a text (UTF-8) CSV file")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return [[c.strip() for c in r] for r in csv.reader(lines)]


def read_offsets(path, n_coils: int) -> np.ndarray:
    """Offsets (m) from a CSV with a header naming its columns: ``offset_mm`` (mm, paper z
    down) and optionally ``coil`` (the coil index, 0 = the rearmost coil of the line, each at
    most once); without ``coil`` the rows are coils 0, 1, 2, ... Coils not listed get 0.
    Blank lines and lines starting with ``#`` are ignored."""
    key = "--coil-offsets"
    rows = _offset_rows(path)
    form = (f"must be a CSV whose first line names the columns {OFFSET_COLUMNS[1]} and "
            f"optionally {OFFSET_COLUMNS[0]} (coil index 0..{n_coils - 1})")
    if not rows or not set(rows[0]) <= set(OFFSET_COLUMNS) or "offset_mm" not in rows[0] \
            or len(set(rows[0])) != len(rows[0]):
        raise ConfigError(key, str(path), f"{form}; its header is {rows[0] if rows else []!r}")
    head, body = rows[0], rows[1:]
    if not 0 < len(body) <= n_coils:
        raise ConfigError(key, str(path), f"must list 1..{n_coils} coils, has {len(body)} rows")
    out = np.zeros(n_coils)
    seen = set()
    for k, r in enumerate(body):
        where = f"row {k + 1} after the header ({','.join(r)!r})"
        if len(r) != len(head):
            raise ConfigError(key, str(path), f"{where} has {len(r)} fields, the header "
                                              f"{len(head)}")
        rec = dict(zip(head, r))
        try:
            j = int(rec["coil"]) if "coil" in rec else k
            mm = float(rec["offset_mm"])
        except ValueError:
            raise ConfigError(key, str(path), f"{where}: coil must be an integer and "
                                              "offset_mm a number") from None
        if not 0 <= j < n_coils or j in seen:
            raise ConfigError(key, str(path), f"{where}: coil {j} "
                              + ("appears twice" if j in seen else f"is not in 0..{n_coils - 1}"))
        if not (math.isfinite(mm) and abs(mm) <= 50):
            raise ConfigError(key, str(path), f"{where}: offset must be finite, at most 50 mm")
        seen.add(j)
        out[j] = mm
    return 1e-3 * out


def line_coils(cfg: Config) -> tuple[float, int]:
    """(x of coil 0 (m), number of coils) of the coupled model's line."""
    from maglev_drake.em.coupled_model import coupled_model

    line = coupled_model(cfg, 1.0).line
    return line.x_first, line.n_coils


def quench_metrics(ds, t_q: float, settle_s: float = 3.0) -> dict:
    """Before/after means, peak excursions, touchdown and peak drag change of a quench run."""
    t = ds.time.values
    z, pitch = ds.z.values, ds.pitch.values
    before = (t >= max(0.0, t_q - 2.0)) & (t < t_q)
    after = t >= t_q
    touchdown = ds.attrs.get("status") == "touchdown"
    settled = t >= t[-1] - settle_s
    z_b, p_b = float(z[before].mean()), float(pitch[before].mean())
    out = {"t_q_s": float(t_q), "status": str(ds.attrs.get("status")),
           "touchdown": bool(touchdown),
           "t_end_s": float(t[-1]),
           "z_mean_before_m": z_b, "pitch_mean_before_rad": p_b,
           "z_mean_after_m": None if touchdown else float(z[settled].mean()),
           "pitch_mean_after_rad": None if touchdown else float(pitch[settled].mean()),
           "peak_heave_excursion_m": float(np.abs(z[after] - z_b).max()),
           "peak_pitch_excursion_rad": float(np.abs(pitch[after] - p_b).max())}
    if "drag" in ds:
        d = ds.drag.values
        d_b = float(d[before].mean())
        k = int(np.argmax(np.abs(d[after] - d_b)))
        out.update(drag_mean_before_n=-d_b, peak_drag_change_n=-float(d[after][k] - d_b))
    return out


def spectrum_change(perfect, irregular, v: float, pitch: float, band=(3.0, 30.0)) -> dict:
    """How z_ddot changes from a perfect line to an irregular one: r.m.s., the amplitude of
    Sperling Wz and ISO a_w at the body origin, the 1st and 2nd passing harmonics n v/p, the
    largest modal peak (1-4 Hz), and the median
    spectral amplitude in ``band`` (the floor between the lines: random offsets break the
    line's periodicity and spread excitation over all frequencies), over the time both records
    cover (``duration_s``). Amplitudes in m/s^2
    (:func:`maglev_drake.studies.spectra.amplitude_spectrum`)."""
    from maglev_drake.studies.comfort import iso_aw, sperling_wz
    from maglev_drake.studies.spectra import amplitude_spectrum, sample_rate

    out = {}
    n = min(perfect.sizes["time"], irregular.sizes["time"])  # a run may stop early
    for name, ds in (("perfect", perfect), ("irregular", irregular)):
        ds = ds.isel(time=slice(0, n))
        a = ds.z_ddot.values
        f, amp = amplitude_spectrum(a, sample_rate(ds))
        row = {"z_ddot_rms": float(np.sqrt(np.mean((a - a.mean()) ** 2))),
               "iso_aw_centre": iso_aw(a, sample_rate(ds)),
               "sperling_wz_centre": sperling_wz(a, sample_rate(ds))}
        for order in (1, 2):
            near = np.abs(f - order * v / pitch) < 0.5
            row[f"harmonic{order}_amp"] = float(amp[near].max())
        modal = (f > 1.0) & (f < 4.0)
        row["modal_peak_amp"] = float(amp[modal].max())
        row["modal_peak_hz"] = float(f[modal][np.argmax(amp[modal])])
        row["floor_amp"] = float(np.median(amp[(f >= band[0]) & (f <= band[1])]))
        out[name] = row
    out["band_hz"] = list(band)
    out["duration_s"] = float(perfect.time[n - 1] - perfect.time[0])
    return out


def _no_trim_reason(cfg: Config, curves, scm: int) -> str:
    """Why the mean-force model without SCM pair ``scm`` has no static trim, in a few words:
    the other pairs cannot lift the weight at any height of the grid (level body), or they
    can, but no pitch within the grid balances the moment the missing pair leaves."""
    veh = cfg.vehicle
    weight = veh.mass * veh.gravity
    n = len(veh.scm_x)
    lift = np.array([-2.0 * curves.force(np.full(n, z)).sum() for z in curves.z])
    lo, hi = 1e3 * curves.z[0], 1e3 * curves.z[-1]
    if lift.max() < weight:
        return (f"the other {n - 1} SCM pairs lift at most {lift.max() / 1e3:.1f} kN "
                f"(level, {lo:g}-{hi:g} mm), under the weight {weight / 1e3:.1f} kN")
    return (f"the other {n - 1} SCM pairs lift the weight, but no pitch with every SCM within "
            f"{lo:g}-{hi:g} mm balances the moment without SCM {scm}")


def quench_trim(cfg: Config, v: float, mmf_kat: float, scm: int) -> dict:
    """Static trim of the mean-force model with SCM pair ``scm`` carrying nothing (its current
    fully decayed): where the vehicle would settle if it did not touch down on the way.
    ``z_eq_m``/``pitch_eq_rad`` None when no trim exists within the force grid;
    ``max_scm_height_m`` against ``cfg.vehicle.touchdown_z`` tells whether it is levitated."""
    from maglev_drake.dynamics.mean_levitation import MeanForceCurves, curves_for
    from maglev_drake.dynamics.frames import scm_heights
    from maglev_drake.studies.modes import trim

    c = curves_for(cfg, v, mmf_kat)
    f = c.f_mean.copy()
    f[scm - 1] = 0.0
    curves = MeanForceCurves(c.z, f)
    try:
        z, p = trim(cfg, curves)
    except ValueError:
        return {"z_eq_m": None, "pitch_eq_rad": None, "max_scm_height_m": None,
                "levitated": False, "reason": _no_trim_reason(cfg, curves, scm)}
    h = float(np.max(scm_heights(z, p, cfg.vehicle.scm_x)))
    return {"z_eq_m": z, "pitch_eq_rad": p, "max_scm_height_m": h,
            "levitated": h < cfg.vehicle.touchdown_z, "reason": ""}
