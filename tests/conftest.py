"""Shared fixtures: the real-data corpus, external tools, temporary outputs."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Real files written by real tools (see SOURCES.md there); beside the checkout.
REALDATA = REPO.parent / "shared" / "realdata"


def require_tool(name: str, reason: str = "") -> str:
    """Return the path of executable ``name``, or skip the test if it is absent.

    Under CI (``FESTVIS_REQUIRE_TOOLS=1``, set by ``.ci/run``, which installs every
    tool) a missing tool fails the test instead of skipping it.
    """
    path = shutil.which(name)
    if path is None:
        message = f"{name} is not installed{': ' + reason if reason else ''}"
        if os.environ.get("FESTVIS_REQUIRE_TOOLS"):
            pytest.fail(message + " (FESTVIS_REQUIRE_TOOLS is set)")
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def realdata() -> Path:
    """The directory of real files; tests that need it fail loudly if it is missing."""
    if not REALDATA.is_dir():
        pytest.fail(f"real-data corpus not found at {REALDATA}")
    return REALDATA
