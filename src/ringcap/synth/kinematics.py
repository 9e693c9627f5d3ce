"""Batched skeleton kinematics on the SMPL-24 tree: forward kinematics of joints and two-bone limb IK.

Conventions: the canonical body frame is SMPL's (Y up, facing +Z, the body's left on +X); the world is metres, Z up.
``rest`` is (24, 3) m rest joint positions in the canonical frame (from the body model and the person's betas).
Rotations are (..., 3, 3) matrices; SMPL's pose vector holds them as axis-angle (radians).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ringcap.joints import SMPL24, SMPL24_PARENTS

PARENTS = np.asarray(SMPL24_PARENTS)
J = {name: i for i, name in enumerate(SMPL24)}

# Canonical (Y up, facing +Z, left +X) -> world (Z up) for a body facing world +X (yaw 0):
# canonical +Z (forward) -> world +X, canonical +X (left) -> world +Y, canonical +Y (up) -> world +Z.
CANONICAL_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def rot_z(angle_rad: np.ndarray) -> np.ndarray:
    """(...,) rad -> (..., 3, 3) rotation about world Z."""
    a = np.asarray(angle_rad, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def axis_angle_matrix(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """(..., 3) unit axes and (...,) rad -> (..., 3, 3)."""
    vec = np.asarray(axis, dtype=np.float64) * np.asarray(angle_rad, dtype=np.float64)[..., None]
    return matrix_from_rotvec(vec)


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle rad -> (..., 3, 3)."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    flat = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix()
    return flat.reshape(rotvec.shape[:-1] + (3, 3))


def rotvec_from_matrix(mat: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) axis-angle rad."""
    mat = np.asarray(mat, dtype=np.float64)
    flat = Rotation.from_matrix(mat.reshape(-1, 3, 3)).as_rotvec()
    return flat.reshape(mat.shape[:-2] + (3,))


def fractional_rotation(mat: np.ndarray, fraction: float) -> np.ndarray:
    """(..., 3, 3) R -> R**fraction (same axis, angle scaled)."""
    return matrix_from_rotvec(rotvec_from_matrix(mat) * fraction)


def upright_orient(yaw_rad: np.ndarray) -> np.ndarray:
    """(...,) yaw rad -> (..., 3, 3) global orientation of an upright body whose forward is (cos yaw, sin yaw, 0)."""
    return rot_z(yaw_rad) @ CANONICAL_TO_WORLD


def _unit(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    out = v / np.maximum(n, 1e-12)
    if fallback is not None:
        out = np.where(n > 1e-9, out, fallback)
    return out


def _reject(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Component of v perpendicular to the unit ``axis``."""
    return v - np.sum(v * axis, axis=-1, keepdims=True) * axis


def frame_from(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """(..., 3) x2 -> (..., 3, 3) orthonormal frame with columns [primary, secondary⊥, primary × secondary⊥]."""
    a = _unit(primary)
    b = _unit(_reject(secondary, a))
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def global_to_local(global_rot: np.ndarray) -> np.ndarray:
    """(T, 24, 3, 3) global joint rotations -> (T, 24, 3, 3) local rotations (root keeps its global)."""
    local = global_rot.copy()
    parent = global_rot[:, PARENTS[1:]]
    local[:, 1:] = np.swapaxes(parent, -1, -2) @ global_rot[:, 1:]
    return local


def forward_kinematics(rest: np.ndarray, local_rot: np.ndarray, transl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rest joints (24, 3) m, local rotations (T, 24, 3, 3), transl (T, 3) m
    -> (joints (T, 24, 3) m, global rotations (T, 24, 3, 3)).

    SMPL's convention: the root rotates about its own rest position, then ``transl`` is added.
    """
    T = local_rot.shape[0]
    glob = np.empty_like(local_rot)
    pos = np.empty((T, 24, 3))
    glob[:, 0] = local_rot[:, 0]
    pos[:, 0] = rest[0] + transl
    for k in range(1, 24):
        p = PARENTS[k]
        glob[:, k] = glob[:, p] @ local_rot[:, k]
        pos[:, k] = pos[:, p] + glob[:, p] @ (rest[k] - rest[p])
    return pos, glob


def two_bone_ik(root: np.ndarray, target: np.ndarray, pole: np.ndarray, len_upper: float, len_lower: float,
                max_reach: float = 0.995) -> tuple[np.ndarray, np.ndarray]:
    """Place the middle joint of a two-bone chain. (T, 3) m root, target, pole direction -> (mid (T, 3), end (T, 3)).

    The end reaches ``target`` when it can (else it stops on the line to it at ``max_reach`` of full length); the
    middle joint bends toward ``pole``.
    """
    d = target - root
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    u = _unit(d, np.array([0.0, 0.0, -1.0]))
    dist = np.clip(dist, abs(len_upper - len_lower) + 1e-3, max_reach * (len_upper + len_lower))
    cos_a = (len_upper**2 + dist**2 - len_lower**2) / (2 * len_upper * dist)
    sin_a = np.sqrt(np.clip(1 - cos_a**2, 0.0, 1.0))
    side = _unit(_reject(pole, u), _unit(_reject(np.array([0.0, 0.0, -1.0]) + 0 * u, u)))
    mid = root + len_upper * (cos_a * u + sin_a * side)
    end = root + dist * u
    return mid, end


def limb_rotations(rest: np.ndarray, joints: tuple[int, int, int], mid: np.ndarray, end: np.ndarray,
                   root: np.ndarray, rest_bend: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (T, 3, 3) x2 of a limb's upper and lower bone that put its joints at root, mid, end.

    ``joints`` = (root, mid, end) SMPL indices, ``end`` being the point the lower bone aims at (it may be a
    descendant further down, e.g. the hand for the forearm). ``rest_bend`` (3,) is the canonical direction toward
    which the lower bone swings when the hinge flexes (forward for elbows, backward for knees); it fixes the twist
    of both bones so the hinge flexes anatomically.
    """
    ia, ib, ic = joints
    a_rest = rest[ib] - rest[ia]
    b_rest = rest[ic] - rest[ib]
    rest_upper = frame_from(a_rest, rest_bend)
    hinge_rest = rest_upper[:, 2]
    rest_lower = frame_from(b_rest, hinge_rest)
    a = mid - root
    b = end - mid
    bend = _reject(_unit(b), _unit(a))
    upper = frame_from(a, bend)
    hinge = upper[..., :, 2]
    lower = frame_from(b, hinge)
    return upper @ rest_upper.T, lower @ rest_lower.T
