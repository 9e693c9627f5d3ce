"""The evidence the QA checks judge (plain data, no table reading): per camera and per person, on a frame grid.

Kept apart from :mod:`ringcap.qa.evidence` (which reads every stage's tables) so that the 2D checks before
association (:mod:`ringcap.qa.gate`) depend on the 2D tables only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class CameraEvidence:
    """One camera's 2D evidence: detections with any confident keypoint, their mean keypoint confidence (0..1),
    the share associated to a person across views (None without an association), track segments' median length
    (s; None without per-view track ids), and the per-frame mean confidence over ``frames``."""

    camera: str
    n_detections: int
    mean_confidence: float | None
    associated_share: float | None
    track_segment_s: float | None
    n_track_segments: int
    confidence_per_frame: np.ndarray  # (T,) on BoutEvidence.frames, NaN where no detection


@dataclass(frozen=True)
class PersonSeries:
    """(T,) per-frame values of one person on :attr:`BoutEvidence.frames` (NaN where not measured)."""

    reprojection_px: np.ndarray | None = None  # median over triangulated joints
    views: np.ndarray | None = None  # median views of the triangulated joints
    filled: np.ndarray | None = None  # share of present joints that are spline- or EKF-filled
    present: np.ndarray | None = None  # bool: any joint present
    cameras_seen: tuple[str, ...] = ()  # cameras whose views were used at least once
    bone_length_cv: float | None = None  # median over limbs of std / mean of the triangulated length
    fit_residual_mm: np.ndarray | None = None  # fitted vs triangulated COCO17, mean over joints
    fit_reprojection_px: np.ndarray | None = None  # fitted COCO17 in the images vs the detections, median
    fit_feet_height_m: np.ndarray | None = None  # lowest SMPL24 ankle/foot of the fit above the floor
    truth_error_mm: np.ndarray | None = None  # triangulated vs true joints, mean over joints (synthetic bouts)
    physics_to_fit_mm: np.ndarray | None = None  # physics SMPL24 joints vs the fit's, mean over joints
    penetration_mm: np.ndarray | None = None
    floor_penetration_mm: np.ndarray | None = None
    residual_force_n: np.ndarray | None = None
    physics_feet_height_m: np.ndarray | None = None
    lost: np.ndarray | None = None  # bool


@dataclass(frozen=True)
class BoutEvidence:
    """Per camera and per person evidence of one bout x camera set on the frame grid ``frames`` (bout frames)."""

    frames: np.ndarray
    fps: float
    n_boxers: int | None
    cameras: Mapping[str, CameraEvidence] = field(default_factory=dict)
    persons: Mapping[int, PersonSeries] = field(default_factory=dict)
    n_referees: int = 0  # the sheet's referees, expected beside the boxers

    @property
    def minutes(self) -> float:
        return len(self.frames) / self.fps / 60.0 if self.fps > 0 else 0.0
