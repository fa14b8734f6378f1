"""Rig inference: where a character faces and its right, from the rest pose of its skeleton.

A BVH file does not say where its character faces, and rigs differ (CMU rigs face +Z,
others +X or -Z). :func:`infer_facing` reads it from the rest pose (every rotation the
identity, which is the root's own frame; :meth:`dirinv.Motion.rest_positions`):

1. *lateral*: joints are paired by name into left and right (``Left``/``Right`` anywhere in
   the name, or a single ``L``/``R`` as a prefix before an upper-case letter, digit or
   separator, or as a separated token: ``LeftUpLeg``, ``lThigh``, ``RHipJoint``,
   ``Bip01 L Thigh``, ``hip.R``). The pairs of hips, legs, shoulders and arms are used
   (all pairs if there are none of those); ``lateral`` is the normalised sum of their
   right-minus-left rest-position differences: it points to the character's right.
2. *spine*: from the root to the rest position of the head (else the neck, else a chest or
   spine joint; without any, from the hip pairs' midpoint to the shoulder pairs' midpoint).
3. *facing* = normalise(up_rest x lateral), where up_rest is the file's vertical (``up``) when
   the spine is within 45 degrees of it (a standing rest pose: facing is then exactly
   horizontal at rest) and the spine itself otherwise: "up" crossed with "right" is
   "forward", the side of the belly (DeepMimic's frame: +Y x +Z = +X).

:func:`resolve_facing` completes the axes a caller gives (``facing=``, ``lateral=`` of the
readers) with what the rest pose says. Nothing here reads files.
"""

from __future__ import annotations

import math
import re
import warnings
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._conventions import AXES, Vector3, parse_direction
from .._quat import conjugate, rotate, up_in_root
from ..motion import Motion

__all__ = ["infer_facing", "resolve_facing"]

#: (left joint index, right joint index, the name both share without their side).
Pair = Tuple[int, int, str]

_SEPARATORS = r"[_.\-\s:|]"
_SIDE_WORD = re.compile(r"(?i)(left|right)")
_SIDE_TOKEN = re.compile(rf"(?:^|(?<={_SEPARATORS}))([LlRr])(?={_SEPARATORS}|$)")
_SIDE_PREFIX = re.compile(r"^([LlRr])(?=[A-Z0-9])")
_LIMB = re.compile(
    r"(?i)hip|upleg|thigh|buttock|femur|leg|shoulder|shldr|collar|clavicle|arm|humerus"
)
_HIP = re.compile(r"(?i)hip|upleg|thigh|buttock")
_SHOULDER = re.compile(r"(?i)shoulder|shldr|arm")
_SPINE_KEYS = (("head",), ("neck",), ("chest", "spine", "torso", "abdomen", "back"))
#: Where CMU rigs face, assumed (with a warning) when nothing can be inferred.
_CMU_AXES: Tuple[Vector3, Vector3] = ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))


def _side(name: str) -> Optional[Tuple[str, str]]:
    """``("l" or "r", base name)`` when ``name`` names a left or right body part."""
    m = _SIDE_WORD.search(name) or _SIDE_TOKEN.search(name) or _SIDE_PREFIX.search(name)
    if m is None:
        return None
    side = m.group(1)[0].lower()
    base = (name[: m.start(1)] + name[m.end(1) :]).lower()
    base = re.sub(rf"{_SEPARATORS}+", "_", base).strip("_")
    return side, base


def _lr_pairs(names: Sequence[str]) -> List[Pair]:
    """(left index, right index, base) for every name that has a mirror partner."""
    sides: Dict[str, Dict[str, int]] = {}
    for i, n in enumerate(names):
        s = _side(n)
        if s is not None:
            sides.setdefault(s[1], {}).setdefault(s[0], i)
    return [(v["l"], v["r"], b) for b, v in sides.items() if "l" in v and "r" in v]


def _unit(v: np.ndarray) -> Optional[np.ndarray]:
    """``v`` normalised; ``None`` when it is (nearly) zero or not finite."""
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-9:
        return None
    unit: np.ndarray = v / n
    return unit


def _clean(v: np.ndarray) -> Vector3:
    """A 3-tuple of floats with round-off below 1e-12 (and -0.0) made exactly 0.0."""
    v = np.where(np.abs(v) < 1e-12, 0.0, v) + 0.0
    return (float(v[0]), float(v[1]), float(v[2]))


def _vertical(motion: Motion) -> np.ndarray:
    return np.array(AXES[motion.up])


def _rest_spine(
    names: Sequence[str], rest: np.ndarray, pairs: Sequence[Pair]
) -> Optional[np.ndarray]:
    """Unit vector from the root up the spine at rest (see the module docstring, rule 2)."""
    lower = [n.lower() for n in names]
    for keys in _SPINE_KEYS:
        for j, n in enumerate(lower):
            if j > 0 and any(k in n for k in keys) and _side(names[j]) is None:
                s = _unit(rest[j] - rest[0])
                if s is not None:
                    return s
    hips = [(a, b) for a, b, base in pairs if _HIP.search(base)]
    shoulders = [(a, b) for a, b, base in pairs if _SHOULDER.search(base)]
    if hips and shoulders:
        lo = np.mean([(rest[a] + rest[b]) / 2 for a, b in hips], axis=0)
        hi = np.mean([(rest[a] + rest[b]) / 2 for a, b in shoulders], axis=0)
        return _unit(hi - lo)
    return None


def _rest_up(vertical: np.ndarray, spine: np.ndarray) -> np.ndarray:
    """The rest pose's "up": the file's vertical axis when the spine is within 45 degrees of
    it (a standing rest pose; facing then comes out exactly horizontal at rest), else the
    spine itself (rigs modelled lying along another axis)."""
    return vertical if float(spine @ vertical) > math.cos(math.radians(45.0)) else spine


def infer_facing(motion: Motion) -> Tuple[Optional[Vector3], Optional[Vector3]]:
    """Infer the root-frame ``facing`` and ``lateral`` axes of a rig from its rest pose.

    ``lateral`` is the normalised sum of the right-minus-left rest-position differences of
    the left/right pairs of hips, legs, shoulders and arms (found by name; all pairs when
    none of those); ``facing`` = normalise(up_rest x lateral), where up_rest is the file's
    vertical if the spine (root to head, or neck, chest, spine) is within 45 degrees of it,
    else the spine. See :mod:`dirinv.io.rig` for the name rules. A rest pose whose
    left-right axis lies within 60 degrees of its spine (a rig whose bones all point one
    way until its rotations pose it, as Bandai Namco's) is no guide: the same rules then
    run on the clip's mean pose in the root frame, with the mean world vertical seen from
    the root as "up" (lateral made perpendicular to it).

    Parameters
    ----------
    motion : Motion
        Its joint names, ``offsets``, ``parents`` and ``up``; its frames only for a
        degenerate rest pose.

    Returns
    -------
    (facing, lateral) : tuple of two 3-tuples, or (None, None)
        Unit, perpendicular root-frame vectors; ``None`` for what cannot be inferred
        (no left/right pairs, or no spine).

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import Motion
    >>> from dirinv.io import infer_facing
    >>> m = Motion(["hips", "lThigh", "rThigh", "head"], [-1, 0, 0, 0],
    ...            [[0, 0, 0], [8, 0, 0], [-8, 0, 0], [0, 50, 0]], 0.01, "y",
    ...            np.zeros((1, 3)), np.tile([0.0, 0, 0, 1], (1, 4, 1)))
    >>> infer_facing(m)
    ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    """
    names = motion.joint_names
    axes = _axes(names, motion.rest_positions(), _vertical(motion))
    if axes[2] and motion.num_frames:
        # A rest pose whose left-right axis runs along its spine (Bandai Namco's rig: every
        # bone along +X until the rotations pose it) says nothing: the clip's own mean
        # pose, in the root's frame, with the mean world vertical seen from the root.
        gp = motion.global_positions()
        inv = conjugate(np.asarray(motion.root_quat, dtype=np.float64))
        pose = rotate(inv[:, None], gp - gp[:, :1]).mean(axis=0)
        up = _unit(up_in_root(motion.root_quat, up=motion.up).mean(axis=0))
        if up is not None:
            posed = _axes(names, pose, up, fixed_up=True)
            if posed[1] is not None and not posed[2]:
                axes = posed
    f, lat, _ = axes
    return (None if f is None else _clean(f)), (None if lat is None else _clean(lat))


def _axes(
    names: Sequence[str], pos: np.ndarray, vertical: np.ndarray, fixed_up: bool = False
) -> Tuple[Optional[np.ndarray], Optional[np.ndarray], bool]:
    """(facing, lateral, degenerate) of joint positions ``pos`` (J, 3) in the root frame by
    the rules of :func:`infer_facing`; ``degenerate`` when the left-right axis is within 60
    degrees of the spine. ``fixed_up``: ``vertical`` is the up direction whatever the spine."""
    pairs = _lr_pairs(names)
    use = [p for p in pairs if _LIMB.search(p[2])] or pairs
    if not use:
        return None, None, False
    lat = _unit(np.sum([pos[rgt] - pos[lft] for lft, rgt, _ in use], axis=0))
    if lat is None:
        return None, None, False
    spine = _rest_spine(names, pos, pairs)
    if spine is None:
        return None, lat, False
    degenerate = abs(float(lat @ spine)) > math.cos(math.radians(60.0))
    up = vertical if fixed_up else _rest_up(vertical, spine)
    if fixed_up:  # horizontal in the mean: off the up direction
        lat = _unit(lat - float(lat @ up) * up)
        if lat is None:
            return None, None, True
    return _unit(np.cross(up, lat)), lat, degenerate


def _perpendicular(f: np.ndarray, hint: Optional[Vector3], vertical: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to ``f``: ``hint`` projected off ``f``, else f x vertical
    (forward x up = right), else f x X or f x Y (a unit ``f`` is parallel to one at most)."""
    candidates = [np.cross(f, ref) for ref in (vertical, np.eye(3)[0], np.eye(3)[1])]
    if hint is not None:
        h = np.array(hint)
        candidates.insert(0, h - (h @ f) * f)
    for c in candidates:
        u = _unit(c)
        if u is not None:
            return u
    raise AssertionError(f"no axis perpendicular to {f.tolist()}")  # unreachable


def resolve_facing(
    motion: Motion, facing: Any = None, lateral: Any = None
) -> Tuple[Vector3, Vector3]:
    """The rig's ``(facing, lateral)``: what the caller gives, completed from the rest pose.

    - both given: they are used as they are (they must be perpendicular);
    - ``facing`` only: the inferred ``lateral`` made perpendicular to it (else
      facing x up, "forward x up = right");
    - ``lateral`` only: facing = normalise(up_rest x lateral), with the rest pose's spine as
      :func:`infer_facing` takes it;
    - neither: :func:`infer_facing`, and when it cannot tell, CMU's +Z and -X with a
      ``UserWarning``.

    Parameters
    ----------
    motion : Motion
        The rig (its rest pose and ``up``).
    facing, lateral : str or array_like of 3 floats, optional
        Root-frame axes ("z", "-x", or a non-zero 3-vector).

    Returns
    -------
    (facing, lateral) : tuple of two 3-tuples of floats
        Unit and perpendicular.

    Raises
    ------
    ValueError
        For axes that are not perpendicular, unknown names or zero vectors, or a
        ``lateral`` along the rig's spine.

    Examples
    --------
    >>> import numpy as np
    >>> from dirinv import Motion
    >>> from dirinv.io.rig import resolve_facing
    >>> m = Motion(["hips", "lThigh", "rThigh", "head"], [-1, 0, 0, 0],
    ...            [[0, 0, 0], [8, 0, 0], [-8, 0, 0], [0, 50, 0]], 0.01, "y",
    ...            np.zeros((1, 3)), np.tile([0.0, 0, 0, 1], (1, 4, 1)))
    >>> resolve_facing(m)
    ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
    >>> resolve_facing(m, facing="-z")
    ((0.0, 0.0, -1.0), (-1.0, 0.0, 0.0))
    >>> resolve_facing(m, lateral="x")
    ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))
    """
    if facing is not None and lateral is not None:
        f = np.array(parse_direction(facing, "facing"))
        lat = np.array(parse_direction(lateral, "lateral"))
        if abs(float(f @ lat)) > 1e-6:
            raise ValueError(
                f"`facing` {f.tolist()} and `lateral` {lat.tolist()} must be perpendicular."
            )
        return _clean(f), _clean(lat)
    if facing is not None:
        f = np.array(parse_direction(facing, "facing"))
        return _clean(f), _clean(_perpendicular(f, infer_facing(motion)[1], _vertical(motion)))
    if lateral is not None:
        lat = np.array(parse_direction(lateral, "lateral"))
        rest = motion.rest_positions()
        spine = _rest_spine(motion.joint_names, rest, _lr_pairs(motion.joint_names))
        vertical = _vertical(motion)
        f_or_none = _unit(np.cross(_rest_up(vertical, vertical if spine is None else spine), lat))
        if f_or_none is None:
            raise ValueError(
                f"`lateral` {lat.tolist()} is parallel to the rig's spine; pass `facing` too."
            )
        return _clean(f_or_none), _clean(lat)
    inf_f, inf_l = infer_facing(motion)
    if inf_f is None or inf_l is None:
        warnings.warn(
            f"{motion.source or motion.name}: cannot infer the facing direction from the "
            "rest pose (no left/right joint pairs or no spine by name); assuming facing "
            "+Z and lateral -X as in CMU rigs. Pass facing= and lateral= to the reader.",
            stacklevel=3,
        )
        return _CMU_AXES
    return inf_f, inf_l
