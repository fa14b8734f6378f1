"""The docstring sections that the NumPy, torch and Dask front ends share, written once.

A front end's function keeps its explicit ``def`` (the signature mypy, stubtest and IDEs
read) and a numpydoc docstring of its own; where a parameter's description is common, its
body is a placeholder line, ``{name}`` alone on the line, which :func:`shared_doc` fills
from this module when the function is defined:

.. code-block:: python

    @shared_doc("torch")
    def yaw_angle(quat, direction="x", *, up=None, ...):
        '''...
        on_invalid : {"raise", "nan"}
            {on_invalid}
        '''

A placeholder takes the front end's own text if it has one (``FRONTEND_SECTIONS``), else
the common one (``SECTIONS``), indented as the placeholder was; a name found in neither
fails at import. ``{conventions}``, at the indentation of a parameter's name, is three
whole entries: ``direction``, ``up`` and ``scalar_first``, in the front end's words.
Braces anywhere else in a docstring (``{"raise", "nan"}``) are left alone.
"""

from __future__ import annotations

import re
from typing import Callable, Dict, TypeVar

__all__ = ["FRONTEND_SECTIONS", "SECTIONS", "fill", "shared_doc"]

F = TypeVar("F", bound=Callable[..., object])

#: Sections every front end words the same way.
SECTIONS: Dict[str, str] = {
    "scalar_first": "Quaternion layout: (w, x, y, z) if True, (x, y, z, w) if False; outputs\n"
    "keep the input's layout.",
    "up": 'World vertical: "y" (the paper, DeepMimic, BVH) or "z" (IsaacGym, MimicKit,\n'
    'MuJoCo); world +X is the forward reference in both. None is "y".',
    "broadcast": "Batch shapes broadcast with ``quat``'s, as in NumPy.",
}

#: Sections whose wording depends on the front end (its arrays, its laziness, its devices).
FRONTEND_SECTIONS: Dict[str, Dict[str, str]] = {
    "numpy": {
        "direction": '"x" (facing, DIF), another axis name, a root-frame 3-vector (DIM), a\n'
        ':class:`dirinv.MotionDirection`, "auto", "exact" or "grid" (searched over ``quat``\n'
        'as one clip), "facing"/"lateral" for a Motion.',
        "up": 'World vertical: "y" (the paper, DeepMimic, BVH) or "z" (IsaacGym, MimicKit,\n'
        'MuJoCo); world +X is the forward reference in both. None is "y" for arrays and a\n'
        "Motion's own ``up`` for a Motion (an explicit one that contradicts it raises).",
        "on_invalid": 'Bad rows (NaN, infinity, zero norm): "raise" raises ``ValueError``\n'
        'naming the first one; "nan" makes its output rows NaN and goes on (a bad quaternion\n'
        "makes all of its outputs NaN, a bad vector only that vector).",
        "out": "Preallocated C-contiguous result of the result's shape and dtype, written in\n"
        "place and returned. If the call is interrupted (Ctrl-C: ``KeyboardInterrupt``), the\n"
        "rows before the interrupt are written and the rest are unspecified.",
    },
    "torch": {
        "direction": '"x" (facing, DIF), another axis name, a root-frame 3-vector or tensor\n'
        '(DIM; a tensor is read once), a :class:`dirinv.MotionDirection`, or "auto", "exact"\n'
        'or "grid" (a search on a CPU copy of ``quat``).',
        "on_invalid": 'Bad rows (NaN, infinity, zero norm) raise ("raise"), or give NaN\n'
        'output rows ("nan"; a bad quaternion: all of its outputs; a bad vector: that\n'
        'vector). "raise" on the CPU is the NumPy API\'s ``ValueError`` naming the first bad\n'
        "row; on another device (CUDA) and under ``torch.compile`` it is a device-side\n"
        "``torch._assert_async`` (no host synchronisation; a ``RuntimeError`` naming the\n"
        "argument, on CUDA at the next synchronisation).",
        "out": "Written in place (contiguous, dtype and device of the result) and returned.",
    },
    "dask": {
        "direction": "An axis name or a root-frame 3-vector: known without the data. The\n"
        'searches ("auto", "exact", "grid") need the whole clip: resolve them first\n'
        "(``dirinv.motion_direction(motion).direction``).",
        "on_invalid": 'Bad rows (NaN, infinity, zero norm). "raise" is lazy, like the rest of\n'
        "the graph: building it checks only ``on_invalid``'s spelling, and the ``ValueError``\n"
        "(naming the bad row by its index in the whole array) is raised by ``.compute()``\n"
        "(or ``persist``, ``to_zarr``...) when the chunk that holds the row is computed; a\n"
        'store may have written other chunks by then. "nan": its output rows are NaN, as\n'
        "in the NumPy API.",
    },
}

#: How each front end types ``direction`` in its Parameters.
_DIRECTION_TYPE = {
    "numpy": "str, array_like of shape (3,), or MotionDirection",
    "torch": "str, 3-vector, Tensor, or MotionDirection",
    "dask": "str or array_like of 3 floats",
}


def _conventions(frontend: str) -> str:
    """The ``direction``, ``up`` and ``scalar_first`` entries, whole (name, type, text)."""
    own = FRONTEND_SECTIONS[frontend]

    def body(name: str) -> str:
        text = own[name] if name in own else SECTIONS[name]
        return "\n".join("    " + line for line in text.splitlines())

    return (
        f"direction : {_DIRECTION_TYPE[frontend]}\n{body('direction')}\n"
        f'up : {{"y", "z"}} or None\n{body("up")}\n'
        f"scalar_first : bool\n{body('scalar_first')}"
    )


for _frontend in FRONTEND_SECTIONS:
    #: ``{conventions}``: the three entries every yaw function has, in signature order.
    FRONTEND_SECTIONS[_frontend]["conventions"] = _conventions(_frontend)

_PLACEHOLDER = re.compile(r"^(?P<indent>[ \t]*)\{(?P<name>[a-z_]+)\}[ \t]*$", re.MULTILINE)


def fill(doc: str, frontend: str) -> str:
    """``doc`` with each placeholder line replaced by its section, indented like the line.

    Examples
    --------
    >>> print(fill("on_invalid : {'raise', 'nan'}\\n    {on_invalid}", "torch").splitlines()[1])
        Bad rows (NaN, infinity, zero norm) raise ("raise"), or give NaN
    """
    own = FRONTEND_SECTIONS[frontend]

    def section(m: re.Match[str]) -> str:
        name = m.group("name")
        text = own.get(name, SECTIONS.get(name))
        if text is None:
            raise KeyError(f"no shared docstring section {{{name}}} for the {frontend} front end")
        return "\n".join(m.group("indent") + line for line in text.splitlines())

    return _PLACEHOLDER.sub(section, doc)


def shared_doc(frontend: str) -> Callable[[F], F]:
    """Decorator: fills the placeholders of a function's docstring (see :func:`fill`) and
    returns the function itself, so its signature is what its ``def`` says.

    Examples
    --------
    >>> @shared_doc("numpy")
    ... def f(scalar_first=False):
    ...     '''scalar_first : bool
    ...     {scalar_first}
    ...     '''
    >>> print(f.__doc__.strip())
    scalar_first : bool
        Quaternion layout: (w, x, y, z) if True, (x, y, z, w) if False; outputs
        keep the input's layout.
    """

    def decorate(fn: F) -> F:
        if fn.__doc__:
            fn.__doc__ = fill(fn.__doc__, frontend)
        return fn

    return decorate
