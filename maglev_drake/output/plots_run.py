"""Time-domain and spectral figures of one run or two runs (paper Figs. 9-11).

Every function takes the runner's ``xarray.Dataset`` (coordinate ``time`` in s; ``z`` in m,
paper convention z down; ``pitch`` in rad, nose up positive; ``z_ddot`` in m/s^2;
``pitch_ddot`` in rad/s^2; attributes ``v_mps``, ``mmf_kat``, ``model``, ``pitch_m``), returns a
:class:`matplotlib.figure.Figure` and writes it when given a path. Figures are built on the Agg
canvas directly (no pyplot state), so they work headless and in worker processes. Heights are
drawn in mm and pitch in mrad. Spectra are :func:`maglev_drake.studies.spectra.amplitude_spectrum`
(Hann, coherent-gain corrected: a sinusoid of amplitude A peaks at A); vertical markers show
the modal frequencies lambda_k passed in (e.g. Drake's linearisation), the passing frequencies
n v / p and their sidebands n v / p +- lambda_k.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from maglev_drake.studies.spectra import amplitude_spectrum, sample_rate

_LOW_HZ = 5.0
_FULL_HZ = 200.0
_DYN_RANGE = 1e-6  # lowest amplitude drawn on log axes, relative to the largest
_SIGNALS = {
    "z": ("z", 1e3, "mm"),
    "pitch": (r"$\gamma$", 1e3, "mrad"),
    "z_ddot": (r"$\ddot z$", 1.0, "m/s$^2$"),
    "pitch_ddot": (r"$\ddot\gamma$", 1.0, "rad/s$^2$"),
}


def _run_label(attrs):
    """``v = 14.0 m/s, MMF = 310 kAt, table model`` from whichever of these attributes exist."""
    parts = []
    if "v_mps" in attrs:
        parts.append(f"v = {float(attrs['v_mps']):.1f} m/s")
    if "mmf_kat" in attrs:
        parts.append(f"MMF = {float(attrs['mmf_kat']):.0f} kAt")
    if "model" in attrs:
        parts.append(f"{attrs['model']} model")
    return ", ".join(parts)


def _legend(ax):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize="small")


def _finish(fig, title, path):
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig


def _plot_series(axes, ds, names, label=None, **kw):
    """Draw each named variable of ``ds`` against time on its axis, scaled to display units."""
    t = ds["time"].values
    for ax, name in zip(axes, names):
        sym, scale, unit = _SIGNALS[name]
        ax.plot(t, scale * ds[name].values, lw=0.8, label=label, **kw)
        ax.set_ylabel(f"{sym} ({unit})")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t (s)")


def _time_figure(ds, names, what, path, show_mean):
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    axes = fig.subplots(len(names), 1, sharex=True)
    _plot_series(axes, ds, names)
    for ax, name in zip(axes, names if show_mean else []):
        sym, scale, unit = _SIGNALS[name]
        mean = scale * float(ds[name].mean())
        ax.axhline(mean, color="k", ls="--", lw=0.8, label=f"mean {sym} = {mean:.3g} {unit}")
        _legend(ax)
    return _finish(fig, f"{what}: {_run_label(ds.attrs)}", path)


def plot_time_response(ds, path=None):
    """Height z(t) in mm and pitch gamma(t) in mrad with their means, two panels (paper Fig. 9).

    Parameters
    ----------
    ds : xarray.Dataset
        One run (see module docstring).
    path : str or path-like, optional
        Where to save the figure (format from the suffix).

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _time_figure(ds, ["z", "pitch"], "Height and pitch", path, show_mean=True)


def plot_accelerations(ds, path=None):
    """Vertical and pitch accelerations z_ddot(t), gamma_ddot(t), two panels (paper Fig. 10).

    Parameters
    ----------
    ds : xarray.Dataset
        One run (see module docstring).
    path : str or path-like, optional
        Where to save the figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _time_figure(ds, ["z_ddot", "pitch_ddot"], "Accelerations", path, show_mean=False)


def _harmonic_lines(ds, modal_hz, fmax):
    """Passing frequencies n v/p and sidebands n v/p +- lambda below ``fmax`` (empty if no v, p)."""
    if "v_mps" not in ds.attrs or "pitch_m" not in ds.attrs:
        return np.array([]), np.array([])
    f1 = float(ds.attrs["v_mps"]) / float(ds.attrs["pitch_m"])
    fn = f1 * np.arange(1, int(fmax / f1) + 1)
    lam = np.asarray([] if modal_hz is None else modal_hz, dtype=float)
    side = (fn[:, None] + np.concatenate([-lam, lam])[None, :]).ravel()
    return fn, side[(side > 0) & (side < fmax)]


def _spectrum_pair(ax_low, ax_full, ds, name, label=None, **kw):
    """Low-frequency (linear) and full (log) amplitude spectra of one variable of ``ds``."""
    sym, _, unit = _SIGNALS[name]
    freq, amp = amplitude_spectrum(ds[name].values, sample_rate(ds))
    low, full = freq <= _LOW_HZ, freq <= _FULL_HZ
    ax_low.plot(freq[low], amp[low], lw=1.0, label=label, **kw)
    ax_full.semilogy(freq[full], amp[full], lw=0.6, label=label, **kw)
    ax_low.set_title(f"{sym}: modal band")
    ax_full.set_title(f"{sym}: passing harmonics")
    for ax, fmax in ((ax_low, _LOW_HZ), (ax_full, _FULL_HZ)):
        ax.set_xlim(0, fmax)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"|{sym}| ({unit})")
        ax.grid(True, alpha=0.3)


def _markers(ax_low, ax_full, ds, modal_hz):
    """Modal frequencies on the low view; n v/p and n v/p +- lambda_k on the full view."""
    for k, lam in enumerate([] if modal_hz is None else modal_hz):
        ax_low.axvline(lam, color=("C2", "C4")[k % 2], ls="--", lw=0.9, zorder=0,
                       label=rf"$\lambda_{k + 1}$ = {lam:.2f} Hz (linearised)")
    fn, side = _harmonic_lines(ds, modal_hz, _FULL_HZ)
    for i, f in enumerate(fn):
        ax_full.axvline(f, color="0.4", lw=0.8, zorder=0, label="$n v/p$" if i == 0 else None)
    for i, f in enumerate(side):
        ax_full.axvline(f, color="C3", lw=0.6, ls=":", zorder=0,
                        label=r"$n v/p \pm \lambda_k$" if i == 0 else None)


def _floor_log(ax):
    """Limit a log axis to ``_DYN_RANGE`` below its largest data value (markers excluded)."""
    hi = max(np.max(line.get_ydata()) for line in ax.get_lines() if len(line.get_ydata()) > 2)
    ax.set_ylim(_DYN_RANGE * hi, 3.0 * hi)


def plot_spectra(ds, modal_hz=None, path=None):
    """Amplitude spectra of z_ddot and gamma_ddot (paper Fig. 11).

    Left: 0-5 Hz, linear, with markers at the modal frequencies. Right: 0-200 Hz, log
    amplitude, with markers at n v / p and n v / p +- lambda_k.

    Parameters
    ----------
    ds : xarray.Dataset
        One run (see module docstring).
    modal_hz : sequence of float, optional
        Modal frequencies lambda_k, Hz (e.g. Drake's linearised ones).
    path : str or path-like, optional
        Where to save the figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11, 6.5), layout="constrained")
    axes = fig.subplots(2, 2)
    for row, name in zip(axes, ("z_ddot", "pitch_ddot")):
        _spectrum_pair(row[0], row[1], ds, name, color="C0")
        _markers(row[0], row[1], ds, modal_hz)
        _floor_log(row[1])
        for ax in row:
            _legend(ax)
    return _finish(fig, f"Amplitude spectra (Hann): {_run_label(ds.attrs)}", path)


def plot_compare(ds_a, ds_b, labels, path=None, modal_hz=None):
    """Two runs overlaid (e.g. table vs coupled model): z(t), gamma(t) and both spectra.

    Parameters
    ----------
    ds_a, ds_b : xarray.Dataset
        The two runs (see module docstring); harmonic markers use ``ds_a``'s v and p.
    labels : sequence of str
        Legend labels of the two runs.
    path : str or path-like, optional
        Where to save the figure.
    modal_hz : sequence of float, optional
        Modal frequencies lambda_k, Hz, marked on the spectra.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11, 9), layout="constrained")
    axes = fig.subplots(3, 2)
    for k, (ds, label) in enumerate(zip((ds_a, ds_b), labels)):
        style = {"color": f"C{k}", "alpha": 0.85 if k else 1.0}
        for col, name in enumerate(("z", "pitch")):
            _plot_series([axes[0, col]], ds, [name], label=label, **style)
        for row, name in ((1, "z_ddot"), (2, "pitch_ddot")):
            _spectrum_pair(axes[row, 0], axes[row, 1], ds, name, label=label, **style)
    for row in axes[1:]:
        _markers(row[0], row[1], ds_a, modal_hz)
        _floor_log(row[1])
    for ax in axes.ravel():
        _legend(ax)
    common = {k: v for k, v in ds_a.attrs.items() if k in ("v_mps", "mmf_kat")}
    return _finish(fig, f"{labels[0]} vs {labels[1]}: {_run_label(common)}", path)


def plot_whole_run(ds, touchdown_z: float, report: dict | None = None, path=None):
    """The whole run of a coupled record with wheels (``v``, ``wheel_force``): speed v(t),
    height z(t) with the touchdown height, pitch gamma(t) and the total wheel load, four
    panels; the contact intervals shaded, lift-off and landing marked (``report``: the run's
    ``liftoff`` / ``landing`` keys)."""
    fig = Figure(figsize=(8, 8), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    t = ds["time"].values
    rows = (("v", 1.0, "v (m/s)"), ("z", 1e3, "z (mm, down)"), ("pitch", 1e3, r"$\gamma$ (mrad)"),
            ("wheel_force", 1e-3, "wheel load (kN)"))
    on = ds["wheel_force"].values > 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    for ax, (name, scale, label) in zip(axes, rows):
        ax.plot(t, scale * ds[name].values, lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        for a, b in zip(edges[::2], edges[1::2]):
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.85", lw=0)
        for key, style in (("liftoff", "g--"), ("landing", "r--")):
            ev = (report or {}).get(key)
            if ev:
                ax.axvline(ev["t_s"], color=style[0], ls="--", lw=0.9,
                           label=f"{key} {ev['t_s']:.2f} s, {ev['v_mps']:.1f} m/s")
    axes[1].axhline(1e3 * touchdown_z, color="k", ls=":", lw=0.8, label="touchdown height")
    axes[1].invert_yaxis()                       # z down: the wheels at the bottom
    _legend(axes[1])
    axes[-1].set_xlabel("time t (s)")
    return _finish(fig, f"Whole run (grey: on the wheels): {_run_label(ds.attrs)}", path)
