"""Docstring fixes for the API reference, applied when autodoc reads them (not in the code).

The package's docstrings write equations as plain text: indented equation blocks and ``|x|``
for magnitudes. reStructuredText would read the blocks as quotes and ``|x|`` as substitutions.
:func:`fix` turns an indented block after a blank line into a literal block (the equations
keep their layout, in monospace) and escapes ``|`` outside literal blocks and tables.
"""

from __future__ import annotations

import re

_BULLET = re.compile(r"^([-*+]|\d+[.)]|#\.)\s")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _open_literal_blocks(lines: list[str]) -> list[str]:
    out = list(lines)
    for i in range(2, len(out)):
        line, blank, prev = out[i], out[i - 1], out[i - 2]
        if (line.strip() and not blank.strip() and prev.strip()
                and _indent(line) > _indent(prev) and not _BULLET.match(line.lstrip())
                and not prev.rstrip().endswith("::") and not prev.lstrip().startswith("..")):
            p = prev.rstrip()
            out[i - 2] = p + ":" if p.endswith(":") else p + " ::"
    return out


def _escape_bars(line: str) -> str:
    """``|`` escaped outside inline literals (a table row ``| .. |`` is left alone)."""
    st = line.strip()
    if (st.startswith("|") and st.endswith("|")) or st.startswith(("+-", "+=")):
        return line
    parts = re.split(r"(``.*?``)", line)
    return "".join(p if p.startswith("``") else re.sub(r"(?<!\\)\|", r"\\|", p)
                   for p in parts)


def fix(lines: list[str]) -> list[str]:
    """The docstring's lines with literal blocks opened and ``|`` escaped outside them."""
    out, literal = [], None
    for line in _open_literal_blocks(lines):
        if literal is not None and line.strip() and _indent(line) <= literal:
            literal = None
        if literal is None and line.strip():
            line = _escape_bars(line)
            if line.rstrip().endswith("::"):
                literal = _indent(line)
        out.append(line)
    return out


def process(app, what, name, obj, options, lines):
    """``autodoc-process-docstring`` handler (runs before numpydoc's)."""
    lines[:] = fix(lines)
