"""Test-suite configuration: one marker, ``shared``, for tests that need the real data.

``@pytest.mark.shared`` skips a test (with the reason) when ``../shared/data`` (or
``$DIRINV_SHARED/data``) is absent; ``@pytest.mark.shared("bvh")`` when that sub-folder or
file of it is. Everything else runs anywhere, including against an installed wheel.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # helpers.py, synthetic.py beside the tests

from helpers import DATA  # noqa: E402


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "shared(path=None): needs ../shared/data (or that path inside it); skipped when absent",
    )


def pytest_runtest_setup(item: pytest.Item) -> None:
    for mark in item.iter_markers("shared"):
        path = DATA / mark.args[0] if mark.args else DATA
        if not path.exists():
            pytest.skip(f"{path} is absent (the real data beside the repository)")


@pytest.fixture(params=["default", "portable"])
def files_route(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Runs a test twice: once on dirinv's default file route (``O_TMPFILE`` and folder
    fsync on Linux) and once with the portable route forced (``DIRINV_PORTABLE_FILES=1``:
    a named temporary and ``os.replace``, no folder fsync, what Windows does). Returns the
    route's name. The variable is set in ``os.environ``, so spawned workers and
    subprocesses take the same route."""
    if request.param == "portable":
        monkeypatch.setenv("DIRINV_PORTABLE_FILES", "1")
    else:
        monkeypatch.delenv("DIRINV_PORTABLE_FILES", raising=False)
    return str(request.param)
