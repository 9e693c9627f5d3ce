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
3. raises each foot still below the floor, when ``bend_legs``: the whole body is lifted only by what *both* feet
   need (a body that is too low), and the rest of a foot's depth is taken out by bending its leg
   (:func:`bend_leg`: hip fixed, the knee in its plane, the foot's world orientation kept). On the demo's video fits
   the body's height is right on average (pelvis 3 mm high) and one foot at a time dips in; lifting the whole body
   for it raised every joint by 10 mm on average;
4. lifts each person by :func:`floor_lift` so that no geom is below the floor.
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
LEGS = ((1, 4, 7, 10), (2, 5, 8, 11))  # (hip, knee, ankle, toe) SMPL joints of the left and right leg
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
    return upper_envelope(np.maximum(0.0, floor_z_m - np.asarray(lowest_z_m, dtype=np.float64)), radius)


def upper_envelope(raw: np.ndarray, radius: int = 2) -> np.ndarray:
    """(T,) -> (T,) smooth curve never below ``raw``: max filter over +-``radius`` frames, then a box average."""
    raw = np.asarray(raw, dtype=np.float64)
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
    turn = Rotation.from_rotvec(weight * smallest_rotvec(ankle_world[:, 1], np.array([0.0, 0.0, 1.0])))
    local = parent_world.T @ (turn.as_matrix() @ ankle_world)
    return Rotation.from_matrix(local).as_euler(order)


def bend_leg(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, lift_m: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Two-bone IK that raises the ankle by ``lift_m`` (world +Z) with the hip fixed.

    hip, knee, ankle (3,) m world -> (R_knee, R_hip), (3, 3) world rotations: the shank (and foot) turns by R_knee
    about the knee, in the plane of the leg, so that the hip-ankle distance becomes the raised one; then the whole
    leg turns by R_hip about the hip, the smallest rotation onto the raised ankle. New world orientations: thigh
    ``R_hip @ R_thigh``, shank ``R_hip @ R_knee @ R_shank``. A target the bone lengths cannot reach is clamped.
    """
    thigh, shank = knee - hip, ankle - knee
    l1, l2 = float(np.linalg.norm(thigh)), float(np.linalg.norm(shank))
    target = ankle + np.array([0.0, 0.0, lift_m])
    reach = float(np.clip(np.linalg.norm(target - hip), abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6))
    normal = np.cross(-thigh, shank)  # u x w at the knee (u: knee -> hip, w: knee -> ankle)
    r_knee = np.eye(3)
    if np.linalg.norm(normal) > 1e-9:
        inner = lambda d: np.arccos(np.clip((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1.0, 1.0))  # noqa: E731
        turn = inner(reach) - inner(float(np.linalg.norm(ankle - hip)))  # < 0: bend
        r_knee = Rotation.from_rotvec(turn * normal / np.linalg.norm(normal)).as_matrix()
    bent = thigh + r_knee @ shank  # hip -> ankle after the bend
    r_hip = Rotation.from_rotvec(smallest_rotvec(bent, target - hip)).as_matrix()
    return r_knee, r_hip


def smallest_rotvec(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3,) rotation vector (rad) of the smallest rotation turning the direction of ``a`` (3,) onto that of ``b``
    (zero when they are parallel)."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s = float(np.linalg.norm(axis))
    return np.zeros(3) if s < 1e-9 else np.arctan2(s, float(a @ b)) * axis / s


def _bent_leg_angles(d: mujoco.MjData, bodies: np.ndarray, leg: tuple[int, ...], lift_m: float
                     ) -> dict[int, np.ndarray]:
    """Hip, knee and ankle Euler angles {SMPL joint: (3,)} of the leg raised by ``lift_m`` (:func:`bend_leg`), the
    foot keeping its world orientation, from the kinematics in ``d`` (``bodies``: the person's (24,) body ids)."""
    hip, knee, ankle = leg[:3]
    pos = lambda j: d.xpos[bodies[j]].copy()  # noqa: E731
    rot = lambda j: d.xmat[bodies[j]].reshape(3, 3).copy()  # noqa: E731
    r_knee, r_hip = bend_leg(pos(hip), pos(knee), pos(ankle), lift_m)
    thigh = r_hip @ rot(hip)
    shank = r_hip @ r_knee @ rot(knee)
    world = {hip: thigh, knee: shank, ankle: rot(ankle)}
    parent = {hip: rot(SMPL24_PARENTS[hip]), knee: thigh, ankle: shank}
    return {j: Rotation.from_matrix(parent[j].T @ world[j]).as_euler(EULER_ORDER[j]) for j in (hip, knee, ankle)}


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
                          flat_toes: bool = True, level_feet: bool = True, smoothing_frames: float = 0.0,
                          bend_legs: bool = True) -> list[np.ndarray]:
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
        feet = [ix.geom[[ankle, toe]] for _, _, ankle, toe in LEGS]
        foot_depth = np.zeros((len(q), len(LEGS)))  # m below the floor of each foot's lowest point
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
            foot_depth[t] = [floor_z_m - lowest_point_z(m, d, g) for g in feet]
        body_lift = np.zeros(len(q))
        if bend_legs:
            body_lift = upper_envelope(np.maximum(0.0, foot_depth.min(axis=1)))
            leg_lift = np.stack([upper_envelope(np.maximum(0.0, foot_depth[:, i] - body_lift))
                                 for i in range(len(LEGS))], axis=1)
            for t in np.flatnonzero(leg_lift.max(axis=1) > 0.0).tolist():
                d.qpos[ix.qpos] = q[t]
                mujoco.mj_kinematics(m, d)
                for leg, lift in zip(LEGS, leg_lift[t]):
                    if lift > 0.0:
                        for j, angles in _bent_leg_angles(d, ix.body, leg, float(lift)).items():
                            q[t, hinge_columns((j,))] = angles
        low = np.zeros(len(q))
        for t in range(len(q)):
            d.qpos[ix.qpos] = q[t]
            mujoco.mj_kinematics(m, d)
            low[t] = lowest_point_z(m, d, ix.geom) + body_lift[t]
        if level_feet or bend_legs:
            cols = hinge_columns(tuple(j for leg in LEGS for j in leg[:3]))
            q[:, cols] = np.unwrap(q[:, cols], axis=0)
        q[:, 2] += body_lift + floor_lift(low, floor_z_m)
        out.append(q)
    return out
