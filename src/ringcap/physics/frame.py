"""The floor frame: the physics simulates where the floor is the plane z = 0 (ringcap.ground's ``world_to_floor``),
and its results go back to the bout's world frame (that of the calibration) by the inverse rigid transform.

A rigid transform ``x' = R x + t`` (``world_to_floor`` (4, 4)) maps an SMPL sequence by turning the global
orientation (``R * global_orient``) and moving the posed root joint (``J0 + transl``, J0 the person's rest pelvis);
a simulation result by moving its points, turning its root quaternions and world-frame root velocities (the
angular velocity of MuJoCo's free joint is in the root's own frame: unchanged).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from ringcap.physics.reference import SmplSequence


def invert(transform: np.ndarray) -> np.ndarray:
    """Inverse of a (4, 4) rigid transform."""
    rot, t = transform[:3, :3], transform[:3, 3]
    out = np.eye(4)
    out[:3, :3] = rot.T
    out[:3, 3] = -rot.T @ t
    return out


def move_points(points: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """(..., 3) m points through a (4, 4) rigid transform."""
    return points @ transform[:3, :3].T + transform[:3, 3]


def sequence_in_frame(seq: SmplSequence, transform: np.ndarray, rest_pelvis: np.ndarray) -> SmplSequence:
    """The SMPL sequence (K persons) expressed in another frame: ``transform`` (4, 4) old -> new, ``rest_pelvis``
    (K, 3) m each person's rest root joint (``PersonBody.rest_joints[0]``)."""
    rot = Rotation.from_matrix(transform[:3, :3])
    K, T = seq.n_persons, seq.n_frames
    orient = (rot * Rotation.from_rotvec(seq.global_orient.reshape(-1, 3))).as_rotvec().reshape(K, T, 3)
    root = move_points(rest_pelvis[:, None] + seq.transl, transform)
    return replace(seq, global_orient=orient, transl=root - rest_pelvis[:, None])


def result_in_frame(result, transform: np.ndarray):  # PhysicsResult -> PhysicsResult (mpc imports this module)
    """A :class:`ringcap.physics.mpc.PhysicsResult` expressed in another frame (``transform`` (4, 4) old -> new):
    joints, capsules, root positions, root quaternions and root linear velocities move; the rest is unchanged."""
    rot = Rotation.from_matrix(transform[:3, :3])
    qpos = result.qpos.copy()
    qpos[..., :3] = move_points(result.qpos[..., :3], transform)
    quat = (rot * Rotation.from_quat(result.qpos[..., 3:7].reshape(-1, 4), scalar_first=True))
    qpos[..., 3:7] = quat.as_quat(scalar_first=True).reshape(result.qpos.shape[:-1] + (4,))
    # keep each quaternion's sign continuous with the input's hemisphere choice (w >= 0 is not guaranteed)
    qvel = result.qvel.copy()
    qvel[..., :3] = result.qvel[..., :3] @ transform[:3, :3].T
    reference = None if result.reference_joints is None else move_points(result.reference_joints, transform)
    return replace(result, qpos=qpos, qvel=qvel, joints=move_points(result.joints, transform),
                   capsules=move_points(result.capsules, transform), reference_joints=reference)
