"""Forward kinematics of the generated humanoids: qpos over time -> SMPL-24 joints, body frames and capsule ends.

One loop serves the tracker's reference (joints, root rotations, body poses at every simulation step) and the
segment join (joints and capsules of the blended motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ringcap.physics.humanoid import HumanoidModel


@dataclass(frozen=True)
class BodyPoses:
    """Poses of K persons over T samples, in the frame of the qpos they came from.

    Attributes: joints (K, T, 24, 3) m SMPL-24 joint sites; root_mat (K, T, 3, 3) root body rotation (body -> world);
    body_pos (K, T, 24, 3) m and body_quat (K, T, 24, 4) (w, x, y, z) of the 24 bodies; capsules (K, T, 24, 2, 3) m
    capsule end points (:meth:`PersonBody.segments`), or None when not asked for.
    """

    joints: np.ndarray
    root_mat: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    capsules: np.ndarray | None


def body_segments(d: mujoco.MjData, bodies: np.ndarray, ends_local: np.ndarray) -> np.ndarray:
    """(24, 2, 3) m segment ends in the body frames (``PersonBody.segments``) -> (24, 2, 3) m world."""
    rot = d.xmat[bodies].reshape(-1, 3, 3)
    return d.xpos[bodies][:, None] + np.einsum("bij,bej->bei", rot, ends_local)


def forward_poses(model: HumanoidModel, qpos: np.ndarray, capsules: bool = True) -> BodyPoses:
    """(K, T, 70) person qpos (canonical order) -> :class:`BodyPoses` by MuJoCo's ``mj_kinematics``, all persons
    posed together at each sample (with ``capsules`` the capsule ends too)."""
    m, d = model.model, mujoco.MjData(model.model)
    K, T = qpos.shape[:2]
    joints, root_mat = np.zeros((K, T, 24, 3)), np.zeros((K, T, 3, 3))
    body_pos, body_quat = np.zeros((K, T, 24, 3)), np.zeros((K, T, 24, 4))
    ends = [p.segments()[0] for p in model.persons] if capsules else None
    caps = np.zeros((K, T, 24, 2, 3)) if capsules else None
    for t in range(T):
        for k, ix in enumerate(model.index):
            d.qpos[ix.qpos] = qpos[k, t]
        mujoco.mj_kinematics(m, d)
        for k, ix in enumerate(model.index):
            joints[k, t] = d.site_xpos[ix.site]
            root_mat[k, t] = d.xmat[ix.body[0]].reshape(3, 3)
            body_pos[k, t] = d.xpos[ix.body]
            body_quat[k, t] = d.xquat[ix.body]
            if caps is not None and ends is not None:
                caps[k, t] = body_segments(d, ix.body, ends[k])
    return BodyPoses(joints, root_mat, body_pos, body_quat, caps)


def forward_bodies(model: HumanoidModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, T, 70) qpos -> SMPL-24 joints (K, T, 24, 3) m and capsule ends (K, T, 24, 2, 3) m (:func:`forward_poses`)."""
    poses = forward_poses(model, qpos, capsules=True)
    assert poses.capsules is not None
    return poses.joints, poses.capsules
