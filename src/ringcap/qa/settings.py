"""Settings of the QA pages (config section ``qa``)."""

from __future__ import annotations

from dataclasses import dataclass

from ringcap.qa.check_settings import CheckSettings

from ringcap.errors import ConfigError


@dataclass(frozen=True)
class QASettings:
    """Knobs of the bout QA page.

    overlay_frames: frames per camera in the strip of reprojected skeletons.
    overlay_width_px: width each overlay image is scaled to, px.
    jpeg_quality: JPEG quality of the overlay images, 1..100.
    heatmap_max_columns: longer bouts are max-pooled over frames into this many heatmap columns.
    flag_reproj_error_px: a person-frame whose median joint reprojection error exceeds this is flagged, px.
    flag_min_views: a person-frame whose median triangulated joint has fewer views than this is flagged.
    flag_merge_gap_frames: flagged runs of one person and reason at most this many frames apart are merged.
    viewer_max_frames: the 3D view keeps every k-th frame so that at most this many remain.
    scrubber_fps: frames per bout-second the frame scrubber keeps (and plays at), frames/s.
    scrubber_max_frames: the frame scrubber keeps at most this many frames per camera (0: no scrubber).
    scrubber_size_px: longer side of each scrubber frame, px.
    scrubber_jpeg_quality: JPEG quality of the scrubber frames, 1..100.
    floor_z_m: height of the floor the feet checks measure from, m (world frame, Z up).
    checks: warn / fail levels of the verdict's checks (:class:`CheckSettings`).
    """

    overlay_frames: int = 4
    overlay_width_px: int = 320
    jpeg_quality: int = 80
    heatmap_max_columns: int = 600
    flag_reproj_error_px: float = 10.0
    flag_min_views: int = 2
    flag_merge_gap_frames: int = 2
    viewer_max_frames: int = 3000
    scrubber_fps: float = 5.0
    scrubber_max_frames: int = 600
    scrubber_size_px: int = 240
    scrubber_jpeg_quality: int = 60
    floor_z_m: float = 0.0
    checks: CheckSettings = CheckSettings()

    def __post_init__(self) -> None:
        if self.overlay_frames < 0 or self.overlay_width_px < 16:
            raise ConfigError("qa.overlay_frames must be >= 0 and qa.overlay_width_px >= 16")
        if not 1 <= self.jpeg_quality <= 100:
            raise ConfigError(f"qa.jpeg_quality must lie in 1..100, got {self.jpeg_quality}")
        if self.scrubber_max_frames < 0 or self.scrubber_size_px < 16 or not self.scrubber_fps > 0:
            raise ConfigError("qa.scrubber_max_frames must be >= 0, qa.scrubber_size_px >= 16 and "
                              "qa.scrubber_fps > 0")
        if not 1 <= self.scrubber_jpeg_quality <= 100:
            raise ConfigError(f"qa.scrubber_jpeg_quality must lie in 1..100, got {self.scrubber_jpeg_quality}")
        if self.heatmap_max_columns < 1 or self.viewer_max_frames < 1:
            raise ConfigError("qa.heatmap_max_columns and qa.viewer_max_frames must be >= 1")
        if not self.flag_reproj_error_px > 0 or self.flag_min_views < 1 or self.flag_merge_gap_frames < 0:
            raise ConfigError("qa.flag_reproj_error_px must be > 0, qa.flag_min_views >= 1, "
                              "qa.flag_merge_gap_frames >= 0")
