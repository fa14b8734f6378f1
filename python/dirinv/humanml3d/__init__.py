"""HumanML3D's 263-dimensional motion features, exactly (``mode="legacy"``) or about a motion
direction (``mode="dim"``), their inverse and their normalisation.

Input: joint positions (T, 22, 3) in SMPL joint order (:data:`JOINT_NAMES`), metres, Y-up, as
HumanML3D's ``joints/*.npy`` (an AMASS clip turned into HumanML3D's 22 joints, its axis swap
included). Output, per frame pair, the layout of :data:`LAYOUT` (HumanML3D's
``new_joint_vecs``):

=====================  =======  ==============================================================
root_yaw_rate          0        half the yaw change of the root to the next frame, radians
root_xz_velocity       1:3      root displacement to the next frame, in the next frame's root
                                yaw frame (x, z)
root_height            3        root y
ric                    4:67     joints 1..21 minus the root's XZ, in the root yaw frame
rotations              67:193   6D (first two matrix columns) of joints 1..21's local rotations
local_velocity         193:259  displacement of all 22 joints to the next frame, root yaw frame
foot_contacts          259:263  left ankle, left foot, right ankle, right foot: 1 if the squared
                                displacement is below ``feet_threshold``
=====================  =======  ==============================================================

Where ``mode="legacy"`` and ``mode="dim"`` differ (everything else is the same code):

* **root yaw.** legacy: HumanML3D's forward direction ``cross(+Y, a)``, with
  ``a = unit((l_hip - r_hip) + (r_shoulder - l_shoulder))`` (its hip/shoulder ordering quirk),
  smoothed as a vector (Gaussian, sigma 20 frames, edges repeated): undefined, and jumping,
  when ``a`` turns vertical (cartwheels, lying on a side), and weighted towards 0 when it is
  nearly vertical. dim: a full root frame per frame (left = r_hip -> l_hip, up = pelvis ->
  spine1 made normal to it, forward = left x up), the clip's motion direction r from
  ``dirinv.motion_direction(method="auto")`` (forward if its clearance stays >= 30 degrees,
  else left, else the exact optimum), the yaw of r (``dirinv.yaw_angle``), unwrapped over time
  and then smoothed as an angle (same Gaussian): defined and continuous on every frame.
* **initial facing.** legacy: turned to +Z by the unsmoothed across vector of frame 0 (hips
  and shoulders in the right order), then frame 0's root rotation is set to the identity
  whatever its smoothed yaw is (HumanML3D's quirk). dim: turned by frame 0's smoothed yaw, so
  the root yaw of frame 0 is 0 by construction.
* **yaw rate.** legacy: ``arcsin(sin(dphi / 2))`` (HumanML3D reads the quaternion's y).
  dim: ``dphi / 2`` of the unwrapped yaw, never folded.

For upright locomotion the two yaws differ by the twist between the pelvis and the shoulders
only. Both never return NaN for finite input: where HumanML3D divides 0 by 0 (a vertical
across vector, an exactly reversed bone) legacy uses yaw 0 and a half turn.

Frame counts: T joint frames give T - 1 vectors (the last frame only enters through the
velocities); :func:`recover_joints` of T' vectors gives T' frames of joints, as HumanML3D's
``recover_from_ric`` (its published ``new_joints`` are that, not its input).

HumanML3D-272, MotionStreamer's 272-dimensional successor (root XZ velocity, heading velocity,
local positions, velocities and SMPL rotations as 6D rows; one vector per frame), is
:func:`features272` (joints and SMPL rotations in, ``mode="legacy"`` or ``"dim"``),
:func:`recover272` (joints) and :func:`recover272_smpl` (SMPL rotations); its layout and
conventions are in :mod:`dirinv.humanml3d._rep272`.

The whole dataset, AMASS and ``index.csv`` to the folder loaders read (crops, trims, mirrors,
Mean/Std), is :func:`build` (``dirinv humanml3d build``; its rules: ``humanml3d._build``).

Examples
--------
>>> from dirinv import humanml3d
>>> humanml3d.WIDTH, humanml3d.LAYOUT["ric"], humanml3d.MODES
(263, slice(4, 67, None), ('legacy', 'dim'))
"""

from __future__ import annotations

from ._api import MODES, features, recover_joints
from ._build import read_index, swap_left_right, target_lengths_of
from ._corpus import BuildResult, build
from ._layout import LAYOUT, WIDTH
from ._rep272 import LAYOUT272, WIDTH272, Smpl272, features272, recover272, recover272_smpl
from ._skeleton import JOINT_NAMES, PARENTS, TARGET_LENGTHS
from ._stats import denormalize, normalize

__all__ = [
    "BuildResult",
    "JOINT_NAMES",
    "LAYOUT",
    "LAYOUT272",
    "MODES",
    "PARENTS",
    "Smpl272",
    "TARGET_LENGTHS",
    "WIDTH",
    "WIDTH272",
    "build",
    "denormalize",
    "features",
    "features272",
    "normalize",
    "read_index",
    "recover272",
    "recover272_smpl",
    "recover_joints",
    "swap_left_right",
    "target_lengths_of",
]
