"""The ``dirinv`` command line.

Conventions: DeepMimic files are Y-up with (w, x, y, z) quaternions; dirinv reports
clearance, the angle between a root axis seen in the world and the vertical line, in
degrees: near 0 means the yaw about that axis is undefined (singular) on some frame.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from . import __version__, clearance
from .samples import samples


def _root_quats_deepmimic(path: Path) -> np.ndarray:
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    frames = np.asarray(data["Frames"], dtype=np.float64)
    return frames[:, 4:8]  # (w, x, y, z)


def _analyze(paths: Sequence[Path], as_json: bool) -> int:
    rows = []
    for p in paths:
        q = _root_quats_deepmimic(p)
        row = {"clip": p.name, "frames": int(len(q))}
        for axis in "xyz":
            c = clearance(q, axis, up="y", scalar_first=True)
            row[f"clearance_{axis}_deg"] = float(np.degrees(c.min()))
        rows.append(row)
    if as_json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'clip':32s} {'frames':>6s}  min clearance (deg):  {'X':>6s} {'Y':>6s} {'Z':>6s}")
    for r in rows:
        flag = "  <- facing X near-singular" if r["clearance_x_deg"] < 15 else ""
        print(
            f"{r['clip']:32s} {r['frames']:6d}  {'':20s} {r['clearance_x_deg']:6.1f} "
            f"{r['clearance_y_deg']:6.1f} {r['clearance_z_deg']:6.1f}{flag}"
        )
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``dirinv`` console script."""
    parser = argparse.ArgumentParser(
        prog="dirinv",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"dirinv {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    an = sub.add_parser("analyze", help="clearance of the root axes of each clip")
    an.add_argument("paths", nargs="*", type=Path, help="DeepMimic files (default: samples)")
    an.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    if args.command == "analyze":
        return _analyze(args.paths or samples(), args.json)
    return 2


if __name__ == "__main__":
    sys.exit(main())
