"""The ``dirinv`` command line: analyse clips and write direction-invariant features.

Conventions
-----------
Files are read with their own conventions: DeepMimic clips are Y-up with (w, x, y, z)
quaternions and face root +X; BVH files are Y-up unless ``--up z`` is given, angles in
degrees, and each rig's facing axis is inferred from its rest pose. Everything dirinv
writes uses (x, y, z, w) quaternions.

Clearance of a root-frame direction r is the smallest angle, over the clip, between g_t(r)
and the vertical line, in degrees. Near 0 the yaw about r is undefined on some frame (a
singularity of the facing direction, as in backflips, crawls and get-ups); the motion
direction chosen by "auto" or "exact" keeps it large.

Examples
--------
  dirinv analyze                          # the bundled sample clips
  dirinv analyze ../shared/data --plot plots
  dirinv features clips/ --direction auto --kind dim --out features/
  dirinv features joints/ --kind hml3d --mode legacy --out HumanML3D/
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import zipfile
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence

import numpy as np

from ._core import __version__
from ._direction import SEARCHES, parse_direction_spec
from ._features import features
from ._files import atomic_save_npy
from ._samples import samples
from ._yaw import clearance
from .humanml3d import features as hml3d_features
from .humanml3d import recover_joints
from .io import read_amass, read_motion
from .io.amass import humanml3d_joints, is_amass_npz
from .motion import Motion
from .search import motion_direction

MOTION_SUFFIXES = (".bvh", ".txt", ".json", ".npz")


def _read_joints_npy(path: Path, model: Optional[Path]) -> np.ndarray:
    """A HumanML3D ``joints/*.npy`` file: (T, 22, 3), or (T, >= 22, 3) cut to 22 as HumanML3D
    does (``[:, :22]``); ``model`` is not needed."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, EOFError):  # NumPy's message for a non-.npy file talks about pickles
        raise ValueError(f"{path}: not a NumPy .npy array file") from None
    if arr.ndim == 3 and arr.shape[1] > 22 and arr.shape[2] == 3:
        arr = arr[:, :22]
    return np.asarray(arr)


def _read_amass_joints(path: Path, model: Optional[Path]) -> np.ndarray:
    """An AMASS ``.npz`` clip as HumanML3D makes its joints: the user's body model, 10 betas,
    every ``int(fps / 20)``-th frame, its Z-up to Y-up axis change (:func:`humanml3d_joints`)."""
    if model is None:
        raise ValueError(
            f"{path}: an AMASS clip needs --model (the SMPL-H or SMPL-X body-model .npz) for "
            "its joints; dirinv never ships or downloads one"
        )
    return humanml3d_joints(read_amass(path, model=model, num_betas=10))


#: Readers of ``--kind hml3d`` by file suffix: each gives a clip's (T, 22, 3) Y-up joints in
#: SMPL order; the one hook for new inputs.
HML3D_READERS = {".npy": _read_joints_npy, ".npz": _read_amass_joints}


# ----------------------------------------------------------------------------- files


def _is_character_file(path: Path) -> bool:
    """DeepMimic character (skeleton) files sit beside clips; they are not motions."""
    if path.suffix.lower() == ".bvh":
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.read(4096)
    except OSError:
        return False
    return '"Skeleton"' in head and '"Frames"' not in head


def _is_motion_npz(path: Path) -> bool:
    """AMASS clips and saved Motions; not feature files, nor AMASS's ``shape.npz``."""
    if is_amass_npz(path):
        return True
    try:
        with np.load(path, allow_pickle=False) as z:
            return "format" in z.files and str(z["format"]).startswith("dirinv.Motion/")
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return False


def collect_paths(
    paths: Sequence[Path], suffixes: Sequence[str] = MOTION_SUFFIXES
) -> List[Path]:
    """Files given, plus motion files found (recursively, sorted) in folders given.

    Folders contribute files with one of ``suffixes``: by default ``.bvh`` files, DeepMimic
    ``.txt``/``.json`` clips (character files are skipped) and ``.npz`` files that are AMASS
    clips or saved Motions (feature files are skipped); files named explicitly are always
    kept, so a bad one is reported.
    """
    out: List[Path] = []
    for p in paths:
        if p.is_dir():
            found = sorted(
                q
                for q in p.rglob("*")
                if q.is_file()
                and q.suffix.lower() in suffixes
                and not q.name.startswith(".")
                and not q.name.upper().startswith("LICENSE")
                and q.name.upper() != "README.TXT"
                and not _is_character_file(q)
                and (q.suffix.lower() != ".npz" or _is_motion_npz(q))
            )
            out.extend(found)
        else:
            out.append(p)
    seen = set()
    unique = []
    for p in out:
        key = os.path.abspath(p)
        if key not in seen:
            seen.add(key)
            unique.append(p)
    return unique


class Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, total: int, what: str, enabled: Optional[bool] = None):
        self.total = total
        self.what = what
        self.done = 0
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled or self.total <= 1:
            return
        width = 28
        filled = int(width * self.done / self.total)
        bar = "#" * filled + "-" * (width - filled)
        el = time.perf_counter() - self.start
        sys.stderr.write(
            f"\r{self.what} [{bar}] {self.done}/{self.total} {el:5.1f}s {label[:40]:40s}"
        )
        if self.done == self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _read(path: Path, up: Optional[str]) -> Motion:
    if _is_character_file(path):
        raise ValueError(f"{path}: a DeepMimic character file, not a motion clip")
    if up is not None and path.suffix.lower() == ".bvh":
        return read_motion(path, up=up)
    return read_motion(path)


def _report_failure(path: Path, err: BaseException, prog: Progress) -> None:
    """One line on stderr: the file and the reason (the reason names the line if it can)."""
    if isinstance(err, OSError) and err.strerror:
        text = err.strerror[:1].lower() + err.strerror[1:]  # "no such file or directory"
    else:
        text = str(err) or type(err).__name__
    where = str(path)
    msg = text if text.startswith(where) else f"{where}: {text}"
    lead = "\n" if prog.enabled and prog.done else ""
    print(f"{lead}error: {msg}", file=sys.stderr)


def _make_dir(path: Path, flag: str) -> bool:
    """Create an output folder; on failure say why on stderr and return False."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        reason = "a file of that name exists" if path.exists() else (e.strerror or str(e)).lower()
        print(f"error: {flag} {path}: cannot create the folder: {reason}", file=sys.stderr)
        return False
    return True


def _fmt_vec(v: Iterable[float]) -> str:
    return "(" + ", ".join(f"{c:+.3f}" for c in v) + ")"


# ----------------------------------------------------------------------------- analyze


def analyze_motion(motion: Any, min_clearance_deg: float = 30.0) -> Dict[str, Any]:
    """The per-clip report of ``dirinv analyze`` as a JSON-ready dict (angles in degrees)."""
    row: Dict[str, Any] = {
        "clip": Path(motion.source).name if motion.source else motion.name,
        "source": motion.source,
        "frames": motion.num_frames,
        "duration_s": round(motion.duration, 6),
        "fps": round(1.0 / motion.frame_time, 6),
        "up": motion.up,
        "facing": list(motion.facing),
        "lateral": list(motion.lateral),
    }
    for axis in "xyz":
        c = clearance(motion, axis)
        row[f"clearance_{axis}_deg"] = float(np.degrees(np.min(c)))
    row["clearance_facing_deg"] = float(np.degrees(np.min(clearance(motion, motion.facing))))
    auto = motion_direction(motion, method="auto", min_clearance=math.radians(min_clearance_deg))
    exact = motion_direction(motion, method="exact")
    row["auto"] = {
        "direction": [float(c) for c in auto.direction],
        "clearance_deg": float(np.degrees(auto.clearance)),
        "rule": str(getattr(auto, "rule", "")),
    }
    row["exact"] = {
        "direction": [float(c) for c in exact.direction],
        "clearance_deg": float(np.degrees(exact.clearance)),
        "worst_frame": int(exact.worst_frame),
    }
    row["facing_near_singular"] = row["clearance_facing_deg"] < min_clearance_deg
    return row


def _print_table(rows: List[Dict[str, Any]], min_clearance_deg: float) -> None:
    head = (
        f"{'clip':28s} {'frames':>6s} {'sec':>6s} | {'X':>5s} {'Y':>5s} {'Z':>5s} "
        f"{'face':>5s} | {'auto (rule)':15s} | {'exact optimum':30s}"
    )
    print("min clearance over the clip, degrees (0 = singular frame)")
    print(head.rstrip())
    print("-" * len(head.rstrip()))
    for r in rows:
        auto = r["auto"]
        ex = r["exact"]
        flag = "  !! facing near-singular" if r["facing_near_singular"] else ""
        auto_txt = f"{auto['clearance_deg']:5.1f} ({auto['rule']})"
        ex_txt = f"{ex['clearance_deg']:5.1f} {_fmt_vec(ex['direction'])}"
        line = (
            f"{r['clip'][:28]:28s} {r['frames']:6d} {r['duration_s']:6.2f} | "
            f"{r['clearance_x_deg']:5.1f} {r['clearance_y_deg']:5.1f} {r['clearance_z_deg']:5.1f} "
            f"{r['clearance_facing_deg']:5.1f} | {auto_txt:15s} | {ex_txt:30s}{flag}"
        )
        print(line.rstrip())
    print(
        f"\nflagged: facing clearance < {min_clearance_deg:g} deg. 'auto' keeps the facing axis, "
        "else the lateral axis, if clear enough, else the exact optimum."
    )


def _plots(motion: Any, path: Path, out_dir: Path, row: Dict[str, Any]) -> Dict[str, str]:
    """The three PNGs of one clip (sphere, clearance, features), as ``{kind: path}``."""
    from .plot import plot_report  # on demand: matplotlib is optional

    auto = np.array(row["auto"]["direction"])
    exact = np.array(row["exact"]["direction"])
    paths = plot_report(
        motion,
        out_dir,
        name=path.stem,
        directions={"facing": "facing", "lateral": "lateral", "auto": auto, "optimum": exact},
        dim_direction=auto,
    )
    return {k: str(v) for k, v in paths.items()}


def cmd_analyze(args: argparse.Namespace) -> int:
    if not 0.0 <= args.min_clearance <= 90.0:
        print(
            f"error: --min-clearance must be between 0 and 90 degrees, got {args.min_clearance:g}",
            file=sys.stderr,
        )
        return 2
    if args.plot is not None and not _make_dir(args.plot, "--plot"):
        return 2
    paths = collect_paths(args.paths) if args.paths else samples()
    if not paths:
        print("error: no motion files found", file=sys.stderr)
        return 2
    rows, failures = [], 0
    prog = Progress(len(paths), "analyze")
    for p in paths:
        try:
            m = _read(p, args.up)
            row = analyze_motion(m, args.min_clearance)
            if args.plot is not None:
                row["plots"] = _plots(m, p, args.plot, row)
            rows.append(row)
        except Exception as e:  # noqa: BLE001 - one bad file must not stop the rest
            failures += 1
            _report_failure(p, e, prog)
        prog.step(p.name)
    if args.json:
        print(json.dumps(rows, indent=2))
    elif rows:
        _print_table(rows, args.min_clearance)
        n_png = sum(len(r.get("plots", {})) for r in rows)
        if args.plot is not None:
            print(f"plots: {n_png} PNG files in {args.plot}")
    if failures:
        print(f"{failures} of {len(paths)} files failed", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------------------- features


def _hml3d_one(path: Path, args: argparse.Namespace, out_dir: Path) -> Path:
    """One clip of ``--kind hml3d``: HumanML3D's two files, named as its own output."""
    reader = HML3D_READERS.get(path.suffix.lower())
    if reader is None:
        known = ", ".join(sorted(HML3D_READERS))
        raise ValueError(
            f"{path}: --kind hml3d reads joint files ({known}: .npy (T, 22, 3) Y-up positions "
            "in SMPL order, or AMASS .npz clips with --model)"
        )
    vecs = hml3d_features(reader(path, args.model), mode=args.mode or "legacy")
    target = out_dir / "new_joint_vecs" / f"{path.stem}.npy"
    atomic_save_npy(out_dir / "new_joints" / f"{path.stem}.npy", recover_joints(vecs))
    return atomic_save_npy(target, vecs)


def _features_usage_error(args: argparse.Namespace) -> Optional[str]:
    """Flags that do not apply to ``--kind`` (a usage error before any file is read)."""
    if args.kind == "hml3d":
        if args.direction != "auto":
            return (
                "--direction does not apply to --kind hml3d (its --mode dim picks the motion "
                "direction per clip); leave it out"
            )
        if args.rotation != "quat":
            return "--rotation does not apply to --kind hml3d (its layout has 6D rotations)"
        return None
    if args.mode is not None:
        return "--mode applies to --kind hml3d only"
    if args.model is not None:
        return "--model applies to --kind hml3d only"
    return None


def cmd_features(args: argparse.Namespace) -> int:
    usage = _features_usage_error(args)
    if usage:
        print(f"error: {usage}", file=sys.stderr)
        return 2
    if args.model is not None and not args.model.is_file():
        print(f"error: --model {args.model}: no such file", file=sys.stderr)
        return 2
    hml3d = args.kind == "hml3d"
    try:
        spec = parse_direction_spec(args.direction, "direction")
    except (TypeError, ValueError) as e:
        print(f"error: --direction: {e}", file=sys.stderr)
        return 2
    # gf takes no direction and dif each rig's own facing axis (features() checks that a
    # given one equals it, per file): only what can never work is a usage error here.
    given = spec != "auto"
    wrong = (args.kind == "gf" and given) or (args.kind == "dif" and spec in SEARCHES and given)
    if wrong and not hml3d:
        print(
            f"error: --direction applies to --kind dim only ('{args.kind}' uses "
            + ("each rig's facing axis" if args.kind == "dif" else "no direction")
            + "); leave it out",
            file=sys.stderr,
        )
        return 2
    paths = collect_paths(args.paths, tuple(HML3D_READERS) if hml3d else MOTION_SUFFIXES)
    if not paths:
        print("error: no motion files found", file=sys.stderr)
        return 2
    out_dir: Path = args.out
    if not _make_dir(out_dir, "--out"):
        return 2
    failures = 0
    prog = Progress(len(paths), "features")
    written = []
    for p in paths:
        try:
            if hml3d:
                written.append(_hml3d_one(p, args, out_dir))
            else:
                m = _read(p, args.up)
                m.source = str(p.resolve())  # provenance that still means something elsewhere
                f = features(m, direction=args.direction, kind=args.kind, rotation=args.rotation)
                written.append(f.save(out_dir / f"{p.stem}.npz"))
        except Exception as e:  # noqa: BLE001
            failures += 1
            _report_failure(p, e, prog)
        prog.step(p.name)
    for w in written:
        print(w)
    if failures:
        print(f"{failures} of {len(paths)} files failed", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dirinv", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"dirinv {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    an = sub.add_parser(
        "analyze",
        help="clearance of the root axes, the auto choice and the exact optimum per clip",
        description="Per clip: frames, duration, min clearance of root X, Y, Z and the facing "
        "axis, the 'auto' motion direction and the exact optimum (degrees).",
    )
    an.add_argument(
        "paths", nargs="*", type=Path, help="files or folders (default: bundled samples)"
    )
    an.add_argument("--json", action="store_true", help="print JSON instead of a table")
    an.add_argument("--plot", type=Path, metavar="DIR", help="write sphere/clearance/feature PNGs")
    an.add_argument(
        "--min-clearance",
        type=float,
        default=30.0,
        metavar="DEG",
        help="clearance the 'auto' rule requires, and the flag threshold (default 30)",
    )
    an.add_argument("--up", choices=["y", "z"], help="world vertical of BVH files (default y)")
    an.set_defaults(func=cmd_analyze)

    fe = sub.add_parser(
        "features",
        help="write one .npz of direction-invariant features per clip",
        description="Features per clip as .npz (arrays + metadata: direction, clearance, "
        "conventions, source, version). Files are written atomically.",
    )
    fe.add_argument("paths", nargs="+", type=Path, help="files or folders")
    fe.add_argument("--out", type=Path, required=True, metavar="DIR")
    fe.add_argument(
        "--direction",
        default="auto",
        help="'auto' (default), 'exact', 'grid', 'facing', 'lateral', a root axis "
        "('x', '-z', ...) or 'x,y,z'",
    )
    fe.add_argument(
        "--kind",
        default="dim",
        choices=["gf", "dif", "dim", "hml3d"],
        help="dirinv's feature sets, or hml3d: HumanML3D's 263-d vectors of (T, 22, 3) joint "
        ".npy files, written as <out>/new_joint_vecs/NAME.npy and <out>/new_joints/NAME.npy",
    )
    fe.add_argument(
        "--mode",
        choices=["legacy", "dim"],
        help="--kind hml3d: 'legacy' (default, HumanML3D's own) or 'dim' (motion direction)",
    )
    fe.add_argument(
        "--model",
        type=Path,
        metavar="SMPLH.npz",
        help="--kind hml3d: the SMPL-H/SMPL-X body-model .npz that AMASS input needs",
    )
    fe.add_argument("--rotation", default="quat", choices=["quat", "6d"])
    fe.add_argument("--up", choices=["y", "z"], help="world vertical of BVH files (default y)")
    fe.set_defaults(func=cmd_features)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``dirinv`` console script."""
    args = build_parser().parse_args(argv)
    if getattr(args, "direction", None) and "," in str(args.direction):
        try:
            args.direction = [float(c) for c in args.direction.split(",")]
        except ValueError:
            print(f"error: --direction {args.direction!r} is not 'x,y,z'", file=sys.stderr)
            return 2
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print(
            "\ninterrupted; finished files are complete, no partial file was left", file=sys.stderr
        )
        return 130


if __name__ == "__main__":
    sys.exit(main())
