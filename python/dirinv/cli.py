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
  dirinv features amass/ --kind hml3d --model smplh/model.npz --out HumanML3D/
  dirinv humanml3d build --amass AMASS/ --index index.csv --model body_models/smplh/ \
      --humanact12 pose_data/humanact12 --out HumanML3D/
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence

from ._core import __version__
from ._direction import SEARCHES, parse_direction_spec
from ._job import Job, Outcome, Progress, run_job
from ._job.tasks import (
    HML3D_READERS,
    analyze_file,
    features_file,
    features_targets,
    hml3d_file,
    hml3d_targets,
)
from ._job.tasks import analyze_motion as analyze_motion  # the per-clip report, public here too
from ._job.tasks import is_character_file as _is_character_file
from ._job.tasks import is_motion_npz as _is_motion_npz
from ._samples import samples
from .humanml3d import build as hml3d_build
from .io._dispatch import motion_suffixes

# ----------------------------------------------------------------------------- files


def collect_paths(paths: Sequence[Path], suffixes: Optional[Sequence[str]] = None) -> List[Path]:
    """Files given, plus motion files found (recursively, sorted) in folders given.

    Folders contribute files with one of ``suffixes``: by default those of the motion formats
    (:func:`dirinv.io._dispatch.motion_suffixes`: ``.bvh`` files, DeepMimic ``.txt``/``.json``
    clips, character files skipped, and ``.npz`` files that are AMASS clips or saved Motions,
    feature files skipped); files named explicitly are always kept, so a bad one is reported.
    """
    if suffixes is None:
        suffixes = motion_suffixes()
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


def _report(prog: Progress) -> Callable[[Outcome], None]:
    """Prints a failed file's one line on stderr as soon as it is known."""

    def report(o: Outcome) -> None:
        if o.error is not None:
            lead = "\n" if prog.enabled and prog.done > 1 else ""
            print(f"{lead}error: {o.error}", file=sys.stderr)

    return report


def _run(job: Job, paths: Sequence[Path], what: str, args: argparse.Namespace) -> List[Outcome]:
    """The job over ``paths`` with the --workers / --scheduler / --skip-existing asked for."""
    prog = Progress(len(paths), what, total_bytes=sum(_size(p) for p in paths))
    return run_job(
        job,
        paths,
        workers=args.workers,
        scheduler=args.scheduler,
        skip_existing=getattr(args, "skip_existing", False),
        progress=prog,
        on_outcome=_report(prog),
    )


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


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
    compute = functools.partial(
        analyze_file, min_clearance=args.min_clearance, up=args.up, plot_dir=args.plot
    )
    outcomes = _run(Job(compute), paths, "analyze", args)
    rows = [o.row for o in outcomes if o.error is None]
    failures = sum(o.error is not None for o in outcomes)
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
    paths = collect_paths(args.paths, tuple(HML3D_READERS) if hml3d else None)
    if not paths:
        print("error: no motion files found", file=sys.stderr)
        return 2
    out_dir: Path = args.out
    if not _make_dir(out_dir, "--out"):
        return 2
    compute: Callable[..., Any]
    targets: Callable[..., Any]
    options: Dict[str, Any]
    if hml3d:
        options = dict(out_dir=out_dir, mode=args.mode, model=args.model)
        compute, targets = hml3d_file, hml3d_targets
        clean = [out_dir / "new_joint_vecs", out_dir / "new_joints"]
    else:
        options = dict(
            out_dir=out_dir,
            direction=args.direction,
            kind=args.kind,
            rotation=args.rotation,
            up=args.up,
            dtype=args.dtype,
        )
        compute, targets = features_file, features_targets
        clean = [out_dir]
    job = Job(
        functools.partial(compute, **options),
        functools.partial(targets, **options),
        compress=args.compress == "zlib",
        clean=clean,
    )
    outcomes = _run(job, paths, "features", args)
    for o in outcomes:
        if o.error is None and not o.skipped:
            print(*o.outputs, sep="\n")
    skipped = sum(o.skipped for o in outcomes)
    if skipped:
        print(f"{skipped} of {len(paths)} files skipped: outputs already there", file=sys.stderr)
    failures = sum(o.error is not None for o in outcomes)
    if failures:
        print(f"{failures} of {len(paths)} files failed", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------------------- humanml3d


def cmd_humanml3d_build(args: argparse.Namespace) -> int:
    for flag, path, kind in (
        ("--amass", args.amass, "folder"),
        ("--index", args.index, "file"),
        ("--model", args.model, "folder"),
        ("--humanact12", args.humanact12, "folder"),
    ):
        if path is not None and not (path.is_dir() if kind == "folder" else path.is_file()):
            print(f"error: {flag} {path}: no such {kind}", file=sys.stderr)
            return 2
    if not _make_dir(args.out, "--out"):
        return 2
    reported: List[str] = []

    def report(o: Outcome) -> None:
        if o.error is not None:
            reported.append(o.error)
            print(f"error: {o.error}", file=sys.stderr)

    try:
        res = hml3d_build(
            args.amass, args.index, args.model, args.out, humanact12=args.humanact12,
            mode=args.mode, rep=args.rep, workers=args.workers, scheduler=args.scheduler,
            skip_existing=args.skip_existing, sync=not args.no_sync, on_outcome=report,
        )  # fmt: skip
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    rows = len(res.outcomes)
    skipped = sum(o.skipped for o in res.outcomes)
    done = rows - skipped - len(res.errors)
    print(
        f"{args.out}: {done} rows written, {skipped} skipped (already there), "
        f"{len(res.errors)} failed, of {rows}; {res.frames} vectors (mirrors included)"
    )
    if res.mean is not None:
        print(f"{args.out / 'Mean.npy'}, {args.out / 'Std.npy'}: over every clip written")
    if res.errors:
        print(f"{len(res.errors)} of {rows} rows failed", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------------------- main


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a number of processes >= 1, got {text!r}")
    return n


def _job_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help=f"worker processes (default: every core, {os.cpu_count()} here); output bytes "
        "do not depend on N",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a dask.distributed cluster (e.g. tcp://host:8786; pip install "
        '"dirinv[dask]"); the workers must see the same paths',
    )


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
    _job_options(an)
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
        ".npy files or AMASS .npz clips (with --model), written as "
        "<out>/new_joint_vecs/NAME.npy and <out>/new_joints/NAME.npy",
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
    fe.add_argument(
        "--dtype",
        choices=["float32", "float64"],
        help="dtype of the feature arrays (default: the clip's, float64 for BVH and DeepMimic)",
    )
    fe.add_argument(
        "--compress",
        choices=["none", "zlib"],
        default="none",
        help="'none' (default): stored .npz entries, written at copying speed; 'zlib': ~20%% "
        "smaller float64 files, but deflating costs more CPU than computing the features",
    )
    fe.add_argument(
        "--skip-existing",
        action="store_true",
        help="leave out clips whose output exists and is whole (outputs are atomic: resumes a job)",
    )
    _job_options(fe)
    fe.set_defaults(func=cmd_features)

    hm = sub.add_parser(
        "humanml3d",
        help="HumanML3D's dataset: 'build' makes the whole folder from AMASS and index.csv",
    )
    hsub = hm.add_subparsers(dest="hml3d_command", required=True)
    hb = hsub.add_parser(
        "build",
        help="AMASS + index.csv -> joints/, new_joints/, new_joint_vecs/, Mean.npy, Std.npy",
        description="HumanML3D's three notebooks in one command: every row of index.csv read "
        "from AMASS (./pose_data/X/NAME_poses.npy is AMASS/X/NAME_poses.npz) or the "
        "humanact12 folder, trimmed, cropped, mirrored (M-prefixed files), turned into 263-d "
        "vectors and joints, and the corpus Mean/Std. A row that fails is reported with its "
        "line in index.csv; the others go on.",
    )
    hb.add_argument("--amass", type=Path, required=True, metavar="DIR", help="the AMASS folder")
    hb.add_argument("--index", type=Path, required=True, metavar="CSV",
                    help="HumanML3D's index.csv")  # fmt: skip
    hb.add_argument("--model", type=Path, required=True, metavar="DIR",
                    help="body models: DIR/male/model.npz, DIR/female/model.npz (SMPL-H), "
                    "DIR/neutral/model.npz for neutral clips in --mode dim")  # fmt: skip
    hb.add_argument("--out", type=Path, required=True, metavar="DIR")
    hb.add_argument("--humanact12", type=Path, metavar="DIR",
                    help="the humanact12 joints (.npy) for its rows")  # fmt: skip
    hb.add_argument("--mode", choices=["legacy", "dim"], default="legacy",
                    help="'legacy' (default): HumanML3D's notebooks, quirks included; 'dim': "
                    "motion-direction yaw, exact 20 fps, its own Mean/Std")  # fmt: skip
    hb.add_argument("--rep", choices=["263", "272"], default="263",
                    help="'263' (default): HumanML3D's vectors; '272': MotionStreamer's "
                    "HumanML3D-272 (Representation_272/, index at 30 fps, joints from "
                    "DIR/neutral/model.npz, SMPL-X neutral in their code)")  # fmt: skip
    hb.add_argument(
        "--skip-existing",
        action="store_true",
        help="leave out rows whose files are whole (resumes a killed build)",
    )
    hb.add_argument(
        "--no-sync",
        action="store_true",
        help="do not fsync each file (faster on slow disks; a kill still leaves whole files, a "
        "power cut may leave empty ones, which --skip-existing redoes)",
    )
    _job_options(hb)
    hb.set_defaults(func=cmd_humanml3d_build)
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
