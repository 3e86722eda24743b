"""
The beat at 14 m/s
==================

The paper's headline case (§5.1, Figs. 9–11): v = 14 m/s, 310 kAt, the body released from rest
at z(0) = 40 mm. The two heave–pitch modes (about 2.0 and 2.35 Hz) beat at their difference
frequency. The paper's decoupled *table* model and the *coupled* model (ground-coil currents as
state) run side by side: the coupled model's beat is slower and grows.
"""

from maglev_drake.config import load_config
from maglev_drake.dynamics.mean_levitation import curves_for
from maglev_drake.output.plots_run import plot_compare, plot_spectra
from maglev_drake.studies.modes import linearize_modes
from maglev_drake.studies.simulate import run_summary, simulate

cfg = load_config()
modal_hz = [m["freq_hz"] for m in linearize_modes(cfg, curves_for(cfg, 14.0, 310.0))
            .to_dict()["modes"]]
table = simulate(cfg, "table", v=14.0, mmf_kat=310.0, z0_mm=40.0, duration=10.0)
coupled = simulate(cfg, "coupled", v=14.0, mmf_kat=310.0, z0_mm=40.0, duration=10.0)
for run in (table, coupled):
    s = run_summary(run, modal_hz)
    print(f"{run.dataset.attrs['model']:8s} beat {s['beat_hz']['z']:.3f} Hz, envelope growth "
          f"{s['envelope_rate_per_s']['z']:+.3f} 1/s")

# %%
# Time history and spectrum
# -------------------------
# Heave and pitch of both models on the same axes, and their spectra with the modal
# frequencies from Drake's ``Linearize`` and the force harmonics v/p, 2v/p marked.

fig_time = plot_compare(table.dataset, coupled.dataset, ("table", "coupled"), modal_hz=modal_hz)

# %%
# The spectrum of the table model's heave acceleration: the two modal peaks, the harmonics
# of the coil passing at v/p = 38.9 Hz and 2v/p = 77.8 Hz (the second stronger) and their
# sidebands n v/p ± λ.

fig_spectrum = plot_spectra(table.dataset, modal_hz)
