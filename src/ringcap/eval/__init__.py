"""Evaluation metrics against ground truth: 3D joints, 2D keypoints, tracking / identity, physical plausibility.

All functions are NaN-aware (missing estimates are excluded, never scored as zero) and take metres or pixels;
names ending in ``_mm``, ``_mm_s`` or ``_mm_s2`` return millimetres (per second, per second squared).
"""

from ringcap.eval.joints3d import (
    accel_error_mm_s2,
    joint_errors_mm,
    limb_correct,
    mpjpe_mm,
    mpjpe_procrustes_mm,
    mpjpe_root_aligned_mm,
    pcp,
    person_mapping,
    procrustes_align,
)
from ringcap.eval.keypoints2d import pck, pck05, pck10
from ringcap.eval.physics import (
    floor_penetration_mm,
    foot_skating_mm,
    foot_skating_mm_s,
    interpenetration_depth_mm,
    segment_distance,
)
from ringcap.eval.tracking import box_iou, identity_accuracy, tracking_metrics, tracking_metrics_points

__all__ = [
    "accel_error_mm_s2", "box_iou", "floor_penetration_mm", "foot_skating_mm", "foot_skating_mm_s",
    "identity_accuracy", "interpenetration_depth_mm", "joint_errors_mm", "limb_correct", "mpjpe_mm",
    "mpjpe_procrustes_mm", "mpjpe_root_aligned_mm", "pck", "pck05", "pck10", "pcp", "person_mapping",
    "procrustes_align", "segment_distance", "tracking_metrics", "tracking_metrics_points",
]
