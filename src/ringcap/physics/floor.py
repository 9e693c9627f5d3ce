"""Making the kinematic fit floor-consistent before it becomes the tracker's reference.

A fit from 2D keypoints sets like COCO-17 does not observe the toes or the foot's pitch, and its feet often point
into the floor (on a synthetic bout: toes 5-10 cm below it). A servo asked to follow such a pose pushes the foot
through the floor and tips the humanoid over. :func:`floor_consistent_qpos` therefore

0. low-passes the fit over time (:func:`smooth_qpos`, ``smoothing_frames``): a fit's frame-to-frame jitter asks
   the servos for accelerations no body makes, and chasing it makes the controls chatter;
1. zeroes the toe hinges (SMPL joints 10, 11), when ``flat_toes``;
2. levels each foot near the floor: the ankle's rotation is turned (by the smallest world rotation) so that the
   sole is horizontal, fully when the ankle is within ``LEVEL_FULL_M`` of its standing height, fading out by
   ``LEVEL_NONE_M`` (a swinging foot keeps the fit's pitch);
3. lifts each person by :func:`floor_lift` so that no geom is below the floor.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from ringcap.joints import SMPL24_PARENTS
from ringcap.physics.humanoid import EULER_ORDER, HumanoidModel
from ringcap.physics.reference import ROOT_Q, SmplSequence, person_qpos, quat_sign_continuous

ANKLES = (7, 8)
TOES = (10, 11)
LEVEL_FULL_M = 0.04  # ankle up to this far above its standing height: sole fully levelled
LEVEL_NONE_M = 0.10  # ... and from this far above it: the fit's foot pitch is kept
_HINGE_COLUMN = {j: ROOT_Q + 3 * i for i, j in enumerate(EULER_ORDER)}


def hinge_columns(joints: tuple[int, ...]) -> np.ndarray:
    """Columns of the (..., 70) person qpos holding the hinge triplets of SMPL ``joints``."""
    return np.asarray([_HINGE_COLUMN[j] + a for j in joints for a in range(3)], dtype=np.int64)


def lowest_point_z(m: mujoco.MjModel, d: mujoco.MjData, geoms: np.ndarray) -> float:
    """Lowest point (m, world z) of the capsule and box geoms ``geoms`` at the current kinematics of ``d``."""
    rows = d.geom_xmat[geoms].reshape(-1, 3, 3)[:, 2]  # z components of the geom axes
    size = m.geom_size[geoms]
    box = m.geom_type[geoms] == mujoco.mjtGeom.mjGEOM_BOX
    reach = np.where(box, np.sum(np.abs(rows) * size, axis=1), np.abs(rows[:, 2]) * size[:, 1] + size[:, 0])
    return float(np.min(d.geom_xpos[geoms, 2] - reach))


def floor_lift(lowest_z_m: np.ndarray, floor_z_m: float = 0.0, radius: int = 2) -> np.ndarray:
    """(T,) lowest geom point of a person per frame (m) -> (T,) m upward shift that puts it on or above the floor.

    The raw lift ``max(0, floor - lowest)`` is max-filtered over +-``radius`` frames, then box-averaged over
    ``2 radius + 1`` frames: smooth (no jerk where the contact changes) and never below the raw lift.
    """
    raw = np.maximum(0.0, floor_z_m - np.asarray(lowest_z_m, dtype=np.float64))
    t = raw.shape[0]
    padded = np.pad(raw, radius, mode="edge")
    peak = np.max(np.stack([padded[i: i + t] for i in range(2 * radius + 1)]), axis=0)
    padded = np.pad(peak, radius, mode="edge")
    return np.mean(np.stack([padded[i: i + t] for i in range(2 * radius + 1)]), axis=0)


def level_weight(ankle_height_m: float, standing_height_m: float) -> float:
    """How much of the levelling rotation to apply (0..1) at an ankle ``ankle_height_m`` above the floor."""
    above = ankle_height_m - standing_height_m
    return float(np.clip((LEVEL_NONE_M - above) / (LEVEL_NONE_M - LEVEL_FULL_M), 0.0, 1.0))


def _levelled_local(parent_world: np.ndarray, ankle_world: np.ndarray, weight: float, order: str) -> np.ndarray:
    """Euler angles (3,) of the ankle's local rotation after turning its world rotation by ``weight`` of the
    smallest rotation that takes its body Y axis (the sole's normal in SMPL's canonical frame) to world +Z."""
    up = ankle_world[:, 1]
    axis = np.cross(up, (0.0, 0.0, 1.0))
    s = np.linalg.norm(axis)
    angle = float(np.arctan2(s, up[2]))
    turn = Rotation.from_rotvec(weight * angle * axis / s) if s > 1e-9 else Rotation.identity()
    local = parent_world.T @ (turn.as_matrix() @ ankle_world)
    return Rotation.from_matrix(local).as_euler(order)


def smooth_qpos(qpos: np.ndarray, sigma_frames: float) -> np.ndarray:
    """(T, 70) person qpos low-passed over time: root position and hinge angles Gaussian-filtered (sigma
    ``sigma_frames`` frames), the root quaternion filtered component-wise (sign-continuous) and renormalised."""
    if sigma_frames <= 0 or len(qpos) < 3:
        return qpos.copy()
    out = gaussian_filter1d(qpos, sigma_frames, axis=0, mode="nearest")
    quat = gaussian_filter1d(quat_sign_continuous(qpos[:, 3:7]), sigma_frames, axis=0, mode="nearest")
    out[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return out


def floor_consistent_qpos(model: HumanoidModel, seq: SmplSequence, floor_z_m: float = 0.0,
                          flat_toes: bool = True, level_feet: bool = True, smoothing_frames: float = 0.0
                          ) -> list[np.ndarray]:
    """Per person the (T, 70) humanoid qpos of the fit, low-passed by :func:`smooth_qpos` (``smoothing_frames``)
    and made floor-consistent (see the module docstring)."""
    m = model.model
    d = mujoco.MjData(m)
    out = []
    for k, (body, ix) in enumerate(zip(model.persons, model.index)):
        q = smooth_qpos(person_qpos(seq, k, body), smoothing_frames)
        if flat_toes:
            q[:, hinge_columns(TOES)] = 0.0
        # standing ankle height: the rest ankle above the lowest of its foot's two boxes (canonical Y is up)
        standing = {j: float(body.rest_joints[j, 1] - min(body.rest_joints[j, 1] + body.capsules[j, 0, 1],
                                                          body.rest_joints[t, 1] + body.capsules[t, 0, 1]))
                    for j, t in zip(ANKLES, TOES)}
        low = np.zeros(len(q))
        for t in range(len(q)):
            d.qpos[ix.qpos] = q[t]
            mujoco.mj_kinematics(m, d)
            if level_feet:
                changed = False
                for j in ANKLES:
                    w = level_weight(float(d.xpos[ix.body[j], 2]) - floor_z_m, standing[j])
                    if w > 0.0:
                        cols = hinge_columns((j,))
                        q[t, cols] = _levelled_local(d.xmat[ix.body[SMPL24_PARENTS[j]]].reshape(3, 3),
                                                     d.xmat[ix.body[j]].reshape(3, 3), w, EULER_ORDER[j])
                        changed = True
                if changed:
                    d.qpos[ix.qpos] = q[t]
                    mujoco.mj_kinematics(m, d)
            low[t] = lowest_point_z(m, d, ix.geom)
        if level_feet:
            cols = hinge_columns(ANKLES)
            q[:, cols] = np.unwrap(q[:, cols], axis=0)
        q[:, 2] += floor_lift(low, floor_z_m)
        out.append(q)
    return out
