"""The README's figure, docs/_static/beat.png (committed so GitHub shows it): run from the
repository root as ``.venv/bin/python docs/_scripts/readme_figure.py``."""

from matplotlib.figure import Figure
from maglev_drake.config import load_config
from maglev_drake.studies.simulate import simulate
cfg = load_config()
fig = Figure(figsize=(9, 3.0), layout="constrained")
ax = fig.subplots()
for model, c in (("table", "C0"), ("coupled", "C3")):
    ds = simulate(cfg, model, 14.0, 310.0, 40.0, duration=10.0).dataset
    ax.plot(ds.time, 1e3 * ds.z, color=c, lw=0.6,
            label={"table": "table model (the paper's decoupled method)",
                   "coupled": "coupled model (coil currents as state)"}[model])

ax.set_xlabel("time (s)"); ax.set_ylabel("body height z (mm, down)")
ax.set_title("The beat at 14 m/s, 310 kAt, z(0) = 40 mm: the coupled model's grows")
ax.set_ylim(50, 27); ax.legend(loc="upper left", fontsize="small", ncols=2); ax.grid(alpha=0.3)
fig.savefig("docs/_static/beat.png", dpi=100)
