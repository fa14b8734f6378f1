"""Type stubs of ``dirinv._core``, the compiled PyO3 layer over the Rust core.

These are the low-level entry points: every buffer is a C-contiguous NumPy array of float32
or float64, all of one dtype per call (the batch kernels read any shape flat, the others take
1-D arrays), and results are written into ``out``. The
public, validated NumPy API is :mod:`dirinv._api` (re-exported by :mod:`dirinv`); call these
directly only with buffers prepared the same way.

Conventions: ``direction`` is a unit 3-vector in the root frame, ``up`` is ``"y"`` or ``"z"``,
``scalar_first`` selects (w, x, y, z) rows over (x, y, z, w). ``k`` is the number of vectors
per quaternion (the quaternions are constant over the trailing broadcast axes).

Errors: a bad row raises :class:`RowError` (a ``ValueError``) with
``args == (message, argument, flat_row, problem)``, ``problem`` being ``"zero norm"`` or
``"not finite"`` -- unless ``on_invalid="nan"``, which writes NaN for that row (a bad
quaternion: all of its frame's outputs; a non-finite vector: that vector) and goes on; bad
lengths or directions raise ``ValueError``; buffers of another dtype raise ``TypeError``;
an input that overlaps an output is copied first (``out=`` an input works in place, reading
the input as it was), and two outputs that overlap raise :class:`OverlapError` before
anything is written (the core borrows every buffer separately).

Interrupts: the batch kernels run in chunks of about 16 M values and check for signals
between chunks; ``search_clips`` is watched every 10 ms. A Ctrl-C raises
``KeyboardInterrupt``; ``out`` then holds the rows before the interrupted chunk (written)
and unspecified values after.
"""

from typing import Any, Dict, List, Optional, Tuple, TypeVar, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "RowError",
    "OverlapError",
    "set_num_threads",
    "get_num_threads",
    "_after_fork_in_child",
    "_set_kernel",
    "_kernel",
    "_kernels",
    "crc32",
    "first_bad_row",
    "sign_continuous",
    "yaw_small",
    "yaw_vectors_small",
    "quat_small",
    "yaw_angle",
    "yaw_quat",
    "canonicalize",
    "clearance",
    "multiply",
    "rotate",
    "to_invariant",
    "global_quat",
    "forward_kinematics",
    "global_positions",
    "canonicalize_with_vectors",
    "BvhParseError",
    "parse_bvh",
    "deepmimic_frames",
    "SearchResult",
    "search_clips",
    "fibonacci_sphere",
    "hml3d_legacy",
    "hml3d_prepare",
    "hml3d_assemble",
]

__version__: str

_Float = TypeVar("_Float", np.float32, np.float64)
_Vec3 = Union[Tuple[float, float, float], "list[float]"]

class RowError(ValueError):
    """A row of an input batch is unusable. args: (message, argument, flat row, problem)."""

    args: Tuple[str, str, int, str]

class OverlapError(ValueError):
    """Two outputs of a batch call overlap in memory (the call writes nothing). args:
    (message, output, other output)."""

    args: Tuple[str, str, str]

def set_num_threads(n: int) -> None:
    """Sets the number of worker threads dirinv uses; 0 restores the default."""

def get_num_threads() -> int:
    """The number of worker threads dirinv uses now."""

def _after_fork_in_child() -> None:
    """Marks this process as a forked child: its next call builds a thread pool of its own
    (the parent's threads are not copied by ``fork``). ``dirinv`` registers it with
    ``os.register_at_fork``."""

def _set_kernel(name: str) -> str:
    """Chooses the fused yaw kernel's path (``"auto"``, ``"avx2"``, ``"portable"`` or
    ``"scalar"``) for every later call and returns the previous choice. Raises
    ``ValueError`` for another name, or for ``"avx2"`` on a CPU without AVX2. For tests;
    ``DIRINV_KERNEL`` sets it at import."""

def _kernel() -> str:
    """The name of the path the fused yaw kernel takes now (``"auto"`` resolved)."""

def _kernels() -> List[str]:
    """The names of the paths this CPU can run, fastest first."""

def first_bad_row(a: npt.NDArray[Any], quat: bool) -> Optional[Tuple[int, str]]:
    """The first row (flat index over ``a.shape[:-1]``) of a C-contiguous float32/float64
    array holding NaN or infinity or, with ``quat``, all zeros: ``(row, "not finite" | "zero
    norm")``, or None; one pass, the GIL released for large arrays."""

def sign_continuous(quat: npt.NDArray[Any], scalar_first: bool, out: npt.NDArray[Any]) -> None:
    """``out`` = ``quat`` ((T, ..., 4), C-contiguous float32/float64, ``out`` alike) made
    sign-continuous along its first axis, in one pass with the GIL released."""

def yaw_small(
    op: int,
    quat: Any,
    direction: Any,
    up: Any,
    scalar_first: Any,
    out: Any,
    on_invalid: Any,
) -> Any:
    """``yaw_angle``/``yaw_quat``/``canonicalize``/``clearance`` (``op`` 0-3) of a small
    C-contiguous float32/float64 array in plain form (axis-name direction, ``up`` None, "y"
    or "z", bool ``scalar_first``, ``on_invalid`` "raise"/"nan", ``out`` None or the right
    array apart from ``quat``), or None for the Python path (anything else, a bad row)."""

def yaw_vectors_small(
    op: int,
    quat: Any,
    vectors: Any,
    direction: Any,
    up: Any,
    scalar_first: Any,
    out: Any,
    on_invalid: Any,
) -> Any:
    """``to_invariant`` (``op`` 0) or ``canonicalize_with_vectors`` (``op`` 1, a pair of
    arrays) of small arrays of one dtype in plain form (``out`` None or the right arrays
    apart from the inputs); None for the Python path."""

def quat_small(
    op: int, a: Any, b: Any, scalar_first: Any, out: Any, on_invalid: Any
) -> Optional[npt.NDArray[Any]]:
    """``rotate(a, b)`` (``op`` 0) or ``multiply(a, b)`` (``op`` 1) of small arrays of one
    dtype in plain form (bool ``scalar_first``, ``out`` None or the right array apart from
    the inputs); None for the Python path."""

def crc32(data: npt.NDArray[np.uint8], value: int = 0) -> int:
    """``zlib.crc32`` of the bytes of a C-contiguous 1-D uint8 array, continuing from
    ``value``, with the GIL released (several times zlib's speed)."""

def yaw_angle(
    quat: npt.NDArray[_Float],
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """theta in (-pi, pi] of each quaternion row (4 values) into ``out`` (1 value per row)."""

def yaw_quat(
    quat: npt.NDArray[_Float],
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """g_y (w >= 0) of each quaternion row into ``out`` (4 values per row, input layout)."""

def canonicalize(
    quat: npt.NDArray[_Float],
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """g_0 = g_y * g of each quaternion row into ``out`` (4 values per row, input layout)."""

def clearance(
    quat: npt.NDArray[_Float],
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """arccos(|g(r) . up|) in [0, pi/2] of each quaternion row into ``out`` (1 per row)."""

def multiply(
    a: npt.NDArray[_Float],
    b: npt.NDArray[_Float],
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Row-wise Hamilton product a * b of normalised rows; ``a``, ``b``, ``out`` of one length."""

def rotate(
    quat: npt.NDArray[_Float],
    vectors: npt.NDArray[_Float],
    k: int,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Rotates the ``k`` vectors of each frame by its (normalised) quaternion."""

def global_quat(
    parents: npt.NDArray[np.int64],
    offsets: npt.NDArray[_Float],
    local_quat: npt.NDArray[_Float],
    out_quat: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Global rotations of a kinematic tree: ``local_quat``/``out_quat`` hold 4 J values a frame."""

def forward_kinematics(
    parents: npt.NDArray[np.int64],
    offsets: npt.NDArray[_Float],
    local_quat: npt.NDArray[_Float],
    root_pos: npt.NDArray[_Float],
    local_pos: Optional[npt.NDArray[_Float]],
    out_quat: npt.NDArray[_Float],
    out_pos: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Global rotations and positions in one pass per frame (``dirinv.forward_kinematics``)."""

def global_positions(
    parents: npt.NDArray[np.int64],
    offsets: npt.NDArray[_Float],
    global_quat: npt.NDArray[_Float],
    root_pos: npt.NDArray[_Float],
    local_pos: Optional[npt.NDArray[_Float]],
    out_pos: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Global positions from global rotations already computed (each row normalised)."""

def to_invariant(
    quat: npt.NDArray[_Float],
    vectors: npt.NDArray[_Float],
    k: int,
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """Rotates the ``k`` vectors of each frame by g_y of its quaternion, in one pass."""

def canonicalize_with_vectors(
    quat: npt.NDArray[_Float],
    vectors: npt.NDArray[_Float],
    k: int,
    direction: _Vec3,
    up: str,
    scalar_first: bool,
    out_quat: npt.NDArray[_Float],
    out_vectors: npt.NDArray[_Float],
    on_invalid: str = "raise",
) -> None:
    """canonicalize into ``out_quat`` and to_invariant of ``k`` vectors per frame into
    ``out_vectors``, reading every input once."""

class BvhParseError(ValueError):
    """The content of a BVH file is malformed. args: (message, line); line 0: no particular line."""

    args: Tuple[str, int]

def parse_bvh(data: bytes) -> Dict[str, Any]:
    """Parses the bytes of a BVH file (GIL released, frames in parallel).

    Returns a dict: ``names`` (list of str, End Sites as ``<parent>_end``), ``parents`` (J,)
    int64, ``offsets`` (J, 3), ``end_site`` (list of bool), ``channels`` (list of str per
    joint), ``frame_time`` (float), ``root_pos`` (T, 3), ``local_quat`` (T, J, 4) (x, y, z, w),
    ``local_pos`` (T, J, 3) or None. Raises :class:`BvhParseError`.
    """

def deepmimic_frames(data: bytes) -> Optional[npt.NDArray[np.float64]]:
    """The ``"Frames"`` table of a DeepMimic motion file's bytes as a (rows, cols) array, or
    None when the one-pass reader does not apply (parse the JSON fully then)."""

@final
class SearchResult:
    """One scored direction of a search (immutable).

    ``method`` is the search that produced it: "grid", "exact", "auto" or "score" (the
    clearance of a given direction; the root axes of a report). ``rule`` is the rule of
    method "auto" that fired ("facing", "lateral" or "exact"), else None. ``case`` and
    ``hull_vertices`` are set when the exact optimum was computed, ``grid_index`` (the index
    of ``direction`` in ``fibonacci_sphere(samples)``) for method "grid" only.
    """

    @property
    def method(self) -> str: ...
    @property
    def rule(self) -> Optional[str]: ...
    @property
    def direction(self) -> Tuple[float, float, float]: ...
    @property
    def clearance(self) -> float: ...
    @property
    def worst_frame(self) -> int: ...
    @property
    def max_dot(self) -> float: ...
    @property
    def case(self) -> Optional[str]: ...
    @property
    def grid_index(self) -> Optional[int]: ...
    @property
    def hull_vertices(self) -> Optional[int]: ...

def search_clips(
    clips: List[npt.NDArray[_Float]],
    up: str,
    scalar_first: bool,
    method: str,
    samples: int,
    facing: _Vec3,
    lateral: _Vec3,
    min_clearance: float,
    accel: Optional[str] = None,
) -> List[Union[List[SearchResult], BaseException]]:
    """Motion-direction search over clips of flat quaternion buffers (GIL released, clips in
    parallel). ``method``: "grid", "exact", "auto", "report" or "score"; ``accel``: "tree"
    (None) or "scan", grid only. Per clip, a list of :class:`SearchResult` (five for
    "report": root +X, +Y, +Z, the automatic choice, the exact optimum; one otherwise) or
    the exception that clip raised."""

def fibonacci_sphere(n: int) -> npt.NDArray[np.float64]:
    """The ``n`` directions of the symmetric spherical Fibonacci lattice, shape (n, 3)."""

# --- humanml3d (flat float64 buffers; dirinv.humanml3d checks shapes and finiteness)
def hml3d_legacy(
    joints: npt.NDArray[np.float64],
    frames: int,
    lengths: npt.NDArray[np.float64],
    feet_threshold: float,
) -> npt.NDArray[np.float64]: ...
def hml3d_prepare(
    joints: npt.NDArray[np.float64], frames: int, lengths: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]: ...
def hml3d_assemble(
    pos: npt.NDArray[np.float64],
    frames: int,
    angle: float,
    phi: npt.NDArray[np.float64],
    feet_threshold: float,
    fold: bool,
) -> npt.NDArray[np.float64]: ...
