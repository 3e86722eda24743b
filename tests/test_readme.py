"""Every code example of the README and of the docs pages that took over its examples runs as
written: ``python`` blocks as scripts (saved in a fresh folder and run from it as ``__main__``,
the way a user saves and runs them; in this process, which has the imports already),
``console`` blocks of ``$ `` commands command by command with the output they show (in this
process too, :func:`conftest.run_cli`; console blocks without a ``$ `` prompt are usage
synopses, not examples)."""

import io
import os
import re
import runpy
import shlex
from contextlib import redirect_stdout
from pathlib import Path

import pytest
from conftest import run_cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
# the pages whose examples moved out of the README (other guide pages are not run here)
PAGES = [README, ROOT / "docs" / "getting-started.md",
         *(ROOT / "docs" / "guide" / f"{name}.md" for name in ("inputs", "simulate", "stability",
                                                                    "engines"))]


def _blocks(path):
    return re.findall(r"^```(\w+)\n(.*?)^```", path.read_text(), flags=re.S | re.M)


BLOCKS = [b for page in PAGES for b in _blocks(page)]
PYTHON = [b for lang, b in BLOCKS if lang == "python"]
CONSOLE = [b for lang, b in BLOCKS if lang == "console" and b.startswith("$ ")]


def test_the_readme_and_the_getting_started_page_have_examples():
    readme = _blocks(README)
    assert any(lang == "python" for lang, _ in readme)
    assert any(lang == "console" and b.startswith("$ ") for lang, b in readme)
    assert any(lang == "python" for lang, _ in _blocks(ROOT / "docs" / "getting-started.md"))


@pytest.mark.slow
@pytest.mark.parametrize("code", PYTHON, ids=lambda c: c.splitlines()[0][:40])
def test_python_block_runs_as_a_script(code, tmp_path):
    script = tmp_path / "example.py"
    script.write_text(code)
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        with redirect_stdout(io.StringIO()):
            runpy.run_path(str(script), run_name="__main__")
    finally:
        os.chdir(here)


def _commands(block):
    """(command, expected output lines) of a console block."""
    out = []
    for line in block.splitlines():
        if line.startswith("$ "):
            out.append((line[2:], []))
        else:
            out[-1][1].append(line)
    return out


@pytest.mark.parametrize("cmd, expected",
                         [c for b in CONSOLE for c in _commands(b)], ids=lambda x: str(x)[:40])
def test_console_example_prints_what_it_shows(cmd, expected, tmp_path):
    argv = shlex.split(cmd)
    assert argv[0] == "maglev-drake"
    r = run_cli(*argv[1:], cwd=tmp_path)
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert lines[-len(expected):] == expected
