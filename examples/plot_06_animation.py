"""
The animation page
==================

A coupled run as one self-contained Meshcat page (``maglev-drake animate``): the car body, its
eight SCMs and both walls of figure-eight ground coils, each loop coloured by its current (red
+, blue −), heave and pitch about their means exaggerated ×50. The page works offline: open
it in a browser, press play, drag to rotate.
"""

# the gallery's thumbnail: the page below in headless Chromium (docs/_static)
# sphinx_gallery_thumbnail_path = '_static/animation_thumb.png'

from pathlib import Path

import maglev_drake
from maglev_drake.config import load_config
from maglev_drake.output.animation import write_animation
from maglev_drake.studies.simulate import simulate

cfg = load_config()
run = simulate(cfg, "coupled", v=14.0, mmf_kat=310.0, z0_mm=40.0, duration=6.0)
# into the docs build's extra files (docs/_generated/extra), beside this checkout's package
extra = Path(maglev_drake.__file__).resolve().parents[1] / "docs" / "_generated" / "extra"
extra.mkdir(parents=True, exist_ok=True)
size = write_animation(cfg, run.dataset, extra / "animation_coupled.html")
print(f"animation_coupled.html: {size / 1e6:.1f} MB, {float(run.dataset.time[-1]):.0f} s")

# %%
# The page, embedded (`open it alone <../animation_coupled.html>`_):
#
# .. raw:: html
#
#    <iframe src="../animation_coupled.html" style="width: 100%; height: 520px; border: 0"
#            title="maglev-drake animation"></iframe>
