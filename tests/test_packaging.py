"""The package as a user installs it: the wheel ``pip wheel`` builds from this checkout, installed
into a fresh virtual environment, runs ``maglev-drake --version`` and a short ``simulate``.

The fresh venv gets the wheel alone (``pip install --no-deps``); its dependencies (Drake, numpy,
...) come from this checkout's environment through a ``.pth`` line, appended after the venv's
own site-packages, so the wheel's copy of ``maglev_drake`` (not the editable checkout, whose
own ``.pth`` file in that folder is not processed: a ``.pth`` path line only appends the folder)
is the one imported: the test checks it. What this catches: a module or data file missing from the wheel (the reference
vehicle ``maglev_drake/data/reference.toml``), a broken entry point, a wrong version string.
Cost ~30 s (the wheel build in an isolated environment from the local package index, the venv,
a 0.5 s table run): marked slow.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

import maglev_drake

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, check=True,
                          timeout=600, **kw)


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory):
    """A venv holding only the wheel of this checkout (its dependencies on a .pth path)."""
    tmp = tmp_path_factory.mktemp("pkg")
    src = tmp / "src"     # a copy: pip builds in the source tree (its build/ stays out of ROOT)
    shutil.copytree(ROOT / "maglev_drake", src / "maglev_drake",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp / "dist", src],
         env=env, cwd=tmp)
    wheel, = (tmp / "dist").glob("maglev_drake-*.whl")
    venv.create(tmp / "venv", with_pip=False)
    py = tmp / "venv" / "bin" / "python"
    purelib = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
                   .stdout.strip())
    deps = [sysconfig.get_path("purelib"), *site.getsitepackages()]
    (purelib / "zz_deps.pth").write_text("\n".join(dict.fromkeys(deps)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "-q", wheel])
    return tmp / "venv" / "bin", purelib


@pytest.mark.slow
def test_wheel_installs_and_runs(fresh_venv, tmp_path):
    bindir, purelib = fresh_venv
    where = _run([bindir / "python", "-c", "import maglev_drake; print(maglev_drake.__file__)"],
                 cwd=tmp_path).stdout.strip()
    assert Path(where).is_relative_to(purelib)          # the wheel's copy, not the checkout
    out = _run([bindir / "maglev-drake", "--version"], cwd=tmp_path).stdout
    assert out.split() == ["maglev-drake", maglev_drake.__version__]
    env = {**os.environ, "TQDM_DISABLE": "1"}
    run = _run([bindir / "maglev-drake", "simulate", "--model", "table", "--duration", "0.5",
                "--json"], cwd=tmp_path, env=env)
    summary = json.loads(run.stdout)                     # stdout is strict JSON
    # 0.5 s from z(0) = 40 mm at 14 m/s, 310 kAt: the table model's trim is 38.4 mm (the
    # 10 s run's mean), the beat's half amplitude ~3 mm: the mean stays within 30-50 mm.
    assert summary["status"] == "ok" and 0.030 < summary["z_mean"] < 0.050
