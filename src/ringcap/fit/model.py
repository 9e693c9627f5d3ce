"""The body model as the fit evaluates it, and the initial pose from triangulated joints.

The fit needs the COCO17 keypoints, the 24 joints and a few hundred vertices for L_smooth, never the whole mesh.
:func:`reduced_body` builds an exact sub-model (a :class:`~ringcap.body.BodyModel` over a few hundred
"vertices"): an evenly spaced vertex subset for L_smooth; one pseudo-vertex per (keypoint, joint) pair that
carries the keypoint's regressor mass skinned to that joint (linear blend skinning, the shape and pose blends and
the regressor are all linear in the rest vertices, so the keypoint is exactly the sum of its pairs); and 24
pseudo-vertices at the rest joints (``J_regressor @ (v_template + shapedirs beta)`` is linear in beta). Kept
vertices, keypoints and joints equal the full model's to rounding (tested), at a small fraction of the cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from ringcap.body import BodyModel, BodyModelData, forward_numpy, make_body_model_data, rest_joints

# COCO17 indices of the torso keypoints that fix the root orientation.
L_SHOULDER, R_SHOULDER, L_HIP, R_HIP = 5, 6, 11, 12
TORSO = (L_SHOULDER, R_SHOULDER, L_HIP, R_HIP)
MIN_LEVER_M = 0.15  # a rotation whose keypoints lie nearer than this (a hand's length) is left unscaled, m


@dataclass(frozen=True, eq=False)
class FitBody:
    """The reduced body: ``model`` outputs vertices (B, n_smooth + n_other, 3) whose first ``n_smooth`` are the
    L_smooth subset (each standing for ``vertex_scale`` mesh vertices), joints (B, 24, 3), coco17 (B, 17, 3)."""

    data: BodyModelData
    model: BodyModel
    n_smooth: int
    vertex_scale: float
    scales: "ParameterScales | None" = None


@dataclass(frozen=True, eq=False)
class ParameterScales:
    """Units in which the optimiser sees each parameter: global_orient rad / ``orient``, body_pose (23,) rad /
    ``body_pose`` per joint, transl m / ``transl``, betas (S,) / ``betas`` (see :func:`parameter_scales`)."""

    orient: float
    body_pose: np.ndarray
    transl: float
    betas: np.ndarray


def parameter_scales(data: BodyModelData) -> ParameterScales:
    """Diagonal preconditioner of the fit: each parameter in units that move the keypoints about equally.

    A rotation of joint j by a small angle moves each keypoint k carried by j's subtree by about
    |x_k - x_j| per rad (2/3 of it on average over axes); a translation moves all 17 keypoints by 1 per m. The
    Gauss-Newton curvature of the 3D term is then sum_k |x_k - x_j|^2 * 2/3 for the rotation and 17 for the
    translation, and the parameter is scaled by curvature^(-1/2), so that LBFGS, whose first steps treat all
    variables alike, sees a well-conditioned problem (on the rest pose of the mean shape). Joints whose
    keypoints all lie nearer than ``MIN_LEVER_M`` (ankles, wrists, feet, hands: the keypoints barely see their
    rotation, the priors decide it) keep unit scale, so that they move no more freely than before and do not
    drift where nothing observes them. A shape coefficient is scaled likewise by how far it moves the
    keypoints, at most as much as the first (stature). Returns scales relative to the translation's (transl 1).
    """
    _, joints, coco = forward_numpy(data, np.zeros((1, 1)), np.zeros((1, 3)), np.zeros((1, 23, 3)), np.zeros((1, 3)))
    joints, coco = joints[0], coco[0]
    # The joint each keypoint rides on: the largest skinning mass of its regressor row.
    carrier = (data.coco_regressor @ data.weights).argmax(axis=1)  # (17,)
    parents = data.parents
    curvature = np.zeros(len(parents))
    for j in range(len(parents)):
        for k, c in enumerate(carrier):
            a = int(c)
            while a >= 0 and a != j:
                a = int(parents[a])
            if a == j:
                curvature[j] += (2.0 / 3.0) * float(np.sum((coco[k] - joints[j]) ** 2))
    observed = curvature >= (2.0 / 3.0) * MIN_LEVER_M ** 2
    transl_curvature = float(len(carrier))
    scale = np.where(observed, np.sqrt(transl_curvature / np.maximum(curvature, 1e-12)), 1.0)
    # A shape coefficient moves keypoint k by coco_regressor_k @ shapedirs[..., b] per unit.
    shape_motion = np.einsum("kv,vcs->kcs", data.coco_regressor, data.shapedirs)
    shape_scale = np.sqrt(transl_curvature / np.maximum((shape_motion ** 2).sum(axis=(0, 1)), 1e-12))
    # Components that barely move the keypoints are left to the shape prior: no larger unit than stature's.
    return ParameterScales(float(scale[0]), scale[1:], 1.0, np.minimum(shape_scale, shape_scale[0]))


def reduced_body(data: BodyModelData, smooth_vertices: int, dtype: torch.dtype = torch.float32) -> FitBody:
    """``data`` (V vertices) -> :class:`FitBody` keeping ``smooth_vertices`` evenly spaced vertices (0 = all)."""
    v = data.num_vertices
    n_smooth = v if smooth_vertices <= 0 or smooth_vertices >= v else smooth_vertices
    smooth_idx = np.unique(np.linspace(0, v - 1, n_smooth).round().astype(np.int64))
    n_j = data.J_regressor.shape[0]
    # Keypoint k = sum_v c_kv sum_j w_vj G_j [x_v; 1] = sum_j s_kj G_j [u_kj; 1] with s_kj = sum_v c_kv w_vj and
    # u_kj = sum_v c_kv w_vj x_v / s_kj, linear in beta and in the pose blend: one pseudo-vertex per (k, j) pair.
    cw = data.coco_regressor[:, :, None] * data.weights[None]  # (17, V, 24)
    s_kj = cw.sum(axis=1)
    pairs_k, pairs_j = np.nonzero(s_kj != 0)  # != 0, not > 0: a learned keypoint table may weigh a vertex negatively
    mix = cw[pairs_k, :, pairs_j] / s_kj[pairs_k, pairs_j][:, None]  # (n_pairs, V), rows sum to 1
    joint_template = data.J_regressor @ data.v_template
    n_s, n_pairs = len(smooth_idx), len(pairs_k)
    j_regressor = np.zeros((n_j, n_s + n_pairs + n_j))
    j_regressor[:, n_s + n_pairs:] = np.eye(n_j)
    coco = np.zeros((17, n_s + n_pairs + n_j))
    coco[pairs_k, n_s + np.arange(n_pairs)] = s_kj[pairs_k, pairs_j]
    one_hot = np.eye(n_j)
    reduced = make_body_model_data(
        v_template=np.concatenate([data.v_template[smooth_idx], mix @ data.v_template, joint_template]),
        shapedirs=np.concatenate([data.shapedirs[smooth_idx], np.einsum("pv,vcs->pcs", mix, data.shapedirs),
                                  np.einsum("jv,vcs->jcs", data.J_regressor, data.shapedirs)]),
        posedirs=np.concatenate([data.posedirs[smooth_idx], np.einsum("pv,vcs->pcs", mix, data.posedirs),
                                 np.zeros((n_j,) + data.posedirs.shape[1:])]),
        J_regressor=j_regressor,
        weights=np.concatenate([data.weights[smooth_idx], one_hot[pairs_j], one_hot]),  # joint rows: never read
        kintree_table=np.stack([data.parents, np.arange(n_j)]),
        faces=np.zeros((1, 3), dtype=np.int32),
        coco_regressor=coco,
        name=f"{data.name} (fit subset)",
        gender=data.gender,
    )
    return FitBody(data, BodyModel(reduced, dtype=dtype), n_s, v / n_s, parameter_scales(data))


def _torso_frame(coco17: np.ndarray) -> np.ndarray:
    """(..., 17, 3) -> (..., 3, 3) rotation whose columns are the torso's left, up and forward axes (NaN if the
    torso keypoints are missing). Left = +X, up = +Y, forward = +Z of the body's canonical frame."""
    left = (coco17[..., L_HIP, :] - coco17[..., R_HIP, :]) + (coco17[..., L_SHOULDER, :] - coco17[..., R_SHOULDER, :])
    up = 0.5 * (coco17[..., L_SHOULDER, :] + coco17[..., R_SHOULDER, :] - coco17[..., L_HIP, :] - coco17[..., R_HIP, :])
    with np.errstate(invalid="ignore", divide="ignore"):
        left = left / np.linalg.norm(left, axis=-1, keepdims=True)
        up = up - (up * left).sum(-1, keepdims=True) * left
        up = up / np.linalg.norm(up, axis=-1, keepdims=True)
    return np.stack([left, up, np.cross(left, up)], axis=-1)


def continuous_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """(T, 3) axis-angle -> the same rotations with each vector the representative (theta or theta - 2 pi about
    the same axis) nearest its predecessor, so frame-to-frame differences stay small across theta = pi."""
    out = np.array(rotvec, dtype=np.float64)
    for t in range(1, len(out)):
        theta = np.linalg.norm(out[t])
        if theta < 1e-9:
            continue
        alt = out[t] * (1.0 - 2.0 * np.pi / theta)
        if np.linalg.norm(alt - out[t - 1]) < np.linalg.norm(out[t] - out[t - 1]):
            out[t] = alt
    return out


def _fill_missing(values: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """(T, ...) with (T,) bool ``ok`` -> missing frames copied from the nearest ``ok`` frame (all NaN if none)."""
    if not ok.any():
        return np.full_like(values, np.nan)
    idx = np.flatnonzero(ok)
    t = np.arange(len(ok))
    pos = np.searchsorted(idx, t)
    after, before = idx[np.minimum(pos, len(idx) - 1)], idx[np.maximum(pos - 1, 0)]
    return values[np.where(np.abs(t - before) < np.abs(after - t), before, after)]


def initial_root(data: BodyModelData, betas: np.ndarray, coco17: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Root pose of the body with zero body pose that best matches the torso keypoints.

    betas (S,); coco17 (T, 17, 3) m triangulated (NaN allowed) -> global_orient (T, 3) rad (continuous over time),
    transl (T, 3) m. Orientation from hips and shoulders, translation putting the model's torso keypoints' mean on
    the observed one; frames without a torso take the nearest frame's values.
    """
    zero = np.zeros((1, 3))
    _, joints, rest_coco = forward_numpy(data, betas[None], zero, np.zeros((1, 23, 3)), zero)
    pelvis, rest_coco = joints[0, 0], rest_coco[0]
    rest_frame = _torso_frame(rest_coco)
    frame = _torso_frame(coco17)
    ok = np.isfinite(frame).all(axis=(-1, -2)) & np.isfinite(coco17[:, TORSO]).all(axis=(-1, -2))
    rot = np.where(ok[:, None, None], frame, np.eye(3)) @ rest_frame.T
    u, _, vt = np.linalg.svd(rot)
    rot = u @ vt  # nearest rotation (the torso frame is orthonormal up to rounding)
    global_orient = Rotation.from_matrix(rot).as_rotvec()
    torso_obs = np.nanmean(np.where(ok[:, None, None], coco17[:, TORSO], 0.0), axis=1)
    torso_rest = rest_coco[list(TORSO)].mean(axis=0) - pelvis
    transl = torso_obs - rot @ torso_rest - pelvis
    global_orient = continuous_rotvec(_fill_missing(global_orient, ok)) if ok.any() else np.zeros_like(global_orient)
    transl = _fill_missing(transl, ok) if ok.any() else np.zeros_like(transl)
    return global_orient, transl


# Limb chains for the initial pose: (SMPL joint, SMPL child joint, COCO17 keypoint at the joint, at the child).
LIMB_CHAINS: tuple[tuple[tuple[int, int, int, int], ...], ...] = (
    ((16, 18, 5, 7), (18, 20, 7, 9)),  # left shoulder -> elbow -> wrist
    ((17, 19, 6, 8), (19, 21, 8, 10)),  # right arm
    ((1, 4, 11, 13), (4, 7, 13, 15)),  # left hip -> knee -> ankle
    ((2, 5, 12, 14), (5, 8, 14, 16)),  # right leg
)


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3), (T, 3) directions -> (T, 3, 3) the smallest rotations taking a to b (identity where undefined)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        a = a / np.linalg.norm(a, axis=-1, keepdims=True)
        b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    axis = np.cross(a, b)
    sin, cos = np.linalg.norm(axis, axis=-1), (a * b).sum(-1)
    angle = np.arctan2(sin, cos)
    with np.errstate(invalid="ignore", divide="ignore"):
        rotvec = axis / sin[:, None] * angle[:, None]
    ok = np.isfinite(rotvec).all(-1) & (sin > 1e-6)
    return Rotation.from_rotvec(np.where(ok[:, None], rotvec, 0.0)).as_matrix()


def initial_body_pose(data: BodyModelData, betas: np.ndarray, coco17: np.ndarray, global_orient: np.ndarray
                      ) -> np.ndarray:
    """Swing-only limb pose pointing each upper/lower arm and leg along the observed keypoints.

    betas (S,); coco17 (T, 17, 3) m (NaN allowed: that limb stays straight); global_orient (T, 3) rad ->
    body_pose (T, 23, 3) rad. Spine and collars stay at rest; twists are left to the optimiser.
    """
    rest = rest_joints(data, betas)
    root = Rotation.from_rotvec(global_orient).as_matrix()
    pose = np.zeros((len(coco17), 24, 3, 3))
    pose[:] = np.eye(3)
    for chain in LIMB_CHAINS:
        parent_global = root
        for joint, child, k_joint, k_child in chain:
            bone = parent_global @ (rest[child] - rest[joint])  # the bone with this joint at rest, world
            observed = coco17[:, k_child] - coco17[:, k_joint]
            joint_global = _align(bone, observed) @ parent_global
            pose[:, joint] = np.swapaxes(parent_global, 1, 2) @ joint_global
            parent_global = joint_global
    return Rotation.from_matrix(pose[:, 1:].reshape(-1, 3, 3)).as_rotvec().reshape(len(coco17), 23, 3)
