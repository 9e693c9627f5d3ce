"""Settings of the ground stage (frozen dataclass; the config schema's ``ground`` section repeats them with units)."""

from __future__ import annotations

from dataclasses import dataclass

from ringcap.errors import ConfigError


@dataclass(frozen=True)
class GroundSettings:
    """How the floor plane is estimated from the triangulated feet.

    ankle_height_m: height of the COCO ankle keypoint above the sole of a flat foot, m, for a person of the body
        model's mean leg length (scaled by each person's leg length); None: measured on the body model.
    still_speed_m_s: a foot slower than this (over ``still_window_s``) is standing, m/s.
    still_window_s: the speed is the displacement over this centred window, s.
    max_jump_m: a foot that moves more than this between two frames is a jump (the sample and its neighbours are
        dropped), m.
    min_still_feet: fewest standing-foot samples a plane is fitted to.
    min_extent_m: the standing feet must spread this far (standard deviation along the plane's second axis) for
        the plane's tilt to be fitted; below, the normal is the people's mean "up" and only the offset is fitted, m.
    ransac_threshold_m: inlier distance of the RANSAC plane, m.
    ransac_iterations: RANSAC hypotheses.
    max_up_angle_deg: largest angle between the fitted normal and the people's mean spine direction (pelvis ->
        neck); beyond it the floor is refused as incoherent, deg.
    inconsistent_foot_m: a person whose median foot height over the plane is beyond this is named inconsistent, m.
    sheet_disagreement_m: a sheet floor this far from the feet's (at the people's mean position) is warned about, m.
    preferred_views: the plane is fitted to feet triangulated from at least this many cameras when there are
        ``min_still_feet`` of them, else to all.
    seed: RANSAC random seed.
    foot_keypoints: take the soles from the triangulated foot keypoints (heel, big and small toe) where the 2D
        source carries them (imported OpenPose BODY_25 / BODY_25B); else, and without them, from the ankles. Off by
        default: on the one real bout measured (Pose2Sim, OpenPose BODY_25B) the triangulated toe points sit on
        top of the toes, 3-8 cm over the sole, and put the floor 77 mm high where the ankles put it 61 mm high.
    foot_keypoint_height_m: height over the floor of a standing foot's lowest keypoint, m. 0: the toe tips and the
        heel are annotated on the foot's outline, and the lowest of them is taken as touching the floor (not tuned
        on any data; a detector that places them higher lifts the floor by as much).
    max_foot_from_ankle_m: a foot keypoint farther than this from its ankle is not that foot's (a
        mistriangulation, or the other foot's), m: beyond any adult foot's heel-to-ankle or toe-to-ankle distance.
    """

    ankle_height_m: float | None = None
    still_speed_m_s: float = 0.3
    still_window_s: float = 0.2
    max_jump_m: float = 0.15
    min_still_feet: int = 20
    min_extent_m: float = 0.3
    ransac_threshold_m: float = 0.03
    ransac_iterations: int = 400
    max_up_angle_deg: float = 40.0
    inconsistent_foot_m: float = 0.1
    sheet_disagreement_m: float = 0.2
    preferred_views: int = 3
    seed: int = 0
    foot_keypoints: bool = False
    foot_keypoint_height_m: float = 0.0
    max_foot_from_ankle_m: float = 0.3

    def __post_init__(self) -> None:
        positive = {"still_speed_m_s": self.still_speed_m_s, "still_window_s": self.still_window_s,
                    "max_jump_m": self.max_jump_m,
                    "ransac_threshold_m": self.ransac_threshold_m, "min_extent_m": self.min_extent_m,
                    "inconsistent_foot_m": self.inconsistent_foot_m,
                    "sheet_disagreement_m": self.sheet_disagreement_m,
                    "max_foot_from_ankle_m": self.max_foot_from_ankle_m}
        for key, value in positive.items():
            if not value > 0:
                raise ConfigError(f"ground.{key} must be positive, got {value}")
        if self.ankle_height_m is not None and not 0 <= self.ankle_height_m < 0.5:
            raise ConfigError(f"ground.ankle_height_m must lie in [0, 0.5) m, got {self.ankle_height_m}")
        if not 0 <= self.foot_keypoint_height_m < 0.2:
            raise ConfigError(f"ground.foot_keypoint_height_m must lie in [0, 0.2) m, "
                              f"got {self.foot_keypoint_height_m}")
        if self.min_still_feet < 3 or self.ransac_iterations < 1:
            raise ConfigError("ground.min_still_feet must be >= 3 and ground.ransac_iterations >= 1")
        if not 0 < self.max_up_angle_deg < 90:
            raise ConfigError(f"ground.max_up_angle_deg must lie in (0, 90), got {self.max_up_angle_deg}")
