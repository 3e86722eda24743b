"""Steady-state force tables F_z,i(x, z), F_x,i(x, z) per SCM and their Fourier decomposition.

The vehicle runs at constant speed v with its body origin at height z (paper, down) and zero
pitch over an infinite line of identical figure-eight coils at pitch p (paper §2.3, Fig. 5).
With a diagonal L each coil obeys, in the vehicle position s = x_vehicle - x_coil (ds = v dt),

    di/ds = -i / (v tau) - (1/L) sum_l I_l dM/dx(s + X_l, z)

so its current is a superposition of one kernel i1(s; v, z), the response to a single unit SCM
current, shifted by each SCM's position X_l and scaled by its current I_l. The kernel is
integrated exactly for piecewise-linear forcing (an IIR filter). The force on SCM k is then

    F_k(x) = I_k sum_j i_j(x) dM/d(x, y, z)(x + X_k - x_j, z),   periodic in x with period p,

evaluated on x in [0, p). Since F is quadratic in the MMF, tables are computed for 1 A and
scaled by MMF^2. Fourier decomposition (paper Eq. 15-16) on the periodic grid:

    F_z,i(x) = F_mean,i + sum_n A_n,i sin(2 pi n x / p + phi_n,i)

Steady-state power balance per side: -v sum_k <F_x,k> = (R / p) int (sum_l I_l i1(s + X_l))^2 ds
(each coil dissipates its whole passage energy, v/p coils are passed per second).

``line_forces`` gives the run along a finite line with the start transient (coil currents zero at
t = 0): a coil's response from zero is i1(s) - exp(-(s - s0)/(v tau)) i1(s0).

Tables are cached on disk as NetCDF (xarray), keyed by a hash of every input they depend on.
Forces are per SCM on ONE side (left = right: the sides are not connected), paper sign.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from maglev_drake import __version__
from maglev_drake.em.circuit import CoilParameters, coil_parameters, coupling
from maglev_drake.config import Config, check_mmf, check_speed

# Coils farther than this beyond the SCM-coil overlap are left out (the figure-eight coupling
# falls off like a quadrupole; tests/test_force_tables.py checks that doubling it is invisible).
FRONT_MARGIN = 2.0
TABLE_FORMAT = 1


def _kernel_grid(cfg: Config, par: CoilParameters) -> np.ndarray:
    h = cfg.numerics.kernel_step
    s0 = -(par.reach + FRONT_MARGIN)
    n = int(np.ceil((cfg.numerics.kernel_span - s0) / h)) + 1
    return s0 + h * np.arange(n)


def current_kernel(par: CoilParameters, v: float, z, s: np.ndarray) -> np.ndarray:
    """Coil current i1(s) (A per SCM ampere) for a single SCM passing at speed v, height z.

    ``z`` may be an array (batch over heights, shape (nz,)); ``s`` is a uniform grid starting
    where the coupling is negligible. Exact for forcing linear between grid points.
    """
    z = np.atleast_1d(np.asarray(z, float))
    _, dMx, _, _ = coupling(par, s[None, :], z[:, None])
    return relaxation_filter(-dMx / par.L, 1.0 / (v * par.tau), s[1] - s[0])


def relaxation_filter(f: np.ndarray, a: float, h: float) -> np.ndarray:
    """Solve di/ds = -a i + f(s), i = 0 before the first sample, along the last axis.

    Exact for f linear between samples spaced h: i[n+1] = e i[n] + b0 f[n+1] + b1 f[n]
    (:func:`relaxation_coefficients`).
    """
    b0, b1, e = relaxation_coefficients(a, h)
    from scipy.signal import lfilter  # (scipy.signal takes ~1 s to import: only when computing)

    return lfilter([b0, b1], [1.0, -e], f, axis=-1)


def relaxation_coefficients(a, h):
    """(b0, b1, e) of :func:`relaxation_filter`: e = exp(-a h), phi1 = (1 - e) / a,
    b0 = (h - phi1) / (a h), b1 = phi1 - b0."""
    e = np.exp(-a * h)
    phi1 = -np.expm1(-a * h) / a
    phi2 = (h - phi1) / (a * h)
    return phi2, phi1 - phi2, e


def _sample(kernel: np.ndarray, s0: float, h: float, s: np.ndarray) -> np.ndarray:
    """Linear interpolation of kernel (nz, ns) at points s (any shape); zero outside the grid."""
    u = (s - s0) / h
    n = kernel.shape[-1]
    k = np.floor(u).astype(int)
    w = u - k
    inside = (k >= 0) & (k < n - 1)
    kc = np.clip(k, 0, n - 2)
    out = kernel[:, kc] * (1 - w) + kernel[:, kc + 1] * w
    return np.where(inside, out, 0.0)


def _coil_currents(kernel, s0, h, s_rel, scm_x, polarity):
    """Current in coils at offsets s_rel = x_vehicle - x_coil, per unit SCM current (nz, ...)."""
    return sum(p * _sample(kernel, s0, h, s_rel + xl) for xl, p in zip(scm_x, polarity))


def steady_forces(cfg: Config, v: float, z, x=None):
    """Per-SCM forces (N per A^2 of MMF) in the periodic steady state.

    Returns dict of arrays ``fx, fy, fz`` (nz, n_scm, nx) and ``joule`` (nz,) (W per A^2), for
    heights ``z`` (m) and vehicle positions ``x`` (default: the table grid on [0, p)).
    """
    par = coil_parameters(cfg)
    veh, p = cfg.vehicle, cfg.ground.pitch
    z = np.atleast_1d(np.asarray(z, float))
    x = np.arange(cfg.numerics.x_points) * p / cfg.numerics.x_points if x is None else np.asarray(x)
    s = _kernel_grid(cfg, par)
    s0, h = s[0], s[1] - s[0]
    _, dMx, dMy, dMz = coupling(par, s[None, :], z[:, None])
    kern = relaxation_filter(-dMx / par.L, 1.0 / (v * par.tau), h)
    grads = {"fx": dMx, "fy": dMy, "fz": dMz}
    scm_x = np.asarray(veh.scm_x)
    pol = np.asarray(veh.polarity, float)
    cut = par.reach + FRONT_MARGIN
    j = np.arange(np.floor((x.min() + scm_x.min() - cut) / p),
                  np.ceil((x.max() + scm_x.max() + cut) / p) + 1)
    xj = j * p
    s_rel = x[:, None] - xj[None, :]                       # (nx, nj)
    i_coil = _coil_currents(kern, s0, h, s_rel, scm_x, pol)  # (nz, nx, nj)
    out = {k: np.empty((len(z), len(scm_x), len(x))) for k in ("fx", "fy", "fz")}
    for k, (xk, pk) in enumerate(zip(scm_x, pol)):
        for name, dM in grads.items():  # sampled on the kernel grid: exact where x aligns
            out[name][:, k] = pk * np.sum(i_coil * _sample(dM, s0, h, s_rel + xk), axis=-1)
    s_pass = np.arange(s0 - scm_x.max(), s[-1] - scm_x.min(), h)   # one coil's whole passage
    i_pass = _coil_currents(kern, s0, h, s_pass, scm_x, pol)
    out["joule"] = par.R / p * np.sum(i_pass**2, axis=-1) * h
    return out


def fourier(f: np.ndarray, n_harm: int):
    """Mean, amplitudes A_n and phases phi_n (f = mean + sum A_n sin(2 pi n x/p + phi_n))."""
    c = np.fft.rfft(f, axis=-1)
    n = f.shape[-1]
    mean = c[..., 0].real / n
    cn = c[..., 1:n_harm + 1]
    return mean, 2 * np.abs(cn) / n, np.angle(cn) + 0.5 * np.pi


# Wall time of steady_forces for the reference grids (51 heights, 180 x points, 14601 kernel
# points, 4 SCMs), one speed, measured on the 2-core reference machine under load (4.4 s).
_REF_SPEED_S = 4.4
_REF_WORK = None


def _table_work(cfg: Config) -> tuple[float, float, dict]:
    """(per-speed working-set bytes, output bytes, sizes) of :func:`compute_tables`."""
    par = coil_parameters(cfg)
    num, veh, p = cfg.numerics, cfg.vehicle, cfg.ground.pitch
    nz, nx, nscm = len(num.z_grid_mm), num.x_points, len(veh.scm_x)
    ns = (num.kernel_span + par.reach + FRONT_MARGIN) / num.kernel_step + 1
    span = max(veh.scm_x) - min(veh.scm_x)
    nj = (p + span + 2 * (par.reach + FRONT_MARGIN)) / p + 2
    # coupling, kernel, passage currents: ~21 arrays (nz, ns); coil currents and the sampled
    # gradients: ~14 arrays (nz, nx, nj); the tables fx, fy, fz and their copies: 6 per value
    work = 8.0 * (21 * nz * ns + 14 * nz * nx * nj)
    tables = 8.0 * 6 * len(num.speeds) * len(num.mmfs_kat) * nscm * nz * nx
    return work, tables, {"numerics.kernel_step": ns / 14601, "numerics.x_points": nx / 180,
                          "numerics.z_grid_mm": nz / 51, "numerics.kernel_span": ns / 14601}


def table_cost(cfg: Config) -> tuple[float, float]:
    """Estimated (peak bytes, wall seconds) of :func:`compute_tables` for ``cfg``: the arrays
    it allocates, and the reference grid's measured time scaled by the work."""
    global _REF_WORK
    if _REF_WORK is None:
        from maglev_drake.config import load_config

        _REF_WORK = _table_work(load_config())[0]
    work, tables, _ = _table_work(cfg)
    return work + tables, _REF_SPEED_S * work / _REF_WORK * len(cfg.numerics.speeds)


def check_table_cost(cfg: Config) -> None:
    """Refuse (ConfigError) tables whose estimated memory or wall time exceeds the budget of
    :mod:`maglev_drake.inputs`, naming the grid setting that grew most over the reference."""
    from maglev_drake.inputs import check_budget

    nbytes, seconds = table_cost(cfg)
    _, _, growth = _table_work(cfg)
    n = cfg.numerics
    ns = growth["numerics.kernel_step"] * 14601
    if n.kernel_span > 5.0 and n.kernel_step >= 0.0005:
        growth["numerics.kernel_step"] = 0.0
    else:
        growth["numerics.kernel_span"] = 0.0
    key = max(growth, key=growth.get)
    if growth[key] < 1.05:  # no grid grew over the reference's: the number of speeds did it
        key = "numerics.speeds"
    check_budget(key, getattr(n, key.split(".")[1]),
                 f"force tables of {len(n.speeds)} speeds x {len(n.z_grid_mm)} heights x "
                 f"{n.x_points} x points on a {ns:.3g}-point kernel grid",
                 nbytes=nbytes, seconds=seconds)


def compute_tables(cfg: Config, progress: bool = False) -> xr.Dataset:
    """All force tables of ``cfg.numerics`` (speeds x MMFs x SCMs x z grid x x grid).

    Refuses (:func:`check_table_cost`) tables beyond the memory or time budget before any work.
    """
    from tqdm.auto import tqdm

    check_table_cost(cfg)

    num, veh = cfg.numerics, cfg.vehicle
    par = coil_parameters(cfg)
    z = np.asarray(num.z_grid_mm) * 1e-3
    x = np.arange(num.x_points) * cfg.ground.pitch / num.x_points
    mmf = np.asarray(num.mmfs_kat)
    I2 = (mmf * 1e3) ** 2
    shape = (len(num.speeds), len(mmf), len(veh.scm_x), len(z), len(x))
    fx, fy, fz = (np.empty(shape) for _ in range(3))
    joule = np.empty(shape[:2] + (len(z),))
    for iv, v in enumerate(tqdm(num.speeds, desc="force tables", unit="speed",
                                disable=not progress)):
        r = steady_forces(cfg, v, z, x)
        for name, arr in (("fx", fx), ("fy", fy), ("fz", fz)):
            arr[iv] = I2[:, None, None, None] * np.moveaxis(r[name], 0, 1)[None]
        joule[iv] = I2[:, None] * r["joule"][None]
    H = num.harmonics
    mean_z, amp_z, ph_z = fourier(fz, H)
    mean_x, _, _ = fourier(fx, H)
    dims = ("v", "mmf", "scm", "z", "x")
    ds = xr.Dataset(
        {
            "fz": (dims, fz, {"units": "N", "long_name": "vertical force per SCM (down +)"}),
            "fx": (dims, fx, {"units": "N", "long_name": "longitudinal force per SCM (drag < 0)"}),
            "fy": (dims, fy, {"units": "N", "long_name": "lateral force per SCM (away from wall +)"}),
            "fz_mean": (dims[:4], mean_z, {"units": "N", "long_name": "Fourier mean of fz"}),
            "fz_amp": (dims[:4] + ("harmonic",), amp_z, {"units": "N"}),
            "fz_phase": (dims[:4] + ("harmonic",), ph_z, {"units": "rad"}),
            "fx_mean": (dims[:4], mean_x, {"units": "N", "long_name": "mean drag per SCM"}),
            "joule_power": (("v", "mmf", "z"), joule,
                            {"units": "W", "long_name": "mean Joule loss, one side"}),
        },
        coords={
            "v": ("v", np.asarray(num.speeds), {"units": "m/s"}),
            "mmf": ("mmf", mmf, {"units": "kA"}),
            "scm": ("scm", np.arange(1, len(veh.scm_x) + 1)),
            "z": ("z", z, {"units": "m", "long_name": "body-origin height, down +"}),
            "x": ("x", x, {"units": "m", "long_name": "vehicle position modulo the pitch"}),
            "harmonic": ("harmonic", np.arange(1, H + 1)),
        },
        attrs={"pitch": cfg.ground.pitch, "L": par.L, "R": par.R, "tau": par.tau,
               "scm_x": np.asarray(veh.scm_x), "key": table_key(cfg),
               "maglev_drake_version": __version__, "format": TABLE_FORMAT},
    )
    return ds


def table_key(cfg: Config) -> str:
    """Hash of everything the tables depend on (and nothing else)."""
    d = cfg.to_dict()
    used = {"scm_x": d["vehicle"]["scm_x"], "polarity": d["vehicle"]["polarity"],
            "scm": d["scm"], "front_margin": FRONT_MARGIN,
            # one side's tables depend on neither the cross-connection nor an endless line
            "ground": {k: x for k, x in d["ground"].items()
                       if k not in ("cross_connected", "endless")},
            "numerics": {k: d["numerics"][k] for k in ("z_grid_mm", "x_points", "kernel_step",
                                                        "kernel_span", "speeds", "mmfs_kat",
                                                        "harmonics")}}
    text = json.dumps(used, sort_keys=True, allow_nan=False).encode()
    return f"{TABLE_FORMAT}-{hashlib.sha256(text).hexdigest()[:16]}"


def cache_dir() -> Path:
    """``$MAGLEV_DRAKE_CACHE`` or ``~/.cache/maglev-drake``."""
    return Path(os.environ.get("MAGLEV_DRAKE_CACHE", Path.home() / ".cache" / "maglev-drake"))


def load_tables(cfg: Config, cache: Path | None = None, progress: bool = False) -> xr.Dataset:
    """The force tables of ``cfg``, from the on-disk cache or freshly computed (then cached)."""
    cache = cache_dir() if cache is None else Path(cache)
    path = cache / f"tables-{table_key(cfg)}.nc"
    try:
        st = path.stat()
    except OSError:
        st = None
    if st is not None:
        try:
            return _read_tables(str(path), st.st_mtime_ns, st.st_size).copy()
        except (OSError, ValueError):
            path.unlink(missing_ok=True)  # a damaged cache file is recomputed
    ds = compute_tables(cfg, progress=progress)
    save_atomic(ds, path)
    return ds


@functools.lru_cache(maxsize=4)
def _read_tables(path: str, mtime_ns: int, size: int) -> xr.Dataset:
    """A cache file's tables, read once per process while the file is unchanged (its key
    includes the modification time and size); callers get a shallow copy and must not modify
    the arrays in place."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def save_atomic(ds: xr.Dataset, path: Path) -> None:
    """Write NetCDF to a temporary file in the same folder, then rename over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".nc.part")
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_npy_atomic(array: np.ndarray, path: Path) -> None:
    """Write ``array`` as ``.npy`` to a temporary file in the same folder, then rename over
    ``path`` (creating the folder)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npy.part")
    try:
        with os.fdopen(fd, "wb") as f:
            np.save(f, array)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _table_config(cfg: Config, v: float) -> Config:
    """The configuration whose cache file holds the tables at speed ``v``: ``cfg`` for one of
    its speeds, else ``cfg`` with that speed alone."""
    if any(np.isclose(v, cfg.numerics.speeds)):
        return cfg
    return cfg.replace(numerics={"speeds": [float(v)]})


def ensure_tables(cfg: Config, speeds, cache: Path | None = None, progress: bool = False):
    """Make sure the cache holds the tables at every speed of ``speeds`` (computing the missing
    ones), without reading the files that exist."""
    cache = cache_dir() if cache is None else Path(cache)
    for v in speeds:
        c = _table_config(cfg, float(v))
        if not (cache / f"tables-{table_key(c)}.nc").exists():
            load_tables(c, cache, progress)


def table_for(cfg: Config, v: float, mmf_kat: float, cache: Path | None = None,
              progress: bool = False) -> xr.Dataset:
    """Force tables (scm, z, x) at one speed and MMF.

    Forces scale exactly with MMF^2, so any MMF comes from the cached grid; a speed outside
    ``cfg.numerics.speeds`` gets (and caches) its own table.
    """
    check_speed("v", v, cfg)
    check_mmf("mmf", mmf_kat)
    tabs = load_tables(_table_config(cfg, v), cache, progress)
    ref = tabs.isel(mmf=0)
    vv = tabs.v.values[np.argmin(np.abs(tabs.v.values - v))]
    scale = (mmf_kat / float(ref.mmf)) ** 2
    out = ref.sel(v=vv).drop_vars(["v", "mmf"])
    for name in ("fz", "fx", "fy", "fz_mean", "fz_amp", "fx_mean", "joule_power"):
        out[name] = out[name] * scale
    out.attrs.update(v=float(v), mmf=float(mmf_kat))
    return out


def line_forces(cfg: Config, v: float, mmf_kat: float, z, x_step: float = 0.01,
                x_max: float | None = None) -> xr.Dataset:
    """F_z,i(x) and F_x,i(x) along the finite line, with the start transient (Fig. 5).

    The vehicle starts with its rear SCM over the first coil, all coil currents zero, at full
    speed, and runs until its front SCM reaches the last coil (or its origin reaches x_max).
    """
    par = coil_parameters(cfg)
    veh, p, Lt = cfg.vehicle, cfg.ground.pitch, cfg.ground.track_length
    scm_x = np.asarray(veh.scm_x)
    pol = np.asarray(veh.polarity, float)
    z = np.atleast_1d(np.asarray(z, float))
    x0, x1 = -scm_x.min(), Lt - scm_x.max()
    x1 = x1 if x_max is None else min(x1, x_max)
    x = np.arange(x0, x1, x_step)
    s = _kernel_grid(cfg, par)
    s0, h = s[0], s[1] - s[0]
    kern = current_kernel(par, v, z, s)
    a = 1.0 / (v * par.tau)
    cut = par.reach + FRONT_MARGIN
    xj = np.arange(0, int(np.floor(Lt / p)) + 1) * p
    I = mmf_kat * 1e3
    fz = np.zeros((len(z), len(scm_x), len(x)))
    fx = np.zeros_like(fz)
    chunk = 2000
    for c in range(0, len(x), chunk):
        xc = x[c:c + chunk]
        near = (xj > xc.min() + scm_x.min() - cut - s[-1]) & (xj < xc.max() + scm_x.max() + cut)
        sr = xc[:, None] - xj[None, near]
        sr0 = x0 - xj[near]
        i_coil = 0.0
        for xl, pl in zip(scm_x, pol):
            start = _sample(kern, s0, h, np.asarray(sr0 + xl))[:, None, :]
            i_coil = i_coil + pl * (_sample(kern, s0, h, sr + xl) - np.exp(-a * sr) * start)
        for k, (xk, pk) in enumerate(zip(scm_x, pol)):
            _, dMx, _, dMz = coupling(par, (sr + xk)[None], z[:, None, None])
            fz[:, k, c:c + chunk] = pk * I * I * np.sum(i_coil * dMz, axis=-1)
            fx[:, k, c:c + chunk] = pk * I * I * np.sum(i_coil * dMx, axis=-1)
    return xr.Dataset(
        {"fz": (("z", "scm", "x"), fz, {"units": "N"}), "fx": (("z", "scm", "x"), fx, {"units": "N"})},
        coords={"z": z, "scm": np.arange(1, len(scm_x) + 1), "x": ("x", x, {"units": "m"})},
        attrs={"v": v, "mmf": mmf_kat},
    )
