"""Shared fixtures: one on-disk table cache for the whole test run."""

import os
from pathlib import Path

import pytest

os.environ.setdefault("MAGLEV_DRAKE_CACHE", str(Path(__file__).resolve().parents[1] / ".cache"
                                                / "tables"))


@pytest.fixture(scope="session")
def ref_cfg():
    from maglev_drake.config import load_config

    return load_config()


@pytest.fixture(scope="session")
def ref_tables(ref_cfg):
    """The reference vehicle's nine force tables (computed once, then from the cache)."""
    from maglev_drake.em.force_tables import load_tables

    return load_tables(ref_cfg)
