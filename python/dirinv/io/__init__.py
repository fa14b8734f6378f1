"""Readers: motion files into a :class:`dirinv.Motion`.

- :func:`read_bvh` (:mod:`dirinv.io.bvh`): BVH, parsed in Rust; the rig's ``facing`` and
  ``lateral`` axes inferred from the rest pose (:mod:`dirinv.io.rig`, :func:`infer_facing`)
  unless given.
- :func:`read_deepmimic` (:mod:`dirinv.io.deepmimic`): DeepMimic's JSON motion format with
  forward kinematics through a character file (``humanoid3d_character.txt`` by default).
- :func:`read_amass` (:mod:`dirinv.io.amass`): AMASS ``.npz`` (SMPL-H or SMPL-X poses),
  root-only, or the whole skeleton through a body-model file (:mod:`dirinv.io.body_model`).
- :func:`read_motion`: any of them (AMASS root-only, and ``.npz`` files written by
  :meth:`dirinv.Motion.save`), the format picked from the file's extension or content.

Every problem with a file's content raises :class:`MotionFileError` (a ``ValueError``) whose
message starts with the file and the line: ``"walk.bvh:123: expected 69 numbers, got 68"``.

Examples
--------
>>> import dirinv.io
>>> m = dirinv.io.read_motion(dirinv.sample_path("walk"))
>>> m.up, m.facing, m.lateral
('y', (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
"""

from ._dispatch import read_motion
from .amass import read_amass
from .bvh import read_bvh
from .deepmimic import read_deepmimic
from .errors import MotionFileError
from .rig import infer_facing

__all__ = [
    "MotionFileError",
    "infer_facing",
    "read_amass",
    "read_bvh",
    "read_deepmimic",
    "read_motion",
]
