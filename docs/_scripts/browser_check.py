"""The built site in a real browser (``make docs-check``; ``tests/test_docs_site.py``).

Headless Chromium (Debian's ``chromium``) loads pages of ``docs/_build/html`` from disk with
every host name unresolvable, so a page that needs a remote asset shows a console error.
For the index and the beat's gallery page:

* the console has no error (uncaught exceptions, failed loads);
* the screenshot is not the theme alone: it is compared with the screenshot of the same page
  with its article emptied (navigation bar, sidebars and styles stay), since a blank article
  in a styled page is not a blank screenshot (DESIGN.md §8);
* the gallery page holds its figures (image files present and shown);

the animation's gallery page embeds its Meshcat page, and the theory page's equations are
typeset by the bundled MathJax (``mjx-container`` in the rendered DOM). Usage: ``python docs/_scripts/browser_check.py docs/_build/html``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", "--enable-logging=stderr", "--v=0",
         "--host-resolver-rules=MAP * ~NOTFOUND", "--window-size=1200,1400"]
# page: the gallery figures it must show
PAGES = {"index.html": 0, "auto_examples/plot_01_beat.html": 2}
# The animation's gallery page embeds the Meshcat page: its WebGL scene keeps a loaded machine's
# software renderer busy past any virtual-time budget (seen at a load of 7 on 2 cores), so it is
# checked for the embedded page only; tests/test_animation.py screenshots Meshcat pages.
ANIMATION = "auto_examples/plot_06_animation.html"
MIN_CHANGED = 0.01      # share of pixels the article changes against the emptied page


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _run(page: Path, *extra, budget_ms=6000):
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}",
                               f"--virtual-time-budget={budget_ms}", *extra,
                               page.resolve().as_uri()],
                              capture_output=True, text=True, timeout=180)


def shot(page: Path, png: Path, budget_ms=6000):
    """(RGB image as floats in [0, 1], console error lines) of ``page``."""
    from matplotlib.image import imread

    try:
        r = _run(page, f"--screenshot={png}", budget_ms=budget_ms)
    except subprocess.TimeoutExpired as e:
        raise RuntimeError(f"Chromium did not finish {page.name} in {e.timeout:g} s") from None
    if not png.exists():
        raise RuntimeError(f"no screenshot of {page}: {r.stderr[-1500:]}")
    return imread(png)[..., :3], console_errors(r.stderr)


def console_errors(stderr: str) -> list[str]:
    """Chromium's console lines that report an error."""
    return [ln for ln in stderr.splitlines() if "CONSOLE" in ln and
            ("Uncaught" in ln or ":ERROR:CONSOLE" in ln or "Failed to load" in ln
             or "net::ERR" in ln)]


def emptied(page: Path) -> Path:
    """A copy of ``page`` beside it with the article's content removed."""
    html = page.read_text()
    out, n = re.subn(r'(<article class="bd-article"[^>]*>).*?(</article>)', r"\1\2", html,
                     flags=re.S)
    if not n:
        raise RuntimeError(f"{page}: no <article class=\"bd-article\"> to empty")
    ref = page.with_name(f".empty-{os.getpid()}-{page.name}")   # unique: tests run in parallel
    ref.write_text(out)
    return ref


def check_page(site: Path, rel: str, work: Path) -> list[str]:
    """Problems with one page (empty list: it passed)."""
    page = site / rel
    ref = emptied(page)
    try:
        img, errors = shot(page, work / (page.stem + ".png"))
        empty, _ = shot(ref, work / (page.stem + "-empty.png"))
    finally:
        ref.unlink()
    changed = float((np.abs(img - empty).max(axis=-1) > 0.05).mean())
    problems = [f"{rel}: console error: {e}" for e in errors]
    if changed < MIN_CHANGED:
        problems.append(f"{rel}: only {changed:.2%} of the pixels differ from the emptied page")
    html = page.read_text()
    imgs = re.findall(r'<img[^>]+src="([^"]+)"[^>]*class\s*=\s*"sphx-glr-single-img"', html)
    frames = re.findall(r'<iframe[^>]+src="([^"]+)"', html)
    missing = [s for s in imgs + frames if not (page.parent / s).exists()]
    if len(imgs) < PAGES.get(rel, 0) or missing:
        problems.append(f"{rel}: {len(imgs)} gallery figures, missing {missing}")
    print(f"{rel}: {changed:.1%} of the pixels differ from the emptied page, "
          f"{len(errors)} console errors")
    return problems


def check_animation(site: Path) -> list[str]:
    page = site / ANIMATION
    frames = re.findall(r'<iframe[^>]+src="([^"]+)"', page.read_text())
    ok = [f for f in frames if (page.parent / f).is_file()
          and (page.parent / f).stat().st_size > 1e5]     # a page with its scene (~3 MB)
    print(f"{ANIMATION}: embeds {', '.join(frames) or 'nothing'}")
    return [] if ok else [f"{ANIMATION}: no embedded animation page found ({frames})"]


def check_math(site: Path) -> list[str]:
    r = _run(site / "theory.html", "--dump-dom", budget_ms=8000)
    n = r.stdout.count("<mjx-container")
    print(f"theory.html: {n} equations typeset by MathJax")
    return [] if n >= 10 else [f"theory.html: {n} MathJax equations rendered (expected >= 10)"]


def check_site(site: Path, work: Path) -> list[str]:
    problems = []
    for rel in PAGES:
        problems += check_page(site, rel, work)
    return problems + check_animation(site) + check_math(site)


def main(argv) -> int:
    site = Path(argv[1] if len(argv) > 1 else "docs/_build/html")
    if not (site / "index.html").exists():
        print(f"docs-check: {site}/index.html not found: run `make docs` first")
        return 2
    if chromium() is None:
        print("docs-check: Chromium not found (apt-get install chromium)")
        return 2
    with tempfile.TemporaryDirectory() as work:
        try:
            problems = check_site(site, Path(work))
        except RuntimeError as e:
            problems = [str(e)]
    for p in problems:
        print("docs-check: FAIL", p)
    print("docs-check: ok" if not problems else f"docs-check: {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
