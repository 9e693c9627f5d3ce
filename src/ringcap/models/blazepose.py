"""MediaPipe BlazePose (Apache-2.0, Google) run with LiteRT: the person detector and the full-body landmark models
that ship inside PyPI's ``mediapipe==0.10.14`` wheel (``mediapipe/modules/pose_detection/pose_detection.tflite``,
``mediapipe/modules/pose_landmark/pose_landmark_full.tflite``) and npm's ``@mediapipe/pose``
(``pose_landmark_heavy.tflite``, the same contract as ``full``); ``envs/install_models.py`` extracts them into
``.venv/share/ringcap/models/mediapipe/``. Trained by Google on real people: the models ringcap ships for real
footage (the ONNX demo models see only the synthetic ring).

The conventions are MediaPipe's pose graphs' (``pose_detection_cpu.pbtxt``, ``pose_landmark_by_roi_cpu.pbtxt``):

* detector: the frame letterboxed (centred, zero padding) to 224 x 224 RGB, values ``v / 127.5 - 1``; outputs
  ``(1, 2254, 12)`` regressors on SSD anchors (strides 8, 16, 32, 32, 32; two anchors per cell, centres only) and
  ``(1, 2254, 1)`` logits. Per anchor: a face box (cx, cy, w, h) and 4 alignment keypoints (hip centre, a point on
  the full body's circle, shoulder centre, a point on the upper body's circle), in input px / 224 around the anchor.
* the person's region: centred on the hip centre, side 2 x |hip centre - full-body point| x 1.25, turned so the
  hip -> body point direction is up (90 degrees).
* landmark model: that region warped to 256 x 256 RGB, values ``v / 255``; output ``(1, 195)`` = 39 landmarks x
  (x, y, z, visibility, presence) in crop px (33 body landmarks, then 6 auxiliary), visibility a logit; and a pose
  presence score ``(1, 1)``.

This module imports no other ringcap stage (``ringcap.detect`` and ``ringcap.pose2d`` use it).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ringcap.errors import StageError

DETECTOR_INPUT = 224  # px, square
LANDMARK_INPUT = 256  # px, square
N_ANCHORS = 2254
N_BODY_LANDMARKS = 33
ROI_SCALE = 1.25  # the region around the full-body circle (MediaPipe's RectTransformation scale)
# BlazePose's 33 landmarks -> COCO17: nose, eyes (the centres), ears, shoulders, elbows, wrists, hips, knees, ankles
BLAZEPOSE_TO_COCO17 = (0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -60.0, 60.0)))


def ssd_anchor_centres(size: int = DETECTOR_INPUT, strides: tuple[int, ...] = (8, 16, 32, 32, 32)) -> np.ndarray:
    """(2254, 2) anchor centres in [0, 1] of BlazePose's detector (MediaPipe's SsdAnchorsCalculator with
    fixed_anchor_size: layers of one stride are merged, two anchors per layer and cell)."""
    out, layer = [], 0
    while layer < len(strides):
        last = layer
        while last < len(strides) and strides[last] == strides[layer]:
            last += 1
        cells = int(np.ceil(size / strides[layer]))
        y, x = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
        centres = np.stack([(x + 0.5) / cells, (y + 0.5) / cells], axis=-1).reshape(-1, 1, 2)
        out.append(np.repeat(centres, 2 * (last - layer), axis=1).reshape(-1, 2))
        layer = last
    return np.concatenate(out)


ANCHORS = ssd_anchor_centres()


@dataclass(frozen=True)
class PersonRegion:
    """A detected person: score, alignment keypoints (4, 2) frame px, and the landmark model's square region
    (centre (2,) px, side px, rotation rad: the angle the crop turns the person by)."""

    score: float
    keypoints: np.ndarray
    centre: np.ndarray
    side: float
    rotation: float


def region_of(score: float, keypoints: np.ndarray) -> PersonRegion:
    """Alignment keypoints (4, 2) frame px -> the landmark model's region (MediaPipe's AlignmentPointsRects,
    target angle 90 degrees, then the 1.25 scale)."""
    hip, body = keypoints[0], keypoints[1]
    rotation = np.pi / 2 - np.arctan2(-(body[1] - hip[1]), body[0] - hip[0])
    rotation = float((rotation + np.pi) % (2 * np.pi) - np.pi)
    side = float(2.0 * np.linalg.norm(body - hip) * ROI_SCALE)
    return PersonRegion(float(score), keypoints, hip.astype(np.float64), side, rotation)


def region_affine(centre: np.ndarray, side: float, rotation: float, size: int = LANDMARK_INPUT) -> np.ndarray:
    """(2, 3) affine crop px -> frame px of a square region (``cv2.warpAffine`` with WARP_INVERSE_MAP crops it)."""
    c, s, k = np.cos(rotation), np.sin(rotation), side / size
    A = np.array([[c * k, -s * k, 0.0], [s * k, c * k, 0.0]])
    A[:, 2] = np.asarray(centre, np.float64) - A[:, :2] @ np.array([size / 2, size / 2])
    return A


def open_interpreter(path: str | os.PathLike[str], role: str, threads: int = 0) -> Any:
    """A LiteRT interpreter on a ``.tflite`` file, tensors allocated (``threads`` 0: LiteRT's default); a bad file
    is a StageError naming it."""
    from ai_edge_litert.interpreter import Interpreter  # LiteRT loads its native library at import

    try:
        interpreter = Interpreter(model_path=os.fspath(path), num_threads=int(threads) if threads > 0 else None)
        interpreter.allocate_tensors()
    except (ValueError, RuntimeError) as exc:
        raise StageError(f"cannot load {role} {os.fspath(path)!r} with LiteRT: {exc}") from exc
    return interpreter


def _signature(interpreter: Any) -> tuple[tuple[int, ...], list[tuple[str, tuple[int, ...]]]]:
    inp = interpreter.get_input_details()[0]
    return (tuple(int(d) for d in inp["shape"]),
            [(o["name"], tuple(int(d) for d in o["shape"])) for o in interpreter.get_output_details()])


def _describe(outputs: list[tuple[str, tuple[int, ...]]]) -> str:
    return ", ".join(f"{name} {shape}" for name, shape in outputs)


class _Model:
    """One LiteRT model with a checked signature: input (1, S, S, 3) float32, outputs found by their shapes."""

    def __init__(self, path: str | os.PathLike[str], role: str, size: int, wanted: dict[str, tuple[int, ...]],
                 layout: str, threads: int) -> None:
        self.path = os.fspath(path)
        self.interpreter = open_interpreter(path, role, threads)
        shape, outputs = _signature(self.interpreter)
        by_shape = {s: i for i, (_, s) in enumerate(outputs)}
        if shape != (1, size, size, 3) or any(s not in by_shape for s in wanted.values()):
            raise StageError(f"{role} {self.path!r} has input {shape} and outputs {_describe(outputs)}: not "
                             f"{layout}")
        details = self.interpreter.get_output_details()
        self._input = self.interpreter.get_input_details()[0]["index"]
        self._outputs = {key: details[by_shape[s]]["index"] for key, s in wanted.items()}

    def run(self, image: np.ndarray) -> dict[str, np.ndarray]:
        """(S, S, 3) float32 -> the wanted outputs (batch axis dropped)."""
        self.interpreter.set_tensor(self._input, np.ascontiguousarray(image[None], dtype=np.float32))
        self.interpreter.invoke()
        return {key: self.interpreter.get_tensor(i)[0].copy() for key, i in self._outputs.items()}


DETECTOR_LAYOUT = ("BlazePose's detector: input (1, 224, 224, 3), outputs (1, 2254, 12) regressors and "
                   "(1, 2254, 1) scores")
LANDMARK_LAYOUT = ("BlazePose's landmark model: input (1, 256, 256, 3), outputs (1, 195) landmarks and (1, 1) "
                   "pose presence")


class BlazePoseDetector:
    """BlazePose's person detector: ``regions(frame_rgb)`` -> the persons' regions, strongest first."""

    def __init__(self, path: str | os.PathLike[str], score_threshold: float = 0.5, nms_iou: float = 0.3,
                 threads: int = 0) -> None:
        self.model = _Model(path, "detector", DETECTOR_INPUT, {"boxes": (1, N_ANCHORS, 12), "scores":
                                                                (1, N_ANCHORS, 1)}, DETECTOR_LAYOUT, threads)
        self.score_threshold, self.nms_iou = score_threshold, nms_iou

    def regions(self, frame_rgb: np.ndarray) -> list[PersonRegion]:
        """(H, W, 3) uint8 RGB -> regions: one detector pass on the whole frame and, for a frame taller or wider
        than 1.2:1 (a portrait camera's people are small in a square letterbox), one on each of three square
        windows along its long side; the same person found twice (hip centres within 0.3 of his body radius)
        is kept once, from the highest score."""
        h, w = frame_rgb.shape[:2]
        windows = [(0, 0, w, h)]
        if max(h, w) > 1.2 * min(h, w):
            s = min(h, w)
            starts = (0, (max(h, w) - s) // 2, max(h, w) - s)
            windows += [(0, y, w, y + s) for y in starts] if h > w else [(x, 0, x + s, h) for x in starts]
        found = []
        for x0, y0, x1, y1 in windows:
            for score, kp in self._detect_window(frame_rgb[y0:y1, x0:x1]):
                found.append((score, kp + np.array([x0, y0], np.float64)))
        found.sort(key=lambda item: -item[0])
        kept: list[tuple[float, np.ndarray]] = []
        for score, kp in found:
            radius = float(np.linalg.norm(kp[1] - kp[0]))
            if all(np.linalg.norm(kp[0] - other[0]) > 0.3 * radius for _, other in kept):
                kept.append((score, kp))
        return [region_of(score, kp) for score, kp in kept]

    def _detect_window(self, image_rgb: np.ndarray) -> list[tuple[float, np.ndarray]]:
        """One letterboxed pass -> (score, alignment keypoints (4, 2) px of ``image_rgb``) after weighted NMS."""
        h, w = image_rgb.shape[:2]
        r = DETECTOR_INPUT / max(h, w)
        nw, nh = max(int(round(w * r)), 1), max(int(round(h * r)), 1)
        px, py = (DETECTOR_INPUT - nw) // 2, (DETECTOR_INPUT - nh) // 2
        boxed = np.zeros((DETECTOR_INPUT, DETECTOR_INPUT, 3), np.float32)
        boxed[py:py + nh, px:px + nw] = cv2.resize(image_rgb, (nw, nh), interpolation=cv2.INTER_AREA)
        out = self.model.run(boxed / 127.5 - 1.0)
        return decode_detections(out["boxes"], out["scores"][:, 0], self.score_threshold, self.nms_iou,
                                 scale=r, pad=(px, py))


def decode_detections(raw: np.ndarray, logits: np.ndarray, score_threshold: float, nms_iou: float, scale: float,
                      pad: tuple[float, float]) -> list[tuple[float, np.ndarray]]:
    """Detector outputs (2254, 12), (2254,) -> [(score, alignment keypoints (4, 2) in the letterboxed image's
    source px)], MediaPipe's weighted NMS on the face boxes (overlapping candidates average their keypoints by
    score). ``scale``/``pad``: source px * scale + pad = input px."""
    scores = _sigmoid(logits)
    keep = np.flatnonzero(scores > score_threshold)
    if not len(keep):
        return []
    r, s = raw[keep].astype(np.float64) / DETECTOR_INPUT, scores[keep]
    centre = r[:, :2] + ANCHORS[keep]
    boxes = np.concatenate([centre - r[:, 2:4] / 2, centre + r[:, 2:4] / 2], axis=1)
    keypoints = r[:, 4:12].reshape(-1, 4, 2) + ANCHORS[keep, None, :]
    area = np.prod(boxes[:, 2:] - boxes[:, :2], axis=1)
    used = np.zeros(len(keep), bool)
    out = []
    for i in np.argsort(-s):
        if used[i]:
            continue
        lo, hi = np.maximum(boxes[i, :2], boxes[:, :2]), np.minimum(boxes[i, 2:], boxes[:, 2:])
        inter = np.prod(np.clip(hi - lo, 0.0, None), axis=1)
        group = ~used & (inter / (area[i] + area - inter + 1e-12) >= nms_iou)
        used |= group
        mean = (keypoints[group] * s[group, None, None]).sum(axis=0) / s[group].sum()
        out.append((float(s[i]), (mean * DETECTOR_INPUT - np.asarray(pad, np.float64)) / scale))
    return out


class BlazePoseLandmarks:
    """BlazePose's full-body landmark model: ``landmarks(crop)`` on a 256 x 256 crop."""

    def __init__(self, path: str | os.PathLike[str], threads: int = 0) -> None:
        self.model = _Model(path, "pose model", LANDMARK_INPUT, {"landmarks": (1, 195), "presence": (1, 1)},
                            LANDMARK_LAYOUT, threads)

    def landmarks(self, crop_rgb01: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(256, 256, 3) float32 RGB in [0, 1] -> landmarks (39, 2) crop px (the 33 body landmarks, then the
        alignment points: 33 hip centre, 34 full-body point, 35, 36 the upper body's), visibility (33,) in
        [0, 1], pose presence in [0, 1]."""
        out = self.model.run(crop_rgb01)
        marks = out["landmarks"].reshape(39, 5)
        return marks[:, :2].astype(np.float64), _sigmoid(marks[:N_BODY_LANDMARKS, 3]), float(out["presence"][0])

    def in_region(self, frame_rgb: np.ndarray, region: PersonRegion) -> tuple[np.ndarray, np.ndarray, float]:
        """Landmarks of a region: the rotated crop, then back to frame px -> (39, 2) px, (33,), presence."""
        A = region_affine(region.centre, region.side, region.rotation)
        crop = cv2.warpAffine(frame_rgb, A, (LANDMARK_INPUT, LANDMARK_INPUT), flags=cv2.WARP_INVERSE_MAP |
                              cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        xy, visibility, presence = self.landmarks(crop.astype(np.float32) / 255.0)
        return xy @ A[:, :2].T + A[:, 2], visibility, presence
