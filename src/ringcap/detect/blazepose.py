"""Person boxes from MediaPipe BlazePose (:mod:`ringcap.models.blazepose`): its detector finds each person's
region, its landmark model places the 33 body landmarks there, and the box is their extent (the detector's own box
is the face's). The landmark model runs again on the tracked boxes in the pose stage."""

from __future__ import annotations

import numpy as np

from ringcap.detect.detector import DetectorSettings, finish_boxes
from ringcap.models import resolve_model_path
from ringcap.models.blazepose import N_BODY_LANDMARKS, BlazePoseDetector, BlazePoseLandmarks


class BlazePoseBoxes:
    """``detect(frame_bgr)`` -> boxes (M, 4) px x0, y0, x1, y1 and scores (M,) (detector score x pose presence),
    the interface of :class:`ringcap.detect.detector.Detector`. ``settings``: a
    :class:`~ringcap.detect.detector.DetectorSettings` (model, landmark_model, score_threshold, nms_iou,
    min_box_px, threads)."""

    family = "blazepose"

    def __init__(self, settings: DetectorSettings) -> None:
        self.settings = settings
        self.detector = BlazePoseDetector(resolve_model_path(settings.model), settings.score_threshold,
                                          threads=settings.threads)
        self.landmarks = BlazePoseLandmarks(resolve_model_path(settings.landmark_model), threads=settings.threads)

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rgb = np.ascontiguousarray(frame_bgr[..., ::-1])
        boxes, scores = [], []
        for region in self.detector.regions(rgb):
            marks, _, presence = self.landmarks.in_region(rgb, region)
            xy = marks[:N_BODY_LANDMARKS]
            boxes.append(np.concatenate([xy.min(axis=0), xy.max(axis=0)]))
            scores.append(region.score * presence)
        # the ONNX families' last step: threshold, clipped to the frame, small boxes dropped, NMS (frame px already)
        return finish_boxes(np.asarray(boxes).reshape(-1, 4), np.asarray(scores), 1.0, (0.0, 0.0),
                            (rgb.shape[1], rgb.shape[0]), self.settings)
