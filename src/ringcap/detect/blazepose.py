"""Person boxes from MediaPipe BlazePose (:mod:`ringcap.models.blazepose`): its detector finds each person's
region, its landmark model places the 33 body landmarks there, and the box is their extent (the detector's own box
is the face's). The landmark model runs again on the tracked boxes in the pose stage."""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from ringcap.models import resolve_model_path
from ringcap.models.blazepose import N_BODY_LANDMARKS, BlazePoseDetector, BlazePoseLandmarks

if TYPE_CHECKING:  # detector.py builds this class, so it cannot be imported from here at run time
    from ringcap.detect.detector import DetectorSettings


class BlazePoseBoxes:
    """``detect(frame_bgr)`` -> boxes (M, 4) px x0, y0, x1, y1 and scores (M,) (detector score x pose presence),
    the interface of :class:`ringcap.detect.detector.Detector`. ``settings``: a
    :class:`~ringcap.detect.detector.DetectorSettings` (model, landmark_model, score_threshold, nms_iou,
    min_box_px, threads)."""

    family = "blazepose"

    def __init__(self, settings: DetectorSettings) -> None:
        self.settings = settings
        self.detector = BlazePoseDetector(resolve_model_path(settings.model), threads=settings.threads)
        self.landmarks = BlazePoseLandmarks(resolve_model_path(settings.landmark_model), threads=settings.threads)

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rgb = np.ascontiguousarray(frame_bgr[..., ::-1])
        h, w = rgb.shape[:2]
        boxes, scores = [], []
        for region in self.detector.regions(rgb):
            marks, _, presence = self.landmarks.in_region(rgb, region)
            xy = marks[:N_BODY_LANDMARKS]
            box = np.clip(np.concatenate([xy.min(axis=0), xy.max(axis=0)]), 0, [w, h, w, h])
            score = region.score * presence
            small = min(box[2] - box[0], box[3] - box[1]) < self.settings.min_box_px
            if score >= self.settings.score_threshold and not small:
                boxes.append(box)
                scores.append(score)
        if not boxes:
            return np.zeros((0, 4), np.float32), np.zeros(0, np.float32)
        b, s = np.asarray(boxes), np.asarray(scores)
        xywh = np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], axis=1)
        kept = np.asarray(cv2.dnn.NMSBoxes(xywh.tolist(), s.tolist(), self.settings.score_threshold,
                                           self.settings.nms_iou), dtype=np.int64).reshape(-1)
        return b[kept].astype(np.float32), s[kept].astype(np.float32)
