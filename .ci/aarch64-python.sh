#!/usr/bin/env bash
# An aarch64 CPython, run under qemu-user emulation, with NumPy and the test tools.
#
#   .ci/aarch64-python.sh ROOT
#
# makes ROOT/sysroot (Debian's arm64 python3.11 and the libraries it needs, extracted with
# dpkg -x, nothing installed into the system), ROOT/site (PyPI's aarch64 wheels of the test
# dependencies and the peer BVH parsers, installed by this machine's pip with --platform), and ROOT/bin/python, a
# wrapper that runs the emulated interpreter. The wrapper names itself as argv[0], so
# sys.executable is the wrapper and worker processes (multiprocessing's spawn) are emulated
# too. Set PYTHONPATH to ROOT/site and install a wheel there with ROOT/bin/pip-install.
#
# Needs (root, once): dpkg --add-architecture arm64 && apt-get update, and Debian's
# qemu-user. A ROOT that already holds an interpreter is reused.
set -euo pipefail
root=$(realpath -m "${1:?usage: $0 ROOT}")
sysroot="$root/sysroot"
command -v qemu-aarch64 >/dev/null || { echo "$0: needs qemu-aarch64 (apt-get install qemu-user)" >&2; exit 1; }
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
    echo "$0: apt has no arm64 packages: run dpkg --add-architecture arm64 && apt-get update" >&2
    exit 1
fi
mkdir -p "$root/debs" "$root/bin" "$sysroot"
if [ ! -x "$sysroot/usr/bin/python3.11" ]; then
    # python3.11 and everything it depends on, for arm64 (the host's own packages filtered
    # out), plus libstdc++ for the C++ extensions of the NumPy and SciPy wheels.
    pkgs=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts \
        --no-breaks --no-replaces --no-enhances --no-pre-depends python3.11:arm64 \
        | grep -E '^[a-z0-9].*:arm64$' | grep -vE '^(dpkg|tar|install-info):' | sort -u)
    (cd "$root/debs" && apt-get download -q $pkgs libstdc++6:arm64 >/dev/null)
    for deb in "$root"/debs/*.deb; do dpkg -x "$deb" "$sysroot"; done
fi
cat > "$root/bin/python" <<WRAPPER
#!/bin/sh
export PYTHONHOME="$sysroot/usr"
exec qemu-aarch64 -L "$sysroot" -0 "\$0" "$sysroot/usr/bin/python3.11" "\$@"
WRAPPER
chmod +x "$root/bin/python"
# PyPI's aarch64 wheels for the emulated CPython's version and ABI.
ver=$("$root/bin/python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')
abi="cp${ver/./}"
cat > "$root/bin/pip-install" <<WRAPPER
#!/bin/sh
# pip install for the emulated aarch64 CPython: its platform, version and ABI.
exec "$(command -v python3)" -m pip install --quiet --disable-pip-version-check \
    --target "$root/site" --upgrade --platform manylinux2014_aarch64 --python-version $ver \
    --implementation cp --abi $abi --only-binary=:all: "\$@"
WRAPPER
chmod +x "$root/bin/pip-install"
# pybvh and bvhio are the peer parsers test_bvh.py compares dirinv against.
"$root/bin/pip-install" "numpy>=1.23" "scipy>=1.9" "pytest>=7" "hypothesis>=6" "pybvh>=0.9" "bvhio>=1.5"
PYTHONPATH="$root/site" "$root/bin/python" -c \
    'import platform, sys, numpy; print("emulated", platform.machine(), "CPython", sys.version.split()[0], "NumPy", numpy.__version__)'
