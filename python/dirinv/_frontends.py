"""The one table of the front ends: which operation each of NumPy (:mod:`dirinv`), torch
(:mod:`dirinv.torch`) and Dask (:mod:`dirinv.dask`) offers, and where their signatures
differ on purpose, with the reason.

``tests/test_frontends.py`` holds the front ends to it: every operation a front end exports
is a row here, and each offer's ``inspect.signature`` (parameter names, kinds such as
keyword-only, defaults) equals the first offering front end's, less the parameters the row
says it leaves out. The manual's page ``docs/frontends.md`` is :func:`markdown` of this
table (``python -m dirinv._frontends docs/frontends.md`` writes it; the same test fails
when the committed page differs).

Examples
--------
>>> from dirinv._frontends import OPERATIONS
>>> row = OPERATIONS["yaw_angle"]
>>> sorted(row.offers), row.offers["dask"].without
(['dask', 'numpy', 'torch'], ('out',))
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple

__all__ = ["FRONTENDS", "NOTES", "OPERATIONS", "Offer", "Operation", "markdown", "main"]

#: Front end -> (the module whose attributes are its functions, its name in the manual).
FRONTENDS: Dict[str, Tuple[str, str]] = {
    "numpy": ("dirinv", "NumPy"),
    "torch": ("dirinv.torch", "torch"),
    "dask": ("dirinv.dask", "Dask"),
}


@dataclass(frozen=True)
class Offer:
    """One front end's function for an operation.

    ``without``: parameters of the reference signature (the first offering front end's)
    that this one does not take, and ``reason`` why; empty when the signatures are equal.
    """

    without: Tuple[str, ...] = ()
    reason: str = ""


@dataclass(frozen=True)
class Operation:
    """A row: what the operation does, its offers by front end, and why the others lack it."""

    summary: str
    offers: Mapping[str, Offer]
    absent: Mapping[str, str] = field(default_factory=dict)


_LAZY = (
    "a Dask result is a new lazy array, computed chunk by chunk: writing into a preallocated "
    "array is `dask.array.store`'s job"
)
_BOTH = {"numpy": Offer(), "torch": Offer()}
_ALL = {"numpy": Offer(), "torch": Offer(), "dask": Offer(("out",), _LAZY)}
_BLOCKWISE = (
    "quaternion algebra with no direction to resolve: "
    "`da.map_blocks(dirinv.{0}, ...)` is the whole of it"
)
_WHOLE_CLIP = (
    "computed from the whole clip by `dirinv.features` (its {0}); on Dask arrays "
    "the difference across a chunk boundary needs the slicing this function does"
)

#: Operation name (the function's name in every front end that offers it) -> its row.
OPERATIONS: Dict[str, Operation] = {
    "yaw_angle": Operation("yaw angle theta of each root orientation", _ALL),
    "yaw_quat": Operation("the yaw-removing rotation g_y, as a quaternion", _ALL),
    "canonicalize": Operation("the direction-invariant root orientation g_y * g", _ALL),
    "clearance": Operation("angle between g(r) and the vertical line", _ALL),
    "to_invariant": Operation("vectors rotated by the yaw-removing rotation g_y", _ALL),
    "canonicalize_with_vectors": Operation(
        "`canonicalize` and `to_invariant` of per-frame vectors in one pass",
        _BOTH,
        {
            "dask": "it returns two arrays, which one `map_blocks` graph cannot: "
            "`dirinv.dask.canonicalize` and `dirinv.dask.to_invariant` give the same values"
        },
    ),
    "multiply": Operation(
        "quaternion product a * b", _BOTH, {"dask": _BLOCKWISE.format("multiply")}
    ),
    "rotate": Operation(
        "vectors rotated by quaternions", _BOTH, {"dask": _BLOCKWISE.format("rotate")}
    ),
    "up_in_root": Operation(
        "p_t = g_t^-1(up), the world vertical seen from the root",
        {"numpy": Offer()},
        {
            "torch": "an input of the direction search, which runs on the CPU: "
            "`dirinv.up_in_root(t.numpy())`",
            "dask": _BLOCKWISE.format("up_in_root"),
        },
    ),
    "motion_direction": Operation(
        "the clip's motion direction (the search)",
        _BOTH,
        {"dask": "a search reads the whole clip: compute the clip, search it with NumPy"},
    ),
    "yaw_rate": Operation(
        "the yaw_rate feature, wrap(theta[t] - theta[t+1]) / dt",
        {"dask": Offer()},
        {
            "numpy": _WHOLE_CLIP.format("`yaw_rate` feature"),
            "torch": "not needed by a training loop yet",
        },
    ),
    "velocity": Operation(
        "forward differences over frames, (x[t+1] - x[t]) / dt",
        {"dask": Offer()},
        {
            "numpy": _WHOLE_CLIP.format("`root_planar_vel` and `joint_vel` features"),
            "torch": "`x.diff(dim=0) / dt`",
        },
    ),
}

#: What the signatures cannot show: differences of behaviour, by front end.
NOTES: Dict[str, str] = {
    "numpy": "The reference front end: arrays or a `dirinv.Motion` in, NumPy arrays out "
    "(a scalar for a single quaternion).",
    "torch": 'Tensors in, tensors out, on their device. `on_invalid="raise"` off the CPU and '
    "under `torch.compile` is a device-side assert (a `RuntimeError` naming the argument); "
    "`motion_direction` and the searches run on a CPU copy.",
    "dask": "Frames are the first axis; results are lazy. `direction` must be known without "
    'the data (an axis name or a vector, not a search); `on_invalid="raise"` raises when '
    "the chunk holding the bad row is computed, naming the row's index in the whole array.",
}


def _cell(op: Operation, frontend: str) -> str:
    offer = op.offers.get(frontend)
    if offer is None:
        return "—"
    without = ", ".join(f"`{p}=`" for p in offer.without)
    return f"yes (no {without})" if without else "yes"


def markdown() -> str:
    """The manual's page of the front ends (``docs/frontends.md``), made from the table.

    Returns
    -------
    str
        Markdown (MyST-compatible): the table, the signature differences with their reasons,
        what each front end lacks and why, and the behaviour notes.

    Examples
    --------
    >>> print(markdown().splitlines()[0])
    # The three front ends
    """
    heads = [f"{label} (`{module}`)" for module, label in FRONTENDS.values()]
    lines: List[str] = [
        "# The three front ends",
        "",
        "<!-- Generated from python/dirinv/_frontends.py by "
        "`python -m dirinv._frontends docs/frontends.md`: edit the table there. -->",
        "",
        "The batch functions come in three front ends with the same names, conventions and "
        "defaults. `tests/test_frontends.py` compares their signatures (`inspect.signature`: "
        "names, keyword-only markers, defaults) with this table and fails on any difference "
        "it does not list. Their docstrings share the sections they have in common "
        "(`dirinv._docstrings`).",
        "",
        "| operation | " + " | ".join(heads) + " |",
        "|---|" + "---|" * len(heads),
    ]
    for name, op in OPERATIONS.items():
        cells = " | ".join(_cell(op, f) for f in FRONTENDS)
        lines.append(f"| `{name}`: {op.summary} | {cells} |")
    lines += ["", "## Signature differences", ""]
    same: Dict[Tuple[str, Tuple[str, ...], str], List[str]] = {}  # one line per reason
    for name, op in OPERATIONS.items():
        for frontend, offer in op.offers.items():
            if offer.without:
                same.setdefault((frontend, offer.without, offer.reason), []).append(name)
    for (frontend, without, reason), names in same.items():
        label = FRONTENDS[frontend][1]
        params = ", ".join(f"`{p}`" for p in without)
        lines.append(f"- {label} {', '.join(f'`{n}`' for n in names)}: no {params}; {reason}.")
    lines += ["", "## Not offered", ""]
    for name, op in OPERATIONS.items():
        for frontend, why in op.absent.items():
            lines.append(f"- {FRONTENDS[frontend][1]} has no `{name}`: {why}.")
    lines += ["", "## Behaviour", ""]
    for frontend, note in NOTES.items():
        lines.append(f"- **{FRONTENDS[frontend][1]}.** {note}")
    return "\n".join(lines) + "\n"


def main(argv: Optional[List[str]] = None) -> int:
    """``python -m dirinv._frontends [PATH]``: writes :func:`markdown` to PATH (or stdout).

    Examples
    --------
    >>> import contextlib, io
    >>> buf = io.StringIO()
    >>> with contextlib.redirect_stdout(buf):
    ...     code = main([])
    >>> code, buf.getvalue() == markdown()
    (0, True)
    """
    args = sys.argv[1:] if argv is None else argv
    if args:
        Path(args[0]).write_text(markdown(), encoding="utf-8")
    else:
        sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":  # pragma: no cover - the command line of main()
    raise SystemExit(main())
