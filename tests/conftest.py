"""Shared fixtures and helpers of the test suite (see docs/guide/testing.md).

- One on-disk table cache for the whole run (``.cache/tables`` of the checkout, keyed like the
  user cache: a fresh clone computes the force and coupling tables once, in the first test that
  needs them, and every later run and xdist worker reads them).
- ``ref_cfg`` / ``ref_tables``: the reference configuration and its nine force tables, once per
  session and worker.
- :func:`run_cli`: a command line run in this process (``main(argv)``), with the exit status
  and both output streams, like ``subprocess.run``'s result. It skips the ~1 s interpreter and
  import start of a subprocess; keep a real subprocess only where the process itself is checked
  (the installed entry point, a killed run, the whole reproduction).
"""

import io
import os
import subprocess
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

os.environ.setdefault("MAGLEV_DRAKE_CACHE", str(Path(__file__).resolve().parents[1] / ".cache"
                                                / "tables"))


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """``maglev-drake ARGS`` in this process: ``returncode``, ``stdout``, ``stderr`` (text).

    ``cwd`` runs it from that folder (restored afterwards)."""
    from maglev_drake.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with redirect_stdout(out), redirect_stderr(err):
            rc = main([str(a) for a in args])
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["maglev-drake", *map(str, args)], rc, out.getvalue(),
                                       err.getvalue())


@pytest.fixture(scope="session")
def ref_cfg():
    from maglev_drake.config import load_config

    return load_config()


@pytest.fixture(scope="session")
def ref_tables(ref_cfg):
    """The reference vehicle's nine force tables (computed once, then from the cache)."""
    from maglev_drake.em.force_tables import load_tables

    return load_tables(ref_cfg)
