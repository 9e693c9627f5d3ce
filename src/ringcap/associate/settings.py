"""Settings of the association stage (a frozen dataclass; the workflow builds it from the config)."""

from __future__ import annotations

from dataclasses import dataclass

from ringcap.errors import ConfigError


@dataclass(frozen=True)
class AssociationSettings:
    """Knobs of :func:`ringcap.associate.associate`. Pixel values refer to ideal-pinhole (undistorted) images.

    Cross-view matching
        max_epipolar_px: gate on a detection pair's cost (confidence-weighted mean symmetric epipolar distance over
            shared joints, blended with the box-centroid term), px.
        centroid_weight: weight in [0, 1] of the box-centroid epipolar distance in that cost.
        min_joint_confidence: joints below this detector confidence (0..1) are ignored everywhere.
        min_keypoints: a detection with fewer confident joints is ignored.
        min_common_joints: a pair needs this many joints confident in both views to get a cost.
        min_views: views a group needs to be triangulated (a 3D person); fewer -> 2D-only evidence.
        max_reprojection_px: a group whose mean reprojection error exceeds this loses its worst view until it
            passes or drops below ``min_views``, px.
    Temporal linking
        max_step_m: gate on the torso centroid's move from the predicted position between consecutive frames, m.
        reid_max_gap_frames: a track unseen for up to this many frames may be re-linked, frames.
        reid_max_distance_m: gate for re-linking after a gap of more than one frame, m.
        vote_bonus_m: cost reduction, m, for a candidate whose per-view track ids are linked to a track.
        id_memory_frames: memory of the link from a per-view track id to a track: its tally of rows fades by
            1 - 1/id_memory_frames per row, so geometry must contradict a link for a while to turn it, frames.
        max_single_view_px: gate for attaching a 1-view detection to a track by reprojecting the track's predicted
            3D joints (mean joint distance), px.
    Rejection of distractors
        n_persons: persons expected (None: keep every plausible track).
        min_track_frames: tracks triangulated in fewer frames are dropped, frames.
        floor_z_m: None (default): the people's ankle level is estimated from the tracks themselves, along
            their mean spine direction (the calibration's world may put the floor anywhere, and its z axis need
            not point up); set: the ankle level is the horizontal plane z = floor_z_m of the world, m.
        max_floor_clearance_m: a 3D candidate whose lowest triangulated ankle is higher above that ankle level
            than this is implausible (a person stands on the canvas), m; None disables the test.
        max_limb_m: any triangulated COCO17 limb longer than this marks the candidate implausible, m.
        min_plausible_fraction: a track must be plausible in this fraction (0..1) of the frames where it is judged.
    """

    max_epipolar_px: float = 25.0
    centroid_weight: float = 0.2
    min_joint_confidence: float = 0.2
    min_keypoints: int = 5
    min_common_joints: int = 3
    min_views: int = 2
    max_reprojection_px: float = 20.0
    max_step_m: float = 0.5
    reid_max_gap_frames: int = 30
    reid_max_distance_m: float = 1.0
    vote_bonus_m: float = 0.5
    id_memory_frames: float = 20.0
    max_single_view_px: float = 80.0
    n_persons: int | None = None
    min_track_frames: int = 3
    floor_z_m: float | None = None
    max_floor_clearance_m: float | None = 0.5
    max_limb_m: float = 1.0
    min_plausible_fraction: float = 0.5

    def __post_init__(self) -> None:
        positive = ("max_epipolar_px", "max_reprojection_px", "max_step_m", "reid_max_distance_m",
                    "max_single_view_px", "max_limb_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"association setting {name} must be > 0, got {getattr(self, name)}")
        for name in ("centroid_weight", "min_joint_confidence", "min_plausible_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"association setting {name} must lie in [0, 1], got {getattr(self, name)}")
        if not self.id_memory_frames >= 1:
            raise ConfigError(f"association setting id_memory_frames must be >= 1, got {self.id_memory_frames}")
        if self.min_views < 2:
            raise ConfigError(f"association setting min_views must be >= 2 (triangulation), got {self.min_views}")
        if self.min_common_joints < 1 or self.min_keypoints < 1:
            raise ConfigError("association settings min_common_joints and min_keypoints must be >= 1")
        if self.n_persons is not None and self.n_persons < 1:
            raise ConfigError(f"association setting n_persons must be >= 1 or None, got {self.n_persons}")
        if self.reid_max_gap_frames < 1 or self.min_track_frames < 1:
            raise ConfigError("association settings reid_max_gap_frames and min_track_frames must be >= 1")
