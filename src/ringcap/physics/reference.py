"""SMPL parameters (the kinematic fit) -> the humanoids' reference qpos / qvel / controls at simulation steps.

``SmplSequence`` holds K persons over T mocap frames. ``person_qpos`` maps one person's SMPL pose onto the humanoid's
coordinates (free root + hinge triplets, see :mod:`ringcap.physics.humanoid`): the root position is the posed pelvis
``rest_joints[0] + transl``, the root quaternion is ``global_orient``, each joint's hinge angles are the intrinsic
Euler angles of its SMPL local rotation (unwrapped over time); ``smpl_from_qpos`` is the inverse. ``perturb`` makes
a development "kinematic fit" out of ground truth: jitter plus an interpenetration and a floor sink, so the tracker
has something to fix.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pyarrow as pa
from scipy.spatial.transform import Rotation, Slerp

from ringcap.errors import StageError
from ringcap.physics.humanoid import EULER_ORDER, PersonBody

ROOT_Q, ROOT_V = 7, 6
N_HINGES = 3 * len(EULER_ORDER)


@dataclass(frozen=True)
class SmplSequence:
    """K persons over T frames (the kinematic fit), canonical body -> Z-up world, metres and radians.

    Attributes:
        frames: (T,) int bout frames.
        person_ids: (K,) int.
        betas: (K, S).
        global_orient: (K, T, 3) axis-angle rad.
        body_pose: (K, T, 23, 3) axis-angle rad.
        transl: (K, T, 3) m.
        present_mask: (K, T) bool, the person exists in that frame (None: everyone everywhere); where absent the
            parameters hold the person's nearest present frame.
    """

    frames: np.ndarray
    person_ids: np.ndarray
    betas: np.ndarray
    global_orient: np.ndarray
    body_pose: np.ndarray
    transl: np.ndarray
    present_mask: np.ndarray | None = None

    @property
    def present(self) -> np.ndarray:
        """(K, T) bool: the person exists in that frame."""
        if self.present_mask is None:
            return np.ones((self.n_persons, self.n_frames), dtype=bool)
        return self.present_mask

    @property
    def n_persons(self) -> int:
        return int(self.person_ids.shape[0])

    @property
    def n_frames(self) -> int:
        return int(self.frames.shape[0])

    @classmethod
    def from_table(cls, table: pa.Table, where: str = "SMPL table") -> "SmplSequence":
        """A table with columns frame, person_id (or person), betas, global_orient, body_pose (69), transl, one row
        per frame a person exists in -> the sequence over every frame from the first to the last, ``present_mask``
        False (and the nearest present frame's parameters held) where a person has no row. Betas are taken from
        each person's first row."""
        person_col = "person_id" if "person_id" in table.column_names else "person"
        need = {"frame", person_col, "betas", "global_orient", "body_pose", "transl"}
        missing = need - set(table.column_names)
        if missing:
            raise StageError(f"{where}: missing column(s) {', '.join(sorted(missing))}")
        if len(table) == 0:
            raise StageError(f"{where}: no rows")
        frame = table["frame"].to_numpy().astype(np.int64)
        person = table[person_col].to_numpy().astype(np.int64)
        col = lambda name: np.asarray(table[name].combine_chunks().flatten().to_numpy(zero_copy_only=False),  # noqa
                                      dtype=np.float64).reshape(len(table), -1)
        betas, go, bp, tr = col("betas"), col("global_orient"), col("body_pose"), col("transl")
        frames, persons = np.arange(frame.min(), frame.max() + 1), np.unique(person)
        ti, pi = frame - frames[0], np.searchsorted(persons, person)
        k, t = len(persons), len(frames)
        present = np.zeros((k, t), dtype=bool)
        present[pi, ti] = True
        if present.sum() != len(table):
            raise StageError(f"{where}: a (frame, person) appears twice")
        row = np.full((k, t), -1)
        row[pi, ti] = np.arange(len(table))
        for p in range(k):  # absent frames hold the nearest present frame
            have = np.flatnonzero(present[p])
            nearest = have[np.clip(np.searchsorted(have, np.arange(t)), 0, len(have) - 1)]
            before = have[np.clip(np.searchsorted(have, np.arange(t)) - 1, 0, len(have) - 1)]
            pick = np.where(np.abs(before - np.arange(t)) <= np.abs(nearest - np.arange(t)), before, nearest)
            row[p] = row[p, pick]
        first = np.array([row[p, np.flatnonzero(present[p])[0]] for p in range(k)])
        return cls(frames, persons, betas[first], go[row].reshape(k, t, 3), bp[row].reshape(k, t, 23, 3),
                   tr[row].reshape(k, t, 3), None if present.all() else present)


def person_qpos(seq: SmplSequence, k: int, body: PersonBody) -> np.ndarray:
    """Person k's SMPL pose -> (T, 70) humanoid qpos: root position (m), root quaternion (w, x, y, z), 63 hinge
    angles (rad) by SMPL joint 1..21 in :data:`EULER_ORDER`, unwrapped over time."""
    t = seq.n_frames
    q = np.zeros((t, ROOT_Q + N_HINGES))
    q[:, :3] = body.rest_joints[0] + seq.transl[k]
    q[:, 3:7] = Rotation.from_rotvec(seq.global_orient[k]).as_quat(scalar_first=True)
    for i, (j, order) in enumerate(EULER_ORDER.items()):
        angles = Rotation.from_rotvec(seq.body_pose[k, :, j - 1]).as_euler(order)
        q[:, ROOT_Q + 3 * i: ROOT_Q + 3 * i + 3] = np.unwrap(angles, axis=0)
    return q


def smpl_from_qpos(qpos: np.ndarray, rest_pelvis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`person_qpos`: (T, 70) humanoid qpos and the (3,) m rest pelvis of that shape ->
    global_orient (T, 3) rad, body_pose (T, 23, 3) rad (the hands, welded to the wrists, at zero), transl (T, 3) m."""
    qpos = np.asarray(qpos, np.float64).reshape(-1, ROOT_Q + N_HINGES)
    body_pose = np.zeros((len(qpos), 23, 3))
    if len(qpos) == 0:
        return np.zeros((0, 3)), body_pose, np.zeros((0, 3))
    for i, (j, order) in enumerate(EULER_ORDER.items()):
        body_pose[:, j - 1] = Rotation.from_euler(order, qpos[:, ROOT_Q + 3 * i: ROOT_Q + 3 * i + 3]).as_rotvec()
    global_orient = Rotation.from_quat(qpos[:, 3:ROOT_Q], scalar_first=True).as_rotvec()
    return global_orient, body_pose, qpos[:, :3] - rest_pelvis


def quat_sign_continuous(quat: np.ndarray) -> np.ndarray:
    """(T, 4) quaternions -> the same rotations with signs chosen so consecutive ones lie in one hemisphere."""
    out = quat.copy()
    for i in range(1, len(out)):
        if out[i] @ out[i - 1] < 0:
            out[i] = -out[i]
    return out


def resample_qpos(qpos: np.ndarray, substeps: int) -> np.ndarray:
    """(T, 70) qpos at mocap frames -> ((T-1) * substeps + 1, 70) at simulation steps (linear, slerp for the root)."""
    t = qpos.shape[0]
    fine = np.arange((t - 1) * substeps + 1) / substeps
    out = np.empty((len(fine), qpos.shape[1]))
    for c in [*range(3), *range(ROOT_Q, qpos.shape[1])]:
        out[:, c] = np.interp(fine, np.arange(t), qpos[:, c])
    rot = Rotation.from_quat(qpos[:, 3:7], scalar_first=True)
    out[:, 3:7] = quat_sign_continuous(Slerp(np.arange(t), rot)(fine).as_quat(scalar_first=True))
    return out


def qvel_from_qpos(qpos: np.ndarray, dt_s: float) -> np.ndarray:
    """(N, 70) qpos -> (N, 69) qvel by central differences (one-sided at the ends): root linear velocity in the
    world (m/s), root angular velocity in the root frame (rad/s, MuJoCo's free-joint convention), hinge rates."""
    n = qpos.shape[0]
    if n < 2:
        return np.zeros((n, ROOT_V + N_HINGES))
    lo = np.clip(np.arange(n) - 1, 0, n - 1)
    hi = np.clip(np.arange(n) + 1, 0, n - 1)
    span = (hi - lo)[:, None] * dt_s
    v = np.empty((n, ROOT_V + N_HINGES))
    v[:, :3] = (qpos[hi, :3] - qpos[lo, :3]) / span
    rot = Rotation.from_quat(qpos[:, 3:7], scalar_first=True)
    v[:, 3:6] = (rot[lo].inv() * rot[hi]).as_rotvec() / span
    v[:, ROOT_V:] = (qpos[hi, ROOT_Q:] - qpos[lo, ROOT_Q:]) / span
    return v


def perturb(seq: SmplSequence, rng: np.random.Generator, pose_jitter_rad: float = 0.01,
            transl_jitter_m: float = 0.005, push_m: float = 0.08, sink_m: float = 0.02) -> SmplSequence:
    """A development 'kinematic fit' from ground truth: Gaussian jitter on every joint angle and translation,
    person 1 pushed ``push_m`` towards person 0 over the middle half of the sequence (a smooth bump), and everyone
    sunk ``sink_m`` into the floor."""
    k, t = seq.n_persons, seq.n_frames
    go = (Rotation.from_rotvec(rng.normal(0.0, pose_jitter_rad, (k * t, 3)))
          * Rotation.from_rotvec(seq.global_orient.reshape(-1, 3))).as_rotvec().reshape(k, t, 3)
    bp = seq.body_pose + rng.normal(0.0, pose_jitter_rad, seq.body_pose.shape)
    tr = seq.transl + rng.normal(0.0, transl_jitter_m, seq.transl.shape)
    tr[..., 2] -= sink_m
    if k >= 2 and push_m > 0:
        towards = seq.transl[0, :, :2] - seq.transl[1, :, :2]
        towards /= np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-9)
        bump = np.sin(np.clip((np.arange(t) / max(t - 1, 1) - 0.25) * 2.0, 0.0, 1.0) * np.pi) ** 2
        tr[1, :, :2] += push_m * bump[:, None] * towards
    return replace(seq, global_orient=go, body_pose=bp, transl=tr)
