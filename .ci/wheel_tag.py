"""Checks a Linux wheel's platform tag with ``auditwheel show --json``.

Usage: ``python .ci/wheel_tag.py WHEEL ARCH [MAX_GLIBC]``, e.g. ``dist/dirinv-*.whl x86_64``.

Passes when auditwheel finds the wheel consistent with ``manylinux_2_17_ARCH``
(manylinux2014), no versioned glibc symbol newer than MAX_GLIBC (default 2.17), no external
shared library to bundle, and the file name carries that tag. Prints what auditwheel found,
so the CI log shows each wheel's tag.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path


def glibc_versions(report: dict) -> list[tuple[int, ...]]:
    """Every ``GLIBC_x.y[.z]`` version the wheel's binaries reference."""
    found = []
    for versions in report.get("versioned_symbols", {}).values():
        for v in versions:
            m = re.fullmatch(r"GLIBC_(\d+(?:\.\d+)*)", v)
            if m:
                found.append(tuple(int(p) for p in m.group(1).split(".")))
    return found


def main(argv: list[str]) -> int:
    if len(argv) not in (3, 4):
        print(__doc__, file=sys.stderr)
        return 2
    wheel, arch = Path(argv[1]), argv[2]
    limit = tuple(int(p) for p in (argv[3] if len(argv) == 4 else "2.17").split("."))
    want = f"manylinux_{limit[0]}_{limit[1]}_{arch}"
    out = subprocess.run(
        ["auditwheel", "show", "--json", str(wheel)], capture_output=True, text=True
    )
    if out.returncode != 0:
        print(f"{wheel.name}: auditwheel show failed:\n{out.stderr}", file=sys.stderr)
        return 1
    report = json.loads(out.stdout)
    newest = max(glibc_versions(report), default=(0,))
    problems = []
    if report.get("overall_tag") != want:
        problems.append(f"auditwheel's tag is {report.get('overall_tag')!r}, not {want!r}")
    if newest > limit:
        problems.append(f"references GLIBC_{'.'.join(map(str, newest))}, newer than the limit")
    if report.get("external_libs"):
        problems.append(f"needs external libraries {sorted(report['external_libs'])}")
    if want not in wheel.name:
        problems.append(f"the file name does not carry {want}")
    newest_s = ".".join(map(str, newest))
    print(f"{wheel.name}: auditwheel tag {report.get('overall_tag')}, newest GLIBC_{newest_s}")
    for p in problems:
        print(f"  FAIL: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
