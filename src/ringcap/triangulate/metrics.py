"""What the triangulation stage reports into qa/metrics.json: against ground truth where it exists, else
self-consistency (reprojection error, how much came from splines and the EKF)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ringcap.eval import identity_accuracy, joint_errors_mm, mpjpe_mm, person_mapping
from ringcap.io.ground_truth import (KIND_JOINTS3D, ROLE_BOXER, ROLE_OTHER, ROLE_REFEREE, fixed_list_to_numpy,
                                     read_ground_truth,
                                     roles_of)
from ringcap.triangulate.stage import Joints3D, Source

ID_MATCH_THRESHOLD_M = 0.5  # a true person and an estimate farther apart (mean over joints) are not the same


@dataclass(frozen=True)
class GroundTruthJoints:
    """True COCO17 joints on the bout's timeline: frame (T,), person_id (P,), points (T, P, 17, 3) m (NaN absent),
    role (P,) str ('boxer', 'referee', 'other')."""

    frame: np.ndarray
    person_id: np.ndarray
    points: np.ndarray
    role: np.ndarray


def _aligned(joints: Joints3D, gt: GroundTruthJoints) -> tuple[np.ndarray, np.ndarray]:
    """Estimates on the ground truth's frame grid: (T_gt, P_est, 17, 3), NaN where the estimate has no frame."""
    est = np.full((len(gt.frame), len(joints.person_id), 17, 3), np.nan)
    where = {int(f): i for i, f in enumerate(joints.frame)}
    rows = np.array([where.get(int(f), -1) for f in gt.frame])
    ok = rows >= 0
    est[ok] = joints.points[rows[ok]]
    return est, ok


def triangulation_metrics(joints: Joints3D, gt: GroundTruthJoints | None = None) -> dict[str, Any]:
    """Metrics of one bout x camera set. Keys carry units; fractions in [0, 1]."""
    src = joints.source
    present = src != Source.MISSING
    tri = src == Source.TRIANGULATED
    out: dict[str, Any] = {
        "persons": int(len(joints.person_id)),
        "frames": int(len(joints.frame)),
        "reproj_error_median_px": float(np.nanmedian(joints.reproj_error_px[tri])) if tri.any() else None,
        "fraction_triangulated": float(tri.sum() / max(src.size, 1)),
        "fraction_spline": float((src == Source.SPLINE).sum() / max(src.size, 1)),
        "fraction_ekf": float((src == Source.EKF).sum() / max(src.size, 1)),
        "fraction_missing": float((~present).sum() / max(src.size, 1)),
    }
    if gt is None:
        return out
    est, _ = _aligned(joints, gt)
    boxers = gt.role == ROLE_BOXER
    out.update(_against_truth(joints, est, gt.frame, gt.person_id[boxers], gt.points[:, boxers]))
    if not boxers.all():
        out["per_role"] = _per_role(joints, est, gt)
    return out


def _against_truth(joints: Joints3D, est: np.ndarray, gt_frame: np.ndarray, gt_ids: np.ndarray,
                   gt_points: np.ndarray) -> dict[str, Any]:
    """MPJPE, 95th percentile joint error, coverage, extra persons and identity accuracy of the estimates ``est``
    (T, P, 17, 3) m against the true persons ``gt_points`` (T, G, 17, 3) m on the same frames."""
    mapping = person_mapping(est, gt_points)
    # Estimates re-indexed to their true persons (unmapped estimates are extra persons, not scored here).
    matched = np.full_like(gt_points, np.nan)
    for e, g in mapping.items():
        matched[:, g] = est[:, e]
    gt_present = np.isfinite(gt_points).all(axis=-1).any(axis=-1)  # (T, G) true person-frames
    est_present = np.isfinite(matched).all(axis=-1).any(axis=-1)
    errors = joint_errors_mm(matched, gt_points)
    # Identity: every (frame, estimate) against every (frame, true person), matched per frame by distance.
    t_idx, p_idx = np.nonzero(np.isfinite(est).all(axis=-1).any(axis=-1))
    g_t, g_p = np.nonzero(gt_present)
    return {
        "mpjpe_mm": mpjpe_mm(matched, gt_points),
        "joint_error_p95_mm": float(np.nanpercentile(errors, 95)) if np.isfinite(errors).any() else None,
        "coverage": float((gt_present & est_present).sum() / max(gt_present.sum(), 1)),
        "extra_persons": int(len(joints.person_id) - len(mapping)),
        "id_accuracy": identity_accuracy(gt_frame[g_t], gt_ids[g_p], gt_points[g_t, g_p], gt_frame[t_idx],
                                         joints.person_id[p_idx], est[t_idx, p_idx], ID_MATCH_THRESHOLD_M),
    }


def _per_role(joints: Joints3D, est: np.ndarray, gt: GroundTruthJoints) -> dict[str, Any]:
    """Where the truth has more than boxers: the boxers' and the referee's accuracy (each role's estimates mapped
    to its true persons); ``role_accuracy``: the share of estimates, mapped to every true person at once, given
    their true person's role; ``outside_persons``: estimates of people outside the ropes (who should have none)."""
    mapping = person_mapping(est, gt.points)
    out: dict[str, Any] = {}
    for role in (ROLE_BOXER, ROLE_REFEREE):
        mine = gt.role == role
        if not mine.any():
            continue
        entry = _against_truth(joints, est, gt.frame, gt.person_id[mine], gt.points[:, mine])
        entry["true_persons"] = int(mine.sum())
        entry.pop("extra_persons")
        out[role] = entry
    if joints.role is not None and mapping:
        out["role_accuracy"] = float(np.mean([joints.role[e] == gt.role[g] for e, g in mapping.items()]))
    out["outside_persons"] = int(sum(gt.role[g] == ROLE_OTHER for g in mapping.values()))
    return out


def read_ground_truth_joints(directory: str | os.PathLike[str],
                             roles: tuple[str, ...] | None = (ROLE_BOXER,)) -> GroundTruthJoints:
    """The true COCO17 joints of a bout from its ground-truth directory (``joints3d.parquet`` of ringcap.synth):
    the persons whose role is in ``roles`` (default the boxers), everyone with None."""
    table = read_ground_truth(Path(directory) / "joints3d.parquet", KIND_JOINTS3D, roles=roles)
    frames = table["frame"].to_numpy().astype(np.int64)
    persons = table["person"].to_numpy().astype(np.int64)
    coco = fixed_list_to_numpy(table["coco17_m"], (17, 3))
    frame_ids, ti = np.unique(frames, return_inverse=True)
    person_ids, pi = np.unique(persons, return_inverse=True)
    points = np.full((len(frame_ids), len(person_ids), 17, 3), np.nan)
    points[ti, pi] = coco
    role = np.full(len(person_ids), ROLE_BOXER, dtype=object)
    role[pi] = roles_of(table)
    return GroundTruthJoints(frame_ids, person_ids, points, role)
