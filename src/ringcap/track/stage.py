"""The ``track`` stage's door: detect and track the persons of one camera's video; score tracks against truth."""

from __future__ import annotations

import logging
import os
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pyarrow as pa

from ringcap.detect import DetectorSettings, make_detector
from ringcap.errors import ConfigError, StageError, VideoError
from ringcap.eval.tracking import tracking_metrics
from ringcap.io.ground_truth import roles_of
from ringcap.track.frames import video_frames
from ringcap.track.gaps import fill_hidden_gaps
from ringcap.track.identity import IdentitySettings, smooth_identities
from ringcap.track.ring_gate import RingGate, RingGateSettings, ring_reader
from ringcap.track.table import Tracks
from ringcap.track.tracker import Tracker, TrackerSettings

log = logging.getLogger(__name__)
GT_MIN_MASK_PX = 150  # truth boxes of persons showing fewer pixels are not expected to be detected
# The ring test looks this far ahead for the canvas's height before it judges the first frames without it (frames
# kept decoded meanwhile: 30 at 1080p are ~190 MB)
CANVAS_LOOKAHEAD_FRAMES = 30


class BoxDetector(Protocol):
    """What the stage needs of a detector: a BGR frame -> (boxes (M, 4) x0 y0 x1 y1 px, scores (M,))."""

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class TrackStageSettings:
    """The ``tracking`` config section: detector, tracker and bad-input tolerance."""

    detector: DetectorSettings = field(default_factory=DetectorSettings)
    tracker: TrackerSettings = field(default_factory=TrackerSettings)
    identity: IdentitySettings = field(default_factory=IdentitySettings)
    ring_gate: RingGateSettings = field(default_factory=RingGateSettings)
    max_bad_frames: int = 10  # undecodable frames tolerated per video (skipped, no detections)
    max_empty_s: float | None = None  # fail when no person is detected for this long (None: only warn)
    # Offline: a hidden boxer's box interpolated between his detections around a gap this long (0: off). On
    # demo01 cam04 (far boxer behind the near one for ~1 s): IDF1 0.926 -> 0.961.
    max_gap_frames: int = 60

    def __post_init__(self) -> None:
        if self.max_bad_frames < 0 or self.max_gap_frames < 0:
            raise ConfigError("tracking.max_bad_frames and tracking.max_gap_frames must be >= 0")


def track_camera(video: str | os.PathLike[str], camera: str, settings: TrackStageSettings, *, frame_offset: int = 0,
                 n_frames: int | None = None, n_persons: int = 0, bout: str | None = None, fps: float = 30.0,
                 ring: RingGate | None = None, detector: BoxDetector | None = None) -> tuple[Tracks, dict[str, Any]]:
    """Detect and track every frame of one video -> (tracks, info with ``n_frames``, ``bad_frames``,
    ``empty_spans`` (frame ranges without any detection, video frames), ``outside_ring_tracks`` (people kept from
    the ids for standing outside ``ring``; None: no ring test)). ``detector``: one other than the settings' (a
    benchmark's truth boxes), called on each decoded frame in order."""
    detector = detector if detector is not None else make_detector(settings.detector)
    tracker = Tracker(settings.tracker, max_tracks=n_persons, ring_limit_m=ring.limit_m if ring else None,
                      ring_window=settings.ring_gate.window)
    reader = ring_reader(ring, settings.ring_gate)
    rows: dict[str, list] = {"frame": [], "track_id": [], "box": [], "score": [], "hist": []}
    bad: list[int] = []
    empty_spans: list[list[int]] = []
    read = 0

    def track(index: int, image: np.ndarray, boxes: np.ndarray, scores: np.ndarray) -> None:
        tracked = tracker.update(index, image, boxes, scores,
                                 reader.distances(boxes) if reader is not None and len(boxes) else None)
        for box, score, tid, hist in zip(boxes, scores, tracked.ids, tracked.hists):
            if tid >= 0:
                rows["frame"].append(index)
                rows["track_id"].append(tid)
                rows["box"].append(box)
                rows["score"].append(score)
                rows["hist"].append(hist)
        for box, tid in zip(tracked.carried_boxes, tracked.carried_ids):  # hidden: no detection, score 0
            rows["frame"].append(index)
            rows["track_id"].append(tid)
            rows["box"].append(box)
            rows["score"].append(0.0)
            rows["hist"].append(np.full(tracked.hists.shape[1], np.nan, np.float32))

    # frames detected but not yet tracked: the ring test learns the canvas a little ahead of the tracker
    pending: deque[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = deque()
    try:
        for index, image in video_frames(video, camera, n_frames, settings.max_bad_frames):
            read += 1
            if image is None:
                bad.append(index)
                continue
            boxes, scores = detector.detect(image)
            if len(boxes) == 0:
                if empty_spans and empty_spans[-1][1] == index - 1:
                    empty_spans[-1][1] = index
                else:
                    empty_spans.append([index, index])
            if reader is None:
                track(index, image, boxes, scores)
                continue
            if len(boxes):
                reader.observe(boxes)
            pending.append((index, image, boxes, scores))
            while pending and (reader.canvas_m is not None or len(pending) > CANVAS_LOOKAHEAD_FRAMES):
                track(*pending.popleft())
        while pending:
            track(*pending.popleft())
    except VideoError as exc:
        raise StageError(str(exc), bout=bout, camera=camera) from exc
    if read == 0:
        raise StageError(f"video {os.fspath(video)!r} yielded no frame", bout=bout, camera=camera)
    longest = max((b - a + 1 for a, b in empty_spans), default=0)
    if longest:
        log.info("camera %s: no detection in %d frame span(s), longest %d frames (%.1f s)", camera,
                 len(empty_spans), longest, longest / fps)
    if settings.max_empty_s is not None and longest / fps > settings.max_empty_s:
        a, b = max(empty_spans, key=lambda s: s[1] - s[0])
        raise StageError(f"no person detected in frames {a}..{b} ({longest / fps:.1f} s > tracking.max_empty_s = "
                         f"{settings.max_empty_s} s)", bout=bout, camera=camera)
    frame = np.asarray(rows["frame"], np.int64)
    track_id = np.asarray(rows["track_id"], np.int64)
    box = np.asarray(rows["box"], np.float64).reshape(-1, 4)
    score = np.asarray(rows["score"], np.float64)
    if len(frame):
        smoothed = smooth_identities(frame, track_id, box, np.asarray(rows["hist"], np.float64), settings.identity)
        log.info("camera %s: identity smoothing relabelled %d of %d rows", camera,
                 int((smoothed != track_id).sum()), len(frame))
        track_id = smoothed
    if settings.max_gap_frames:
        carried = int((score == 0).sum())
        frame, track_id, box, score = fill_hidden_gaps(frame, track_id, box, score, settings.max_gap_frames,
                                                       settings.tracker.hidden_ioa)
        log.info("camera %s: hidden boxes %d carried -> %d after gap filling", camera, carried,
                 int((score == 0).sum()))
    tracks = Tracks(camera, frame, frame + frame_offset, track_id, box.astype(np.float32), score.astype(np.float32))
    if reader is not None:
        canvas = reader.canvas_m
        log.info("camera %s: %d track(s) kept from the ids for standing outside the ring (> %.1f m from its "
                 "centre, or feet %s m below the canvas at %s m); %d box(es) read below the canvas", camera,
                 tracker.outside_tracks, reader.limit_m, reader.below_canvas_m,
                 "unknown" if canvas is None else f"{canvas:.2f}", reader.below_canvas)
    return tracks, {"n_frames": read, "bad_frames": bad, "empty_spans": empty_spans,
                    "n_tracks": int(len(np.unique(tracks.track_id))),
                    "outside_ring_tracks": tracker.outside_tracks if ring is not None else None}


def gt_boxes(gt_keypoints: pa.Table, camera: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A ``gt_keypoints2d`` table -> video frames (R,), person ids (R,), boxes (R, 4) px of one camera (persons
    showing fewer than GT_MIN_MASK_PX pixels get a NaN box: not expected)."""
    frames, persons, boxes, _ = _gt_rows(gt_keypoints, camera)
    return frames, persons, boxes


def _gt_rows(gt_keypoints: pa.Table, camera: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`gt_boxes`, plus each row's role (R,) str ('boxer' where the table has no ``role`` column)."""
    cam = gt_keypoints.column("camera").cast(pa.string()).to_numpy(zero_copy_only=False).astype(str)
    sel = np.nonzero(cam == camera)[0]
    if len(sel) == 0:
        raise StageError(f"ground truth has no rows for camera {camera!r}")
    t = gt_keypoints.take(pa.array(sel))
    box = np.stack([t.column(c).to_numpy(zero_copy_only=False) for c in
                    ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")], axis=1).astype(np.float64)
    box[t.column("mask_area_px").to_numpy() < GT_MIN_MASK_PX] = np.nan
    return (t.column("frame").to_numpy().astype(np.int64), t.column("person").to_numpy().astype(np.int64), box,
            roles_of(t))


def track_metrics(tracks: Tracks, gt_keypoints: pa.Table | None, fps: float, n_frames: int) -> dict[str, Any]:
    """QA metrics of one camera's tracks: ``idf1``, ``id_switches_per_min``, ``mota``, ``recall``, ``precision``
    against the truth (IoU >= 0.5) when given, with ``per_role`` (``idf1, idp, idr, recall, id_switches`` of each
    role in the truth: 'boxer', 'referee') and ``role_confusion_frac`` (see
    :func:`ringcap.eval.tracking.role_metrics`); always ``n_tracks`` and ``detections_per_frame``. The truth should
    hold the persons the tracker is meant to follow (the ones in the ring)."""
    out: dict[str, Any] = {"n_tracks": int(len(np.unique(tracks.track_id))),
                           "detections_per_frame": len(tracks) / max(n_frames, 1)}
    if gt_keypoints is None:
        return out
    gf, gi, gb, roles = _gt_rows(gt_keypoints, tracks.camera)
    m = tracking_metrics(gf, gi, gb, tracks.frame, tracks.track_id, tracks.box, 0.5, fps=fps, num_frames=n_frames,
                         gt_roles=roles)
    out.update({k: m[k] for k in ("idf1", "id_switches_per_min", "id_switches", "mota", "recall", "precision",
                                  "role_confusion_frac", "per_role")})
    return out


def summarize_camera_metrics(per_camera: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per-camera metric dicts -> one camera set's summary: the mean of each numeric key over cameras (NaN-aware),
    ``KEY_worst`` (minimum for scores, maximum for ``*_per_min``, ``id_switches`` and ``role_confusion_frac``),
    ``per_role`` (the same per role, over the cameras whose truth has it) and ``per_camera``."""
    keys = sorted({k for m in per_camera.values() for k, v in m.items() if isinstance(v, (int, float))})
    out: dict[str, Any] = {}
    for key in keys:
        values = np.array([float(m.get(key, np.nan)) for m in per_camera.values()])
        finite = values[np.isfinite(values)]
        out[key] = float(finite.mean()) if len(finite) else float("nan")
        if len(finite):
            worse_is_higher = key.endswith("_per_min") or key in ("id_switches", "role_confusion_frac")
            out[f"{key}_worst"] = float(finite.max() if worse_is_higher else finite.min())
    roles = sorted({r for m in per_camera.values() for r in m.get("per_role", {})})
    if roles:  # each role's metrics summarised alike over the cameras that saw it
        out["per_role"] = {r: {k: v for k, v in summarize_camera_metrics(
            {c: m["per_role"][r] for c, m in per_camera.items() if r in m.get("per_role", {})}).items()
            if k != "per_camera"} for r in roles}
    out["per_camera"] = per_camera
    return out
