"""Every code example of the README runs as written: ``python`` blocks as scripts (saved in a
fresh folder and run from it as ``__main__``, the way a user saves and runs them; in this
process, which has the imports already), ``console`` blocks command by command with the output
they show (in this process too, :func:`conftest.run_cli`)."""

import io
import os
import re
import runpy
import shlex
from contextlib import redirect_stdout
from pathlib import Path

import pytest
from conftest import run_cli

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"^```(\w+)\n(.*?)^```", README.read_text(), flags=re.S | re.M)
PYTHON = [b for lang, b in BLOCKS if lang == "python"]
CONSOLE = [b for lang, b in BLOCKS if lang == "console"]


def test_the_readme_has_examples():
    assert PYTHON and CONSOLE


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
