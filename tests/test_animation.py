"""The animation page checked as a person would: headless Chromium loads it offline, the
screenshot differs from that of an empty Meshcat scene, and the page raised no JavaScript error.

A 10 s record (heave and pitch oscillating about the trim, the reference vehicle at 14 m/s,
310 kAt) is synthesised so the page has the size of a real 10 s run without a simulation.
Chromium comes from the distribution (``make test`` installs Debian's ``chromium`` when it is
missing); without it these tests are skipped, saying why.
"""

import shutil
import subprocess

import numpy as np
import pytest
import xarray as xr
from matplotlib.image import imread

from maglev_drake.config import load_config

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not found: install Debian's 'chromium' package "
    "(make test does so with apt-get when it can) to run the browser check")]


def _shot(page, png, budget_ms=3000):
    """Screenshot of ``page`` (800 x 600) and Chromium's console log lines."""
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                        "--enable-unsafe-swiftshader", "--enable-logging=stderr", "--v=0",
                        "--window-size=800,600", f"--virtual-time-budget={budget_ms}",
                        f"--screenshot={png}", f"file://{page}"],
                       capture_output=True, text=True, timeout=120)
    assert png.exists(), r.stderr[-2000:]
    return imread(png)[..., :3], [ln for ln in r.stderr.splitlines() if "CONSOLE" in ln]


def _js_errors(console):
    return [ln for ln in console if "Uncaught" in ln or ":ERROR:CONSOLE" in ln]


def _record(cfg, duration=10.0, fs=2000.0):
    t = np.arange(int(duration * fs) + 1) / fs
    z = 0.0382 + 0.002 * np.sin(2 * np.pi * 2.02 * t)
    pitch = -0.0022 + 0.002 * np.sin(2 * np.pi * 2.35 * t)
    return xr.Dataset({"z": ("time", z), "pitch": ("time", pitch)}, coords={"time": t},
                      attrs={"v_mps": 14.0, "mmf_kat": 310.0, "model": "synthetic",
                             "z0_mm": 40.0})


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    from maglev_drake.output.animation import static_page, write_animation

    d = tmp_path_factory.mktemp("animation")
    size = write_animation(load_config(None), _record(load_config(None)), d / "run.html")
    (d / "empty.html").write_text(static_page()[0])
    return d, size


def test_page_is_small_and_offline(pages):
    d, size = pages
    assert size <= 30e6  # the bound for 10 s (measured: ~3.7 MB)
    text = (d / "run.html").read_text()
    assert "<script src=\"http" not in text and "Heave and pitch" in text


def test_screenshot_shows_the_scene_and_no_js_error(pages):
    d, _ = pages
    run, console = _shot(d / "run.html", d / "run.png")
    empty, console_empty = _shot(d / "empty.html", d / "empty.png")
    assert not _js_errors(console), _js_errors(console)
    assert not _js_errors(console_empty)
    # below the caption box: the scene changes many pixels of the empty scene's grid/background
    diff = np.abs(run - empty).max(axis=-1)[80:]
    assert (diff > 0.05).mean() > 0.05
    # coils coloured by current: saturated red and blue pixels, several times what the empty
    # scene's axis triad has (~2.6e-4 of the image). Which frame is shown depends on how far the
    # page's clock got within the virtual-time budget, and so does the share: red (R - B > 0.2)
    # measured 2.3e-3..1e-2; blue is paler under the translucent body, so it is counted at
    # B - R > 0.1 (the empty scene's grey-blue background sits at 0.047): 2.7e-2 at the last frame
    def share(img, a, b, above):
        return (img[..., a] - img[..., b] > above).mean()

    assert share(run, 0, 2, 0.2) > 4 * share(empty, 0, 2, 0.2) and share(run, 0, 2, 0.2) > 1e-3
    assert share(run, 2, 0, 0.1) > 4 * share(empty, 2, 0, 0.1) and share(run, 2, 0, 0.1) > 1e-3


def test_a_javascript_error_would_be_seen(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<html><body><script>throw new Error('planted');</script></body></html>")
    _, console = _shot(page, tmp_path / "bad.png", budget_ms=500)
    assert any("planted" in ln for ln in _js_errors(console))
