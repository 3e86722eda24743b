"""The built documentation in headless Chromium (``docs/_scripts/browser_check.py``).

Runs when ``make docs`` has built ``docs/_build/html`` and Debian's ``chromium`` is installed;
skipped otherwise, saying why (CI builds the docs after the tests and runs ``make docs-check``).
The checker itself is tested on a planted page: a console error and an empty article are seen.
"""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "_build" / "html"
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))
import browser_check  # noqa: E402

pytestmark = [
    pytest.mark.skipif(not (SITE / "index.html").exists(),
                       reason="docs not built: `make docs` builds docs/_build/html"),
    pytest.mark.skipif(browser_check.chromium() is None,
                       reason="headless Chromium not found: install Debian's 'chromium'"),
    pytest.mark.slow,
]


def test_site_renders_without_console_errors(tmp_path):
    assert browser_check.check_site(SITE, tmp_path) == []


def test_a_console_error_and_an_empty_article_would_be_seen(tmp_path):
    html = (SITE / "index.html").read_text()
    ref = browser_check.emptied(SITE / "index.html")
    planted = ref.read_text().replace(
        "</head>", "<script>throw new Error('planted');</script></head>", 1)
    ref.unlink()
    page = SITE / f".planted-{os.getpid()}.html"
    page.write_text(planted)
    try:
        problems = browser_check.check_page(SITE, page.name, tmp_path)
    finally:
        page.unlink()
    assert any("planted" in p for p in problems), problems
    assert any("differ from the emptied page" in p for p in problems), problems
    assert "<article" in html
