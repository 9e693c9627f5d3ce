"""Per-camera 2D evidence from the keypoint table alone: detections, keypoint confidence, the share associated
across views, track segments."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ringcap.io.keypoints2d import Keypoints2D
from ringcap.qa.evidence_types import CameraEvidence


def track_segments(frames: np.ndarray, track_ids: np.ndarray) -> list[int]:
    """Lengths (frames) of the runs of consecutive frames of each per-view track id (ids < 0 ignored)."""
    lengths: list[int] = []
    for tid in np.unique(track_ids[track_ids >= 0]).tolist():
        f = np.unique(frames[track_ids == tid])
        breaks = np.flatnonzero(np.diff(f) > 1)
        edges = np.concatenate([[0], breaks + 1, [len(f)]])
        lengths += np.diff(edges).tolist()
    return lengths


def camera_evidence_of(kp: Keypoints2D, cameras: Sequence[str], frames: np.ndarray, fps: float,
                       associated_rows: np.ndarray | None = None) -> dict[str, CameraEvidence]:
    """Per camera: detections, their confidence, the share associated (``associated_rows``: rows of ``kp`` the
    association kept; None before association) and the track segments, on the frame grid ``frames``."""
    seen = kp.confidence.max(axis=1) > 0 if len(kp) else np.zeros(0, bool)  # a hidden boxer's rows have none
    associated = np.zeros(len(kp), bool)
    if associated_rows is not None and len(associated_rows):
        associated[associated_rows] = True
    out = {}
    for cam in cameras:
        rows = np.flatnonzero((kp.camera == cam) & seen)
        conf = kp.confidence[rows].mean(axis=1) if rows.size else np.zeros(0)
        per_frame = np.full(len(frames), np.nan)
        if rows.size and len(frames):
            idx = np.searchsorted(frames, kp.frame[rows])
            ok = (idx < len(frames)) & (frames[np.minimum(idx, len(frames) - 1)] == kp.frame[rows])
            total, count = np.zeros(len(frames)), np.zeros(len(frames))
            np.add.at(total, idx[ok], conf[ok])
            np.add.at(count, idx[ok], 1.0)
            with np.errstate(invalid="ignore"):
                per_frame = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        tracked = np.flatnonzero(kp.camera == cam)
        segments = track_segments(kp.frame[tracked], kp.track_id[tracked]) if tracked.size else []
        segment_s = (float(np.median(segments)) / fps if segments and fps > 0 else None)
        out[cam] = CameraEvidence(
            camera=cam, n_detections=int(rows.size), mean_confidence=float(conf.mean()) if rows.size else None,
            associated_share=(float(associated[rows].mean()) if rows.size and associated_rows is not None
                              else None),
            track_segment_s=segment_s, n_track_segments=len(segments), confidence_per_frame=per_frame)
    return out
