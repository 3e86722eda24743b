"""
An SCM quench
=============

The coupled model with SCM pair 1 (front, both sides) losing its current from t_q = 2 s with
τ = 0.5 s (``maglev-drake simulate --model coupled --quench 1:2.0:0.5``): the nose drops and
the vehicle lands on its wheels before half the current is gone. The run ends at touchdown
(status ``touchdown``; the CLI exits 1 with the record kept).
"""

from maglev_drake.config import load_config
from maglev_drake.output.plots_scenarios import plot_quench
from maglev_drake.studies.scenarios import Quench, quench_metrics
from maglev_drake.studies.simulate import simulate

cfg = load_config()
run = simulate(cfg, "coupled", 14.0, 310.0, 40.0, duration=4.0, quench=Quench(1, 2.0, 0.5))
print(run.status, "-", run.message)
metrics = {"scm": 1, "tau_s": 0.5, "message": run.message,
           **quench_metrics(run.dataset, 2.0, 0.5)}
print({k: metrics[k] for k in ("touchdown", "t_end_s", "peak_heave_excursion_m",
                               "peak_pitch_excursion_rad")})

# %%
# Heave, pitch and drag through the quench; the dashed line is the touchdown height.

fig_quench = plot_quench([(metrics, run.dataset)], cfg.vehicle.touchdown_z)
