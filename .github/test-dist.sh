#!/bin/sh
# Installs the one dirinv wheel or sdist in DIST (default dist/) into the current Python,
# with its [test] extra, and runs a copy of tests/ from a temporary folder outside the tree.
# The release workflow runs it on every platform, also inside an Alpine container (musl):
# POSIX sh, no bash. Usage: sh .github/test-dist.sh [DIST]
set -eu
dist=${1:-dist}
repo=$(pwd)
set -- "$dist"/dirinv-*
if [ $# -ne 1 ] || [ ! -f "$1" ]; then
    echo "expected one dirinv wheel or sdist in $dist/: $*"
    exit 1
fi
echo "testing $(basename "$1")"
# The file itself first (an sdist is built here: Rust and maturin, from PyPI), then its
# dependencies; pip keeps the dirinv already installed rather than one from PyPI.
python -m pip install --disable-pip-version-check --no-deps "$1"
python -m pip install --disable-pip-version-check --find-links "$dist" "dirinv[test]"
tmp=$(mktemp -d)
cp -r tests "$tmp/tests"
cd "$tmp"
# dirinv must come from site-packages, never from the source tree.
python -c '
import os, sysconfig, dirinv
site = os.path.realpath(sysconfig.get_paths()["platlib"])
here = os.path.realpath(dirinv.__file__)
print("dirinv", dirinv.__version__, "from", here)
assert os.path.commonpath([site, here]) == site, f"dirinv not imported from {site}"
'
DIRINV_REPO="$repo" python -m pytest -q -ra -p no:cacheprovider tests
