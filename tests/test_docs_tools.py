"""The documentation build's helpers (``docs/_scripts``), without building the docs."""

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))
import docstrings  # noqa: E402
import generate  # noqa: E402


def test_equation_blocks_become_literal_and_bars_are_escaped():
    lines = ["The circuit gives:", "", "    R i + L di/dt = |e|", "", "so |x| < 1 and ``|y|``.",
             "", "Then", "", "    F = I dM/dz", "", "- a list", "", "  - nested item"]
    out = docstrings.fix(lines)
    assert out[0] == "The circuit gives::" and out[2] == "    R i + L di/dt = |e|"
    assert out[4] == "so \\|x\\| < 1 and ``|y|``."
    assert out[6] == "Then ::"                       # a bare '::' is dropped from the text
    assert out[12] == "  - nested item" and out[10] == "- a list"   # lists stay lists


def test_a_table_row_and_an_existing_literal_block_are_left_alone():
    lines = ["| a | b |", "", "Example::", "", "    x = |a|", "", "after |b|"]
    assert docstrings.fix(lines) == ["| a | b |", "", "Example::", "", "    x = |a|", "",
                                     "after \\|b\\|"]


def test_every_bench_number_reaches_the_performance_page():
    """Each results file gets its section, and its scalars appear in the table (up to the
    page's row limit)."""
    page = generate.performance_page(ROOT)
    for path in sorted((ROOT / "bench" / "results").glob("*.json")):
        assert f"### `{path.name}`" in page
        rows = list(generate.flatten(json.loads(path.read_text())))
        for key, value in rows[: generate.MAX_ROWS]:
            assert f"| `{key}` | {value} |" in page


GUIDE = ROOT / "docs" / "guide"
# what an unmarked formula looks like in prose: a subscript, a power, a function call of the
# ASCII notes (sqrt(, det(, sum_), a Greek name spelled out
RAW_FORMULA = re.compile(r"\w_\w|\^|\bsqrt\(|\bdet\(|\bsum_|\b(Omega|sigma|Psi|Lambda|zeta)\b")


def _prose(text: str) -> str:
    """``text`` without code blocks, display and inline math, code spans (which may run over
    a line break) and link targets (``[text](file_name.md)``: a path, not prose)."""
    for pattern in (r"```.*?```", r"\$\$.*?\$\$", r"\$[^$\n]+\$", r"`[^`]+`", r"\]\([^)\s]*\)"):
        text = re.sub(pattern, "", text, flags=re.S)
    return text


def test_the_physics_guide_pages_show_figures_and_typeset_math():
    import figures

    shown = set()
    for name in ("whole-run", "design", "lateral", "stability"):
        text = (GUIDE / f"{name}.md").read_text()
        figs = re.findall(r"```\{figure\} \.\./_generated/figures/(\w+)\.png", text)
        assert figs and "$$" in text, name
        shown |= set(figs)
    assert shown == set(figures.FIGURES)       # every figure drawn is shown, none missing


def _guide_pages():
    """Every hand-written page of the guide and the theory page (a page that includes generated
    text, such as ``capabilities.md``, is checked on its own text only: the include is a code
    fence)."""
    return sorted(GUIDE.glob("*.md")) + [ROOT / "docs" / "theory.md"]


def test_the_guide_pages_typeset_every_formula():
    """No page of the guide has a raw formula in its prose: symbols and equations are MathJax
    (``$...$``, ``$$...$$``), config and JSON keys and file names are code spans."""
    pages = _guide_pages()
    assert len(pages) > 10 and GUIDE / "whole-run.md" in pages
    bad = {}
    for path in pages:
        raw = [m.group(0) for m in RAW_FORMULA.finditer(_prose(path.read_text()))]
        if raw:
            bad[path.name] = raw
    assert not bad, f"raw formulas outside code and math: {bad}"


def test_the_raw_formula_check_sees_one():
    assert RAW_FORMULA.search(_prose("the stiffness K(Omega) = 2 B_F^T H B"))
    assert not RAW_FORMULA.search(_prose("the stiffness $K(\\Omega)$ of `k_z`"))
    assert not RAW_FORMULA.search(_prose("see [input files](input_files.md)"))
    assert RAW_FORMULA.search(_prose("the rate sigma of [input files](input_files.md)"))
