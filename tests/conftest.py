"""Shared test fixtures: where ../shared is, and whether tests may skip without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.support.framework import reset_logging

ROOT = Path(__file__).resolve().parents[1]


def shared_dir() -> Path:
    return Path(os.environ.get("BVS_SHARED", ROOT.parent / "shared"))


def require_shared(*parts: str) -> Path:
    """Path under ../shared; skip (or fail when BVS_REQUIRE_SHARED=1) when absent."""
    path = shared_dir().joinpath(*parts)
    if not path.exists():
        msg = f"shared data not found at {path} (set BVS_SHARED or place ../shared beside the repo)"
        if os.environ.get("BVS_REQUIRE_SHARED") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture
def shared():
    return require_shared


@pytest.fixture(autouse=True)
def reset_bvs_logging():
    """``bvs.log.configure`` detaches the ``bvs`` tree from the root logger; undo it,
    before and after each test, so that caplog sees the records whatever ran before."""
    reset_logging()
    yield
    reset_logging()
