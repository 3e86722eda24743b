"""The documentation build's helpers (``docs/_scripts``), without building the docs."""

import json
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
