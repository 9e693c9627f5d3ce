"""Thresholds of the QA checks (config section ``qa.checks``): per check a ``{name}_warn`` and a ``{name}_fail`` level.

Whether a value is bad above or below its levels is the check's own (``ringcap.qa.checks``); a level of ``None``
disables that severity. Units are in the check names and in ``workflow/schemas/config.schema.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ringcap.errors import ConfigError


@dataclass(frozen=True)
class Levels:
    """The value at which a check warns and at which it fails (None: never)."""

    warn: float | None = None
    fail: float | None = None


@dataclass(frozen=True)
class CheckSettings:
    """Warn and fail levels of every QA check, flat so that the config reads ``keypoint_confidence_warn: 0.4``.

    Below the level is bad: keypoint_confidence, reference_recall, associated_share, track_segment_s,
    views_per_joint, role_margin_m.
    Above it is bad: every other check. The schema (``qa.checks``) gives each one's meaning and unit.
    """

    # mean over a camera's detections, 0..1
    keypoint_confidence_warn: float | None = 0.4
    keypoint_confidence_fail: float | None = 0.25
    # per camera with imported keypoints beside the video: share of their persons a tracked box meets, 0..1
    reference_recall_warn: float | None = 0.5
    reference_recall_fail: float | None = 0.2
    # detections associated across views, 0..1
    associated_share_warn: float | None = 0.5
    associated_share_fail: float | None = 0.2
    # median length of a camera's track segments, s
    track_segment_s_warn: float | None = 1.0
    track_segment_s_fail: float | None = None
    # persons triangulated beyond the sheet's n_boxers + referees
    extra_persons_warn: float | None = 0
    extra_persons_fail: float | None = None
    # boxers and referees of the sheet never triangulated
    missing_persons_warn: float | None = 0
    missing_persons_fail: float | None = None
    # how much farther the nearest non-boxer stays from a boxer than the boxers from each other, m
    role_margin_m_warn: float | None = 0.3
    role_margin_m_fail: float | None = None
    # per person, median over triangulated joints
    reprojection_error_px_warn: float | None = 10.0
    reprojection_error_px_fail: float | None = 25.0
    # per person, median views of a triangulated joint
    views_per_joint_warn: float | None = 3.0
    views_per_joint_fail: float | None = None
    # per person, share of present joints spline/EKF-filled
    filled_share_warn: float | None = 0.3
    filled_share_fail: float | None = 0.7
    # per person, median coefficient of variation of limbs
    bone_length_cv_warn: float | None = 0.15
    bone_length_cv_fail: float | None = 0.35
    # per person, fit vs triangulated joints
    fit_residual_mm_warn: float | None = 50.0
    fit_residual_mm_fail: float | None = 120.0
    # per person, fit vs triangulated joints over the triangulation's own noise (stages.fit.per_person)
    fit_residual_over_noise_warn: float | None = 1.5
    fit_residual_over_noise_fail: float | None = 3.0
    # per person, fitted joints vs 2D detections
    fit_reprojection_px_warn: float | None = 15.0
    fit_reprojection_px_fail: float | None = 40.0
    # physics' floor-consistent reference vs fit
    reference_correction_mm_warn: float | None = 30.0
    reference_correction_mm_fail: float | None = 80.0
    # per person, simulated joints vs the floor-consistent reference the tracker followed, mean mm
    physics_departure_mm_warn: float | None = 50.0
    physics_departure_mm_fail: float | None = 150.0
    # per person, share of frames physics lost tracking
    lost_share_warn: float | None = 0.05
    lost_share_fail: float | None = 0.25
    # per person, lost-tracking events
    falls_warn: float | None = 0
    falls_fail: float | None = None
    # median root residual force, % of body weight
    residual_force_pct_warn: float | None = 25.0
    residual_force_pct_fail: float | None = 60.0
    # per person, |median height of the lower foot|, m
    feet_height_m_warn: float | None = 0.10
    feet_height_m_fail: float | None = 0.30

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                raise ConfigError(f"qa.checks.{f.name} must be a number or null, got {value!r}")

    def levels(self, check: str) -> Levels:
        """The warn and fail levels of ``check`` (a name of :data:`CHECKS`)."""
        return Levels(getattr(self, f"{check}_warn"), getattr(self, f"{check}_fail"))


CHECKS: tuple[str, ...] = (
    "keypoint_confidence", "reference_recall", "associated_share", "track_segment_s", "extra_persons",
    "missing_persons", "role_margin_m",
    "reprojection_error_px", "views_per_joint", "filled_share", "bone_length_cv", "fit_residual_mm",
    "fit_residual_over_noise", "fit_reprojection_px", "reference_correction_mm", "physics_departure_mm",
    "lost_share", "falls", "residual_force_pct", "feet_height_m",
)
