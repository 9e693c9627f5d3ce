"""3D joint accuracy against ground truth: MPJPE (absolute, root-aligned, Procrustes), PCP and acceleration error.

Inputs are joint positions in metres, shape ``(..., J, 3)`` -- typically ``(T, J, 3)`` or ``(T, P, J, 3)`` -- with
``pred`` and ``gt`` in the same order. A joint whose prediction or ground truth holds a NaN is *excluded*, never
counted as zero error; ``return_coverage=True`` returns ``(value, coverage)`` where coverage is the fraction of the
evaluable ground-truth elements (finite in ``gt`` and selected by ``mask``) that entered the value. A value with
nothing to average is NaN.
"""

from __future__ import annotations

from typing import Literal, Sequence, overload

import numpy as np
from scipy.optimize import linear_sum_assignment

from ringcap.eval._reduce import all_finite, as_mask, check_same_shape, mean_and_coverage

M_TO_MM = 1000.0
MIN_PROCRUSTES_JOINTS = 3  # a similarity transform in 3D needs three points


def joint_errors_mm(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Euclidean error of every joint, ``(..., J, 3) m, (..., J, 3) m -> (..., J) mm``; NaN where either is missing."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    return np.linalg.norm(pred - gt, axis=-1) * M_TO_MM


def _mpjpe(errors_mm: np.ndarray, gt_ok: np.ndarray, mask: np.ndarray | None) -> tuple[float, float]:
    reference = gt_ok & as_mask(mask, gt_ok.shape)
    used = reference & np.isfinite(errors_mm)
    return mean_and_coverage(errors_mm, used, reference)


@overload
def mpjpe_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = ...,
             *, return_coverage: Literal[False] = ...) -> float: ...
@overload
def mpjpe_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = ...,
             *, return_coverage: Literal[True]) -> tuple[float, float]: ...
def mpjpe_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = None,
             *, return_coverage: bool = False) -> float | tuple[float, float]:
    """Mean per-joint position error, no alignment: ``(..., J, 3) m -> mm``.

    ``mask`` (broadcastable to ``(..., J)``, bool) selects the joints to evaluate, e.g. ground-truth visibility.
    """
    errors = joint_errors_mm(pred, gt)
    result = _mpjpe(errors, all_finite(np.asarray(gt, dtype=np.float64)), mask)
    return result if return_coverage else result[0]


def _root(x: np.ndarray, root_index: int | Sequence[int]) -> np.ndarray:
    """``(..., J, 3) -> (..., 1, 3)``: one joint, or the mean of several (NaN if any of them is missing)."""
    index = [root_index] if isinstance(root_index, (int, np.integer)) else list(root_index)
    if not index:
        raise ValueError("root_index names no joint")
    return x[..., index, :].mean(axis=-2, keepdims=True)


@overload
def mpjpe_root_aligned_mm(pred: np.ndarray, gt: np.ndarray, root_index: int | Sequence[int],
                          mask: np.ndarray | None = ..., *, return_coverage: Literal[False] = ...) -> float: ...
@overload
def mpjpe_root_aligned_mm(pred: np.ndarray, gt: np.ndarray, root_index: int | Sequence[int],
                          mask: np.ndarray | None = ..., *, return_coverage: Literal[True]) -> tuple[float, float]: ...
def mpjpe_root_aligned_mm(pred: np.ndarray, gt: np.ndarray, root_index: int | Sequence[int],
                          mask: np.ndarray | None = None,
                          *, return_coverage: bool = False) -> float | tuple[float, float]:
    """MPJPE after translating each pose so its root sits at the origin: ``(..., J, 3) m -> mm``.

    ``root_index`` is one joint (SMPL24 pelvis: 0) or several whose mean is the root (COCO17 pelvis: the hips,
    ``(11, 12)``). Each pose is centred on its own root (pred on pred's, gt on gt's). As in the Human3.6M
    protocol the root joint itself stays in the average (with zero error when it is a single joint). A pose whose
    root is missing in pred is excluded as a whole (counted against coverage); one missing in gt is not evaluable.
    """
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    gt_centred = gt - _root(gt, root_index)
    errors = joint_errors_mm(pred - _root(pred, root_index), gt_centred)
    result = _mpjpe(errors, all_finite(gt_centred), mask)
    return result if return_coverage else result[0]


def procrustes_align(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Per-pose similarity Procrustes (Umeyama): ``(N, J, 3), (N, J, 3) -> (N, J, 3)`` pred mapped onto gt.

    Finds scale s, rotation R (det +1, the reflection fix) and translation t minimising
    ``sum_j valid_j * ||s R pred_j + t - gt_j||^2`` over the joints finite in both (and in ``valid``, (N, J) bool).
    Poses with fewer than three such joints, or with all of them at one point, come back all NaN. Joints that were
    NaN in pred stay NaN.
    """
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    if pred.ndim != 3:
        raise ValueError(f"procrustes_align expects (N, J, 3) arrays, got {pred.shape}")
    w = all_finite(pred) & all_finite(gt) & as_mask(valid, pred.shape[:2], "valid")
    wf = w[..., None].astype(np.float64)
    x = np.where(wf > 0, pred, 0.0)
    y = np.where(wf > 0, gt, 0.0)
    n = np.maximum(w.sum(axis=1), 1)[:, None, None]
    mu_x = (x * wf).sum(axis=1, keepdims=True) / n
    mu_y = (y * wf).sum(axis=1, keepdims=True) / n
    x0 = (x - mu_x) * wf
    y0 = (y - mu_y) * wf
    var_x = np.einsum("nji,nji->n", x0, x0)
    # K = sum_j x0_j y0_j^T; with K = U S V^T the optimal rotation is V diag(1, 1, d) U^T, d = sign det(V U^T).
    u, s, vt = np.linalg.svd(np.einsum("nji,njk->nik", x0, y0))
    d = np.sign(np.linalg.det(np.matmul(vt.transpose(0, 2, 1), u.transpose(0, 2, 1))))
    d = np.where(d == 0, 1.0, d)
    z = np.ones_like(s)
    z[:, -1] = d
    rot = np.matmul(vt.transpose(0, 2, 1) * z[:, None, :], u.transpose(0, 2, 1))
    ok = (w.sum(axis=1) >= MIN_PROCRUSTES_JOINTS) & (var_x > 1e-12)
    scale = np.where(ok, (s * z).sum(axis=1) / np.where(ok, var_x, 1.0), np.nan)
    aligned = scale[:, None, None] * np.matmul(pred - mu_x, rot.transpose(0, 2, 1)) + mu_y
    aligned[~ok] = np.nan
    return aligned


@overload
def mpjpe_procrustes_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = ...,
                        *, return_coverage: Literal[False] = ...) -> float: ...
@overload
def mpjpe_procrustes_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = ...,
                        *, return_coverage: Literal[True]) -> tuple[float, float]: ...
def mpjpe_procrustes_mm(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray | None = None,
                        *, return_coverage: bool = False) -> float | tuple[float, float]:
    """PA-MPJPE: MPJPE after a per-pose similarity Procrustes fit of pred onto gt, ``(..., J, 3) m -> mm``.

    Every pose (each index of the leading axes) gets its own scale, rotation and translation, fitted on the joints
    evaluated (finite in both and selected by ``mask``). Poses with fewer than three such joints are excluded.
    """
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    j = pred.shape[-2]
    selected = as_mask(mask, pred.shape[:-1]).reshape(-1, j)
    aligned = procrustes_align(pred.reshape(-1, j, 3), gt.reshape(-1, j, 3), selected)
    errors = joint_errors_mm(aligned, gt.reshape(-1, j, 3))
    result = _mpjpe(errors, all_finite(gt.reshape(-1, j, 3)), selected)
    return result if return_coverage else result[0]


def limb_correct(pred: np.ndarray, gt: np.ndarray, bones: Sequence[tuple[int, int]],
                 alpha: float = 0.5) -> np.ndarray:
    """Per-limb PCP decision, ``(..., J, 3) m -> (..., B)``: 1.0 correct, 0.0 wrong, NaN missing.

    The Shelf/Campus definition (Belagiannis et al. 2014, as evaluated by mvpose and VoxelPose): limb (a, b) is
    correct when ``(||p_a - g_a|| + ||p_b - g_b||) / 2 <= alpha * ||g_a - g_b||``. NaN when an endpoint is missing in
    either pred or gt.
    """
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    a, b = np.asarray(bones, dtype=np.intp).reshape(-1, 2).T
    err = np.linalg.norm(pred - gt, axis=-1)
    mean_endpoint_error = (err[..., a] + err[..., b]) / 2.0
    length = np.linalg.norm(gt[..., a, :] - gt[..., b, :], axis=-1)
    correct = (mean_endpoint_error <= alpha * length).astype(np.float64)
    return np.where(np.isfinite(mean_endpoint_error) & np.isfinite(length), correct, np.nan)


@overload
def pcp(pred: np.ndarray, gt: np.ndarray, bones: Sequence[tuple[int, int]], alpha: float = ...,
        *, count_missing_as_incorrect: bool = ..., return_coverage: Literal[False] = ...) -> float: ...
@overload
def pcp(pred: np.ndarray, gt: np.ndarray, bones: Sequence[tuple[int, int]], alpha: float = ...,
        *, count_missing_as_incorrect: bool = ..., return_coverage: Literal[True]) -> tuple[float, float]: ...
def pcp(pred: np.ndarray, gt: np.ndarray, bones: Sequence[tuple[int, int]], alpha: float = 0.5,
        *, count_missing_as_incorrect: bool = False, return_coverage: bool = False) -> float | tuple[float, float]:
    """Percentage of correct parts as a fraction in [0, 1], over all limbs of all poses: ``(..., J, 3) m -> 1``.

    See :func:`limb_correct` for the per-limb test. Limbs whose gt endpoints are missing are not evaluable. A limb
    with a missing predicted endpoint is excluded by default; ``count_missing_as_incorrect=True`` counts it wrong,
    which is how the Shelf/Campus benchmarks score an undetected person. Coverage is predicted / evaluable limbs
    either way.
    """
    correct = limb_correct(pred, gt, bones, alpha)
    a, b = np.asarray(bones, dtype=np.intp).reshape(-1, 2).T
    gt_ok = all_finite(np.asarray(gt, dtype=np.float64))
    reference = gt_ok[..., a] & gt_ok[..., b]
    predicted = reference & np.isfinite(correct)
    if count_missing_as_incorrect:
        value = mean_and_coverage(np.where(predicted, correct, 0.0), reference, reference)[0]
    else:
        value = mean_and_coverage(correct, predicted, reference)[0]
    coverage = mean_and_coverage(correct, predicted, reference)[1]
    return (value, coverage) if return_coverage else value


def _second_difference(x: np.ndarray) -> np.ndarray:
    """``(T, ...) -> (T-2, ...)``: x[t+1] - 2 x[t] + x[t-1]."""
    return x[2:] - 2.0 * x[1:-1] + x[:-2]


@overload
def accel_error_mm_s2(pred: np.ndarray, gt: np.ndarray, fps: float, mask: np.ndarray | None = ...,
                      *, return_coverage: Literal[False] = ...) -> float: ...
@overload
def accel_error_mm_s2(pred: np.ndarray, gt: np.ndarray, fps: float, mask: np.ndarray | None = ...,
                      *, return_coverage: Literal[True]) -> tuple[float, float]: ...
def accel_error_mm_s2(pred: np.ndarray, gt: np.ndarray, fps: float, mask: np.ndarray | None = None,
                      *, return_coverage: bool = False) -> float | tuple[float, float]:
    """Mean norm of the acceleration difference, ``(T, ..., J, 3) m, fps Hz -> mm/s^2``; time is axis 0.

    Acceleration is the central second difference times fps^2, at frames 1..T-2. A sample counts only when the
    joint is finite (and selected by ``mask``, broadcastable to ``(T, ..., J)``) in all three frames. This is the
    accel error of Kanazawa et al. (HMMR, 2019), as in VIBE, but in physical units rather than mm/frame^2.
    """
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    check_same_shape(pred, gt, last_dim=3)
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    if pred.shape[0] < 3:
        return (float("nan"), float("nan")) if return_coverage else float("nan")
    selected = as_mask(mask, pred.shape[:-1])
    diff = (_second_difference(pred) - _second_difference(gt)) * fps**2
    errors = np.linalg.norm(diff, axis=-1) * M_TO_MM
    gt_ok = all_finite(gt) & selected
    reference = gt_ok[2:] & gt_ok[1:-1] & gt_ok[:-2]
    result = mean_and_coverage(errors, reference & np.isfinite(errors), reference)
    return result if return_coverage else result[0]


def person_mapping(est: np.ndarray, gt: np.ndarray) -> dict[int, int]:
    """Estimated person index -> true person index, by least mean joint distance over the bout (Hungarian).

    est (T, P, J, 3), gt (T, G, J, 3) m, NaN where absent; persons never seen together are not mapped. Synthetic
    truth numbers persons by boxer, the pipeline by association order: metrics must match them, not assume them.
    """
    cost = np.full((est.shape[1], gt.shape[1]), 1e6)
    for i in range(est.shape[1]):
        for j in range(gt.shape[1]):
            d = np.linalg.norm(est[:, i] - gt[:, j], axis=-1)
            if np.isfinite(d).any():
                cost[i, j] = np.nanmean(d)
    rows, cols = linear_sum_assignment(cost)
    return {int(r): int(c) for r, c in zip(rows, cols) if cost[r, c] < 1e6}
