"""The ``pose2d`` stage's door: keypoints for every tracked box of one camera, and their accuracy against truth."""

from __future__ import annotations

import os
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import nullcontext
from typing import Any, Iterable

import numpy as np
import pyarrow as pa
from scipy.optimize import linear_sum_assignment

from ringcap.errors import StageError, VideoError
from ringcap.eval.keypoints2d import pck
from ringcap.eval.tracking import box_iou
from ringcap.io.ground_truth import fixed_list_to_numpy
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.pose2d.estimator import BLAZEPOSE, PoseEstimator, PoseSettings
from ringcap.track.frames import video_frames
from ringcap.track.table import Tracks

FRAMES_PER_BATCH = 8  # frames whose crops go to the model together (with 2 boxers: 16 crops per run)


def pose_camera(video: str | os.PathLike[str], tracks: Tracks, settings: PoseSettings, *, frame_offset: int = 0,
                n_frames: int | None = None, max_bad_frames: int = 10, bout: str | None = None,
                estimator: PoseEstimator | None = None) -> Keypoints2D:
    """Top-down pose of every tracked box of one camera's video -> Keypoints2D (frames on the bout timeline: video
    frame + offset); frames that do not decode keep no rows (see :func:`pose_frames`)."""
    last = int(tracks.frame.max()) + 1 if len(tracks) else 0
    frames = video_frames(video, tracks.camera, min(n_frames or last, last), max_bad_frames)
    try:
        return pose_frames(frames, tracks, settings, frame_offset=frame_offset, estimator=estimator)
    except VideoError as exc:
        raise StageError(str(exc), bout=bout, camera=tracks.camera) from exc


def pose_frames(frames: Iterable[tuple[int, np.ndarray | None]], tracks: Tracks, settings: PoseSettings, *,
                frame_offset: int = 0, overlap: bool = False, estimator: PoseEstimator | None = None
                ) -> Keypoints2D:
    """Top-down pose of every tracked box in ``frames`` ((video frame, (H, W, 3) uint8 BGR or None) in order)
    -> Keypoints2D.

    The normalised crops of ``FRAMES_PER_BATCH`` frames are written in place into one batch buffer (no per-crop
    arrays, no concatenation) and go to the model in one call. ``overlap`` runs the model in a worker thread on one
    batch while this thread crops the next (two buffers, one batch in flight; onnxruntime and OpenCV release the
    GIL): it pays only where onnxruntime's threads leave a core free, and costs where they use every core.
    ``estimator`` reuses an open session of these settings (a new session's first runs are slow).
    """
    estimator = estimator if estimator is not None else PoseEstimator(settings)
    order = np.argsort(tracks.frame, kind="stable")
    frames_sorted = tracks.frame[order]
    wanted = set(int(f) for f in np.unique(tracks.frame))
    parts: list[Keypoints2D] = []
    batches = [_CropBatch(estimator), _CropBatch(estimator)]  # filled / in flight, alternating
    in_flight: list[tuple[Future, np.ndarray]] = []

    def collect() -> None:
        for future, idx in in_flight:
            xy, conf = future.result()
            conf = conf * np.where(tracks.score[idx] > 0, 1.0, settings.hidden_confidence)[:, None].astype(np.float32)
            parts.append(Keypoints2D(tracks.frame[idx] + frame_offset, np.full(len(idx), tracks.camera),
                                     tracks.track_id[idx], xy, conf, tracks.box[idx]))
        in_flight.clear()

    def flush(worker: ThreadPoolExecutor | None) -> None:
        batch = batches[0]
        if batch.frames == 0:
            return
        blob, center, scale, idx = batch.take()
        collect()
        future = worker.submit(estimator.infer, blob, center, scale) if worker else _done(estimator.infer(
            blob, center, scale))
        in_flight.append((future, idx))
        batches.reverse()

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="pose2d") if overlap else nullcontext() as worker:
        for index, image in frames:
            if image is None or index not in wanted:
                continue
            idx = order[np.searchsorted(frames_sorted, index, "left"):
                        np.searchsorted(frames_sorted, index, "right")]
            if estimator.family == BLAZEPOSE:  # per frame: each box's region comes from the frame (no batches)
                in_flight.append((_done(estimator.estimate_boxes(image, tracks.box[idx])), idx))
                collect()
                continue
            batches[0].add(image, tracks.box[idx], idx)
            if batches[0].frames >= FRAMES_PER_BATCH:
                flush(worker)
        flush(worker)
        collect()
    return Keypoints2D.concat(parts).sorted()


class _CropBatch:
    """Normalised crops (N, 3, h, w) of a few frames, written in place into a buffer that grows as needed."""

    def __init__(self, estimator: PoseEstimator) -> None:
        self.estimator = estimator
        self.buffer = np.empty((0, 3, *estimator.input_hw), np.float32)
        self.n = 0
        self.frames = 0
        self.meta: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # centre, scale, row idx per frame

    def add(self, image: np.ndarray, boxes: np.ndarray, idx: np.ndarray) -> None:
        k = len(boxes)
        if self.n + k > len(self.buffer):
            grown = np.empty((max(2 * len(self.buffer), self.n + k, 16), *self.buffer.shape[1:]), np.float32)
            grown[: self.n] = self.buffer[: self.n]
            self.buffer = grown
        _, center, scale = self.estimator.blob_of(image, boxes, out=self.buffer[self.n: self.n + k])
        self.meta.append((center, scale, idx))
        self.n += k
        self.frames += 1

    def take(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """-> blob (a view of the buffer: valid until the next ``add``), centres, scales, row idx; then empty."""
        center, scale, idx = (np.concatenate(p) for p in zip(*self.meta))
        blob = self.buffer[: self.n]
        self.n, self.frames, self.meta = 0, 0, []
        return blob, center, scale, idx


def _done(value: Any) -> Future:
    future: Future = Future()
    future.set_result(value)
    return future


def pose_metrics(kp: Keypoints2D, gt_keypoints: pa.Table | None, camera: str, frame_offset: int = 0
                 ) -> dict[str, Any]:
    """``pck05``, ``pck10`` over visible truth keypoints of persons matched (box IoU >= 0.5, per frame) to a
    detection, ``matched_fraction`` of truth persons with a detection, ``mean_confidence``. A keypoint of
    confidence 0 (a hidden boxer's, see ``PoseSettings.hidden_confidence``) is no prediction: PCK leaves it out."""
    out: dict[str, Any] = {"detections": len(kp),
                           "mean_confidence": float(kp.confidence.mean()) if len(kp) else float("nan")}
    if gt_keypoints is None:
        return out
    cam = gt_keypoints.column("camera").cast(pa.string()).to_numpy(zero_copy_only=False).astype(str)
    t = gt_keypoints.take(pa.array(np.nonzero(cam == camera)[0]))
    if len(t) == 0:
        raise StageError(f"ground truth has no rows for camera {camera!r}")
    g_frame = t.column("frame").to_numpy().astype(np.int64) + frame_offset
    g_xy = np.stack([fixed_list_to_numpy(t.column("x_px"), (17,)), fixed_list_to_numpy(t.column("y_px"), (17,))], -1)
    g_vis = fixed_list_to_numpy(t.column("visible"), (17,)).astype(bool)
    g_box = np.stack([t.column(c).to_numpy(zero_copy_only=False) for c in
                      ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")], axis=1).astype(np.float64)

    pred = np.full(g_xy.shape, np.nan)
    kp_xy = kp.predicted_xy
    has_box = np.isfinite(g_box).all(axis=1)
    for f in np.unique(g_frame[has_box]):
        gi = np.nonzero((g_frame == f) & has_box)[0]
        pi = np.nonzero(kp.frame == f)[0]
        if len(pi) == 0:
            continue
        iou = box_iou(g_box[gi], kp.box[pi])
        rows, cols = linear_sum_assignment(-iou)
        for r, c in zip(rows, cols):
            if iou[r, c] >= 0.5:
                pred[gi[r]] = kp_xy[pi[c]]
    height = g_box[:, 3] - g_box[:, 1]
    evaluable = has_box & g_vis.any(axis=1)
    out["pck05"] = pck(pred[evaluable], g_xy[evaluable], g_vis[evaluable], height[evaluable], 0.05)
    out["pck10"] = pck(pred[evaluable], g_xy[evaluable], g_vis[evaluable], height[evaluable], 0.10)
    out["matched_fraction"] = float(np.isfinite(pred[evaluable]).all(axis=-1).any(axis=-1).mean()) \
        if evaluable.any() else float("nan")
    return out


def reference_metrics(kp: Keypoints2D, reference: Keypoints2D, min_confidence: float = 0.3, min_keypoints: int = 4
                      ) -> dict[str, Any]:
    """The 2D source against another one of the same camera (a bout's imported keypoints, both on the bout
    timeline): a user's cross-check of a new detector and pose model where there is no ground truth.

    A reference person is a row with at least ``min_keypoints`` keypoints of confidence > ``min_confidence``; his
    box is their extent. Per frame the reference boxes are matched one to one (Hungarian on IoU) to the tracked
    boxes -> ``reference_recall50``, the share of reference persons with a box at IoU >= 0.5;
    ``reference_pck10``, the share of their confident keypoints within 0.1 x their box diagonal of the matched
    row's keypoints (a missed person's keypoints count as misses); ``reference_persons``, their count. The
    reference is taken as it is: a person it holds that is not in the video (or a wrong one) lowers both."""
    conf = reference.confidence > min_confidence
    persons = np.flatnonzero(conf.sum(axis=1) >= min_keypoints)
    out: dict[str, Any] = {"reference_persons": int(len(persons))}
    if not len(persons):
        return {**out, "reference_recall50": float("nan"), "reference_pck10": float("nan")}
    xy = np.where(conf[..., None], reference.xy, np.nan)
    ref_box = np.concatenate([np.nanmin(xy, axis=1), np.nanmax(xy, axis=1)], axis=1)  # (N, 4), NaN off persons
    matched = np.zeros(len(reference), bool)
    hits = np.zeros(reference.confidence.shape, bool)
    pred_xy = kp.predicted_xy
    for f in np.unique(reference.frame[persons]):
        ri = persons[reference.frame[persons] == f]
        pi = np.flatnonzero(kp.frame == f)
        if not len(pi):
            continue
        iou = box_iou(ref_box[ri].astype(np.float64), kp.box[pi].astype(np.float64))
        for r, c in zip(*linear_sum_assignment(-iou)):
            if iou[r, c] >= 0.5:
                row = ri[r]
                matched[row] = True
                diagonal = float(np.hypot(*(ref_box[row, 2:] - ref_box[row, :2])))
                dist = np.linalg.norm(pred_xy[pi[c]] - reference.xy[row], axis=-1)
                hits[row] = conf[row] & (dist <= 0.1 * diagonal)  # NaN (no prediction) compares False
    out["reference_recall50"] = float(matched[persons].mean())
    out["reference_pck10"] = float(hits[persons].sum() / conf[persons].sum())
    return out
