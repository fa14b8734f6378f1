"""The installed package: one version everywhere, and the files a wheel must carry.

The version is written once, as ``[workspace.package] version`` in Cargo.toml. maturin puts
it in the wheel's metadata (pyproject says ``dynamic = ["version"]``) and the binding exports
it as ``dirinv._core.__version__``, which ``dirinv.__version__`` re-exports.
"""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pytest
from helpers import REPO

import dirinv


def test_version_is_the_installed_metadata_version():
    try:
        installed = importlib.metadata.version("dirinv")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("dirinv is imported from a source tree that is not installed")
    assert dirinv.__version__ == installed
    assert dirinv.__version__ == dirinv._core.__version__


def test_version_is_the_cargo_workspace_version():
    cargo = REPO / "Cargo.toml"
    if not cargo.is_file():
        pytest.skip(f"no source tree at {REPO} (set DIRINV_REPO)")
    section = re.search(r"^\[workspace\.package\]\n(.*?)(?=^\[|\Z)", cargo.read_text(), re.M | re.S)
    assert section, "Cargo.toml lost its [workspace.package] table"
    version = re.search(r'^version\s*=\s*"([^"]+)"', section.group(1), re.M)
    assert version, "[workspace.package] has no version"
    assert dirinv.__version__ == version.group(1)


def test_the_package_ships_its_stub_marker_and_samples():
    pkg = Path(dirinv.__file__).parent
    assert (pkg / "py.typed").is_file()
    assert (pkg / "_core.pyi").is_file()
    assert dirinv.samples(), "the bundled sample clips are missing"
