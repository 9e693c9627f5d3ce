"""Person detection through onnxruntime with the exports users have: YOLOX, RTMDet (mmdeploy), YOLOv8.

The family (:mod:`ringcap.detect.families`) is read from the graph's outputs (``family: auto``) or named in the
settings; the input size and layout (NCHW or NHWC) from its image input. Every family runs through one path:

* the frame letterboxed to the input ``(H, W)``: resized by ``r = min(H / h, W / w)`` keeping its aspect, placed at
  the top-left (YOLOX, RTMDet) or centred (YOLOv8), the rest filled with 114; channels BGR or RGB, then
  ``(v - mean) / std`` per channel (0..255 scale), each from the settings or else the family's defaults.
* the outputs decoded to candidate boxes in input px and person scores (``person_class``: the class index), those
  above ``score_threshold`` mapped back through the letterbox, clipped to the frame, small ones dropped, then NMS
  (``cv2.dnn.NMSBoxes``; harmless after an export's own NMS, and the same rule for every family).

The shipped demo detector ``models/assets/ringcap_detector.onnx`` is a raw YOLOX export with one stride (8). A
``.tflite`` model (family ``blazepose``, chosen by ``auto`` from the suffix) is MediaPipe BlazePose's detector, run
with LiteRT (:mod:`ringcap.detect.blazepose`); :func:`ringcap.detect.make_detector` builds either.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ringcap.detect.families import (FAMILIES, FAMILY_PREPROCESSING, Preprocessing, dets_candidates, detect_family,
                                     yolov8_candidates, yolox_candidates)
from ringcap.detect.runtime import model_io, open_session
from ringcap.errors import ConfigError, StageError

PAD_VALUE = 114
BLAZEPOSE = "blazepose"


@dataclass(frozen=True)
class DetectorSettings:
    """How to run the person detector. Defaults fit the shipped demo detector; "auto" and empty values take the
    model family's defaults (:data:`ringcap.detect.families.FAMILY_PREPROCESSING`)."""

    model: str = "ringcap_detector.onnx"  # path, or the name of a shipped asset
    # "auto" (from the graph's outputs; a .tflite file: blazepose), "yolox", "rtmdet", "yolov8" or "blazepose"
    family: str = "auto"
    # blazepose: the landmark model whose landmarks' extent is each person's box
    landmark_model: str = "mediapipe/pose_landmark_full.tflite"
    input_hw: tuple[int, int] = (256, 320)  # px, used when the model's input shape is dynamic
    channel_order: str = "auto"  # "auto" (the family's), "bgr" or "rgb"
    mean: tuple[float, ...] = ()  # per channel (in channel_order), 0..255 scale; empty: the family's
    std: tuple[float, ...] = ()
    letterbox_center: bool | None = None  # None: the family's (YOLOX, RTMDet pad right/bottom; YOLOv8 centres)
    decoded: bool = False  # yolox: outputs already in input px (YOLOX decode_in_inference)
    strides: tuple[int, ...] = (8,)  # yolox raw: px per grid cell per pyramid level; official YOLOX: [8, 16, 32]
    person_class: int = 0  # index of the person class (COCO person = 0)
    score_threshold: float = 0.3
    nms_iou: float = 0.65  # high: boxers in a clinch overlap
    min_box_px: float = 8.0  # smaller boxes (frame px) are dropped
    providers: tuple[str, ...] = ("CUDAExecutionProvider", "CPUExecutionProvider")
    threads: int = 0  # onnxruntime intra-op threads; 0 = all cores

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if self.family not in ("auto", *FAMILIES, BLAZEPOSE):
            raise ConfigError(f"detection.family must be auto, {', '.join(FAMILIES)} or {BLAZEPOSE}; got "
                              f"{self.family!r}")
        if self.channel_order not in ("auto", "bgr", "rgb"):
            raise ConfigError(f"detection.channel_order must be 'auto', 'bgr' or 'rgb', got {self.channel_order!r}")
        if len(self.mean) != len(self.std) or len(self.mean) not in (0, 3):
            raise ConfigError("detection.mean and detection.std must both be empty or have 3 values")
        if any(s <= 0 for s in self.std):
            raise ConfigError(f"detection.std must be positive, got {list(self.std)}")
        if not 0 <= self.score_threshold <= 1 or not 0 < self.nms_iou <= 1:
            raise ConfigError("detection.score_threshold must lie in [0, 1] and nms_iou in (0, 1]")
        if not self.decoded and not self.strides:
            raise ConfigError("detection.strides must list the pyramid strides when outputs are not decoded")
        if self.person_class < 0:
            raise ConfigError(f"detection.person_class must be >= 0, got {self.person_class}")

    @property
    def is_blazepose(self) -> bool:
        """The model is MediaPipe BlazePose's detector (named, or ``auto`` and a ``.tflite`` file)."""
        return self.family == BLAZEPOSE or (self.family == "auto" and self.model.lower().endswith(".tflite"))

    def preprocessing(self, family: str) -> Preprocessing:
        """The input conventions for ``family``: these settings where given, else the family's defaults."""
        base = FAMILY_PREPROCESSING[family]
        return Preprocessing(base.channel_order if self.channel_order == "auto" else self.channel_order,
                             self.mean if self.mean else base.mean, self.std if self.std else base.std,
                             base.letterbox_center if self.letterbox_center is None else self.letterbox_center)


def letterbox(image: np.ndarray, input_hw: tuple[int, int], center: bool = False
              ) -> tuple[np.ndarray, float, tuple[float, float]]:
    """(h, w, 3) uint8 -> ((H, W, 3) uint8 letterboxed, scale r, (pad_x, pad_y) px): input = frame * r + pad."""
    h, w = image.shape[:2]
    H, W = input_hw
    r = min(H / h, W / w)
    nh, nw = int(round(h * r)), int(round(w * r))
    out = np.full((H, W, 3), PAD_VALUE, dtype=np.uint8)
    px, py = ((W - nw) // 2, (H - nh) // 2) if center else (0, 0)
    out[py:py + nh, px:px + nw] = cv2.resize(image, (nw, nh), interpolation=cv2.INTER_LINEAR)
    return out, r, (float(px), float(py))


def decode_grid(raw: np.ndarray, input_hw: tuple[int, int], strides: tuple[int, ...]) -> np.ndarray:
    """YOLOX raw outputs (N, 5+C) -> the same with (cx, cy, w, h) in input px (``demo_postprocess``)."""
    H, W = input_hw
    grids, scales = [], []
    for s in strides:
        gy, gx = np.meshgrid(np.arange(H // s), np.arange(W // s), indexing="ij")
        grids.append(np.stack([gx, gy], axis=-1).reshape(-1, 2))
        scales.append(np.full((grids[-1].shape[0], 1), s, dtype=np.float32))
    grid, stride = np.concatenate(grids).astype(np.float32), np.concatenate(scales)
    if grid.shape[0] != raw.shape[0]:
        raise StageError(f"detector output has {raw.shape[0]} cells; strides {list(strides)} on a {W}x{H} input "
                         f"give {grid.shape[0]} (set detection.strides or detection.decoded)")
    out = raw.astype(np.float32, copy=True)
    out[:, :2] = (out[:, :2] + grid) * stride
    out[:, 2:4] = np.exp(np.clip(out[:, 2:4], -10.0, 10.0)) * stride
    return out


def finish_boxes(boxes: np.ndarray, scores: np.ndarray, r: float, pad: tuple[float, float],
                 image_wh: tuple[int, int], settings: DetectorSettings) -> tuple[np.ndarray, np.ndarray]:
    """Candidates (N, 4) x0, y0, x1, y1 input px and scores (N,) -> (boxes (M, 4) frame px, scores (M,)): score
    threshold, the letterbox undone, clipped to the frame, small boxes dropped, NMS (sorted by score)."""
    keep = scores >= settings.score_threshold
    boxes, scores = boxes[keep].astype(np.float64), scores[keep]
    if len(boxes) == 0:
        return np.zeros((0, 4), np.float32), np.zeros(0, np.float32)
    w, h = image_wh
    boxes = (boxes - np.array([pad[0], pad[1], pad[0], pad[1]])) / r
    boxes = np.clip(boxes, 0, [w, h, w, h])
    big = ((boxes[:, 2] - boxes[:, 0]) >= settings.min_box_px) & ((boxes[:, 3] - boxes[:, 1]) >= settings.min_box_px)
    boxes, scores = boxes[big], scores[big]
    xywh = np.concatenate([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]], axis=1)
    kept = cv2.dnn.NMSBoxes(xywh.tolist(), scores.tolist(), settings.score_threshold, settings.nms_iou)
    idx = np.asarray(kept, dtype=np.int64).reshape(-1)
    return boxes[idx].astype(np.float32), scores[idx].astype(np.float32)


def postprocess(pred: np.ndarray, r: float, pad: tuple[float, float], image_wh: tuple[int, int],
                settings: DetectorSettings) -> tuple[np.ndarray, np.ndarray]:
    """Decoded YOLOX rows (N, 5+C) in input px -> (boxes (M, 4) frame px x0, y0, x1, y1; scores (M,)), after NMS."""
    boxes, scores = yolox_candidates(pred, settings.person_class)
    return finish_boxes(boxes, scores, r, pad, image_wh, settings)


class Detector:
    """An ONNX person detector of a known family. ``detect(frame)``: (h, w, 3) uint8 BGR -> boxes (M, 4) px,
    scores (M,). ``family``, ``io`` and ``prep`` say what was read from the graph and which conventions apply."""

    def __init__(self, settings: DetectorSettings) -> None:
        settings.validate()
        self.settings = settings
        self.session = open_session(settings.model, settings.providers, settings.threads)
        self.io = model_io(self.session, settings.model, "detector")
        self.input_name = self.io.input_name
        self.input_hw = self.io.input_hw(settings.input_hw)
        self.family = detect_family(self.io, settings.family)
        self.prep = settings.preprocessing(self.family)
        self._mean = np.asarray(self.prep.mean, np.float32)
        self._inv_std = 1.0 / np.asarray(self.prep.std, np.float32) if self.prep.std else None
        if self.family == "yolox" and not settings.decoded:
            self._check_strides()

    def _check_strides(self) -> None:
        """A raw YOLOX export with a static anchor count must match the strides on its input (load-time error)."""
        n = self.io.outputs[0][1][1]
        H, W = self.input_hw
        cells = sum((H // s) * (W // s) for s in self.settings.strides)
        if isinstance(n, int) and n != cells:
            fitting = [list(s) for s in ((8, 16, 32), (8, 16, 32, 64), (8,), (16,), (32,))
                       if sum((H // t) * (W // t) for t in s) == n]
            hint = f"strides {fitting[0]} fit" if fitting else "no standard strides fit; is it decoded?"
            strides = list(self.settings.strides)
            raise StageError(f"detector {self.settings.model!r} has {n} anchor cells; strides {strides} on its "
                             f"{W}x{H} input give {cells} ({hint}; set tracking.detector.strides or decoded)")

    def preprocess(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, float, tuple[float, float]]:
        """(h, w, 3) uint8 BGR -> ((1, 3, H, W) float32 blob (NCHW), r, pad)."""
        boxed, r, pad = letterbox(frame_bgr, self.input_hw, self.prep.letterbox_center)
        if self.prep.channel_order == "rgb":
            boxed = boxed[..., ::-1]
        blob: np.ndarray = boxed.astype(np.float32)
        if self._inv_std is not None:
            blob = (blob - self._mean) * self._inv_std
        return np.ascontiguousarray(blob.transpose(2, 0, 1)[None]), r, pad

    def candidates(self, outputs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The session's outputs -> candidate boxes (N, 4) x0, y0, x1, y1 input px, person scores (N,)."""
        pc = self.settings.person_class
        if self.family == "rtmdet":
            names = [name for name, _ in self.io.outputs]
            d, lab = (names.index("dets"), names.index("labels")) if "dets" in names and "labels" in names else \
                ((0, 1) if outputs[0].ndim == 3 else (1, 0))
            dets, labels = outputs[d], outputs[lab]
            if dets.ndim != 3 or dets.shape[0] != 1 or dets.shape[2] != 5 or labels.shape != dets.shape[:2]:
                raise StageError(f"detector {self.settings.model!r} returned dets {dets.shape}, labels "
                                 f"{labels.shape}; expected (1, N, 5) and (1, N)")
            return dets_candidates(dets[0], labels[0], pc)
        raw = outputs[0]
        if raw.ndim != 3 or raw.shape[0] != 1:
            raise StageError(f"detector {self.settings.model!r} returned shape {raw.shape}, expected (1, N, 5+C) "
                             "or (1, 4+C, N) with batch 1")
        if self.family == "yolov8":
            return yolov8_candidates(raw[0], pc)
        if raw.shape[2] < 5:
            raise StageError(f"detector {self.settings.model!r} returned shape {raw.shape}, expected (1, N, 5+C)")
        pred = raw[0] if self.settings.decoded else decode_grid(raw[0], self.input_hw, self.settings.strides)
        return yolox_candidates(pred, pc)

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        blob, r, pad = self.preprocess(frame_bgr)
        outputs = self.session.run(None, {self.input_name: self.io.to_input(blob)})
        boxes, scores = self.candidates(outputs)
        return finish_boxes(boxes, scores, r, pad, (frame_bgr.shape[1], frame_bgr.shape[0]), self.settings)

