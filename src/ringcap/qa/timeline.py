"""The page's plots over time and its per-camera table, drawn from :class:`ringcap.qa.evidence.BoutEvidence`.

One plot per quantity, one line per person (or camera), the check's warn level as a yellow line where it has one.
"""

from __future__ import annotations

import numpy as np

from ringcap.qa.check_settings import CheckSettings
from ringcap.qa.evidence import BoutEvidence
from ringcap.qa.pages import Section, _esc, data_table
from ringcap.qa.palette import person_hex
from ringcap.qa.plots import timeseries_svg

PLOT_WIDTH = 400  # user units of each plot's drawing area: two plots side by side on a laptop screen
CAMERA_COLOURS = ("#0969da", "#cf222e", "#1a7f37", "#8250df", "#bf8700", "#0a7d8c", "#d6336c", "#6e7781")

# (PersonSeries attribute, title, unit, scale to the unit, the check whose warn level is drawn or None)
PERSON_PLOTS: tuple[tuple[str, str, str, float, str | None], ...] = (
    ("reprojection_px", "median reprojection error of the triangulated joints", "px", 1.0, "reprojection_error_px"),
    ("views", "median views per triangulated joint", "views", 1.0, "views_per_joint"),
    ("filled", "share of present joints spline- or EKF-filled", "share", 1.0, None),
    ("truth_error_mm", "3D error against the ground truth (mean over joints)", "mm", 1.0, None),
    ("fit_residual_mm", "SMPL fit vs triangulated joints (mean over joints)", "mm", 1.0, "fit_residual_mm"),
    ("fit_reprojection_px", "SMPL fit reprojected vs 2D detections (median)", "px", 1.0, "fit_reprojection_px"),
    ("fit_feet_height_m", "lower foot above the floor: SMPL fit", "cm", 100.0, "feet_height_m"),
    ("physics_to_fit_mm", "physics motion vs the SMPL fit it tracks (mean over joints)", "mm", 1.0, None),
    ("penetration_mm", "physics: overlap with the other boxer", "mm", 1.0, None),
    ("floor_penetration_mm", "physics: depth below the floor", "mm", 1.0, None),
    ("residual_force_n", "physics: root residual force", "N", 1.0, None),
    ("physics_feet_height_m", "lower foot above the floor: physics", "cm", 100.0, "feet_height_m"),
    ("lost", "physics lost tracking (1 = lost)", "lost", 1.0, None),
)


def camera_table(evidence: BoutEvidence) -> str:
    """Per camera: detections, mean keypoint confidence, associated share, track segments (HTML table)."""
    rows = [[cam, e.n_detections, None if e.mean_confidence is None else round(e.mean_confidence, 3),
             None if e.associated_share is None else round(e.associated_share, 3), e.n_track_segments or None,
             None if e.track_segment_s is None else round(e.track_segment_s, 2)]
            for cam, e in evidence.cameras.items()]
    return data_table(["camera", "detections", "mean keypoint confidence", "associated share", "track segments",
                       "median segment s"], rows)


def _warn_line(frames: np.ndarray, level: float | None, scale: float) -> list[tuple[str, np.ndarray, str]]:
    if level is None or len(frames) == 0:
        return []
    return [(f"warn {level * scale:g}", np.full(len(frames), level * scale), "#bf8700")]


def timeline_section(evidence: BoutEvidence, checks: CheckSettings) -> Section | None:
    """Per-frame plots of every quantity measured (absent quantities skipped); None without frames."""
    frames = evidence.frames
    if len(frames) == 0 or (not evidence.persons and not evidence.cameras):
        return None
    plots: list[str] = []
    if evidence.cameras:
        series = [(cam, e.confidence_per_frame, CAMERA_COLOURS[i % len(CAMERA_COLOURS)])
                  for i, (cam, e) in enumerate(evidence.cameras.items())]
        series += _warn_line(frames, checks.keypoint_confidence_warn, 1.0)
        plots.append(timeseries_svg(frames, series, "mean keypoint confidence of the detections, per camera",
                                    unit="conf.", width=PLOT_WIDTH))
    flat: list[str] = []
    for attr, title, unit, scale, check in PERSON_PLOTS:
        series = [(f"#{pid}", np.asarray(getattr(s, attr), np.float64) * scale, person_hex(pid))
                  for pid, s in evidence.persons.items() if getattr(s, attr) is not None]
        if not series or not any(np.isfinite(v).any() for _, v, _ in series):
            continue
        if all(np.nanmax(np.abs(v)) == 0 for _, v, _ in series if np.isfinite(v).any()):
            flat.append(title)  # a plot of zeros says less than its name in a list
            continue
        if check is not None:
            series += _warn_line(frames, checks.levels(check).warn, scale)
        plots.append(timeseries_svg(frames, series, title, unit=unit, width=PLOT_WIDTH))
    if not plots and not flat:
        return None
    zeros = (f"<p>Zero in every frame for every person: {_esc('; '.join(flat))}.</p>" if flat else "")
    return Section("Over time", "<p class='muted'>Bout frames on the horizontal axis; long bouts keep each "
                                "column's worst value. Yellow line: the level at which a check warns.</p>"
                   + f"<div class='plots'>{''.join(plots)}</div>{zeros}")


def camera_section(evidence: BoutEvidence) -> Section | None:
    if not evidence.cameras:
        return None
    return Section("Cameras", camera_table(evidence))

