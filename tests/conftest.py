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
        _missing(f"{name} is not installed{': ' + reason if reason else ''}")
    return path


def _missing(message: str, module_level: bool = False) -> None:
    """Skip with ``message``; fail instead under ``FESTVIS_REQUIRE_TOOLS``.

    ``module_level``: called while a test module is imported (skips the whole module;
    under CI the failure is a collection error, which fails the run too).
    """
    if os.environ.get("FESTVIS_REQUIRE_TOOLS"):
        pytest.fail(message + " (FESTVIS_REQUIRE_TOOLS is set)")
    pytest.skip(message, allow_module_level=module_level)


def require_file(path: Path, what: str) -> Path:
    """Return ``path`` if it is a file that a tool installs, or skip (fail under CI)."""
    if not path.is_file():
        _missing(f"{path} is missing: {what}")
    return path


def require_module(name: str, extra: str, module_level: bool = False) -> None:
    """Skip unless Python module ``name`` (of ``festvis[extra]``) can be found; fail under CI.

    It only looks the module up (``importlib.util.find_spec``), without importing it:
    some (pyrender) must not be imported before the renderer sets up EGL.
    """
    import importlib.util

    if importlib.util.find_spec(name) is None:
        _missing(f"Python module {name} is not installed (pip install 'festvis[{extra}]')",
                 module_level)


@pytest.fixture(scope="session")
def realdata() -> Path:
    """The directory of real files; tests that need it fail loudly if it is missing."""
    if not REALDATA.is_dir():
        pytest.fail(f"real-data corpus not found at {REALDATA}")
    return REALDATA


def pytest_configure(config: pytest.Config) -> None:
    """Keep the journals of festvis's temporaries in a folder of this test run."""
    import tempfile

    if "FESTVIS_STATE_DIR" not in os.environ:
        os.environ["FESTVIS_STATE_DIR"] = tempfile.mkdtemp(prefix="festvis-test-state-")
