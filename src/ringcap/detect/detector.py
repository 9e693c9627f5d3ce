"""Person detection through onnxruntime with the contract of an exported YOLOX detector.

Contract (what an official YOLOX ``export_onnx.py`` model expects and returns, and what the shipped demo detector
``models/assets/ringcap_detector.onnx`` follows too):

* input ``(1, 3, H, W)`` float32, the frame letterboxed: resized by ``r = min(H / h, W / w)`` keeping its aspect,
  placed at the top-left (YOLOX) or centred (``letterbox_center``), the rest filled with 114; channels BGR (YOLOX
  reads frames with OpenCV) or RGB; pixel values 0..255 unless ``mean``/``std`` are given.
* output ``(1, N, 5 + C)``: per anchor cell ``(cx, cy, w, h, objectness, class scores...)``, scores already
  sigmoid-ed. With ``decoded=False`` (YOLOX's default export) ``cx, cy`` are offsets in grid cells and ``w, h`` log
  sizes over the cells of the ``strides`` pyramid (N = sum of (H/s)(W/s)); with ``decoded=True`` they are input px.
* score = objectness x class score of ``person_class``; boxes above ``score_threshold`` go through NMS
  (``cv2.dnn.NMSBoxes``), are mapped back through the letterbox and clipped to the frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ringcap.detect.runtime import input_hw, open_session
from ringcap.errors import ConfigError, StageError

PAD_VALUE = 114


@dataclass(frozen=True)
class DetectorSettings:
    """How to run the person detector. Defaults fit the shipped demo detector."""

    model: str = "ringcap_detector.onnx"  # path, or the name of a shipped asset
    input_hw: tuple[int, int] = (256, 320)  # px, used when the model's input shape is dynamic
    channel_order: str = "bgr"  # "bgr" (YOLOX) or "rgb"
    mean: tuple[float, ...] = ()  # per channel (in channel_order), 0..255 scale; empty: none
    std: tuple[float, ...] = ()
    letterbox_center: bool = False  # YOLOX pads right/bottom only
    decoded: bool = False  # outputs already in input px (YOLOX decode_in_inference)
    strides: tuple[int, ...] = (8,)  # px per grid cell per pyramid level; official YOLOX: [8, 16, 32]
    person_class: int = 0  # index among the C class scores (COCO person = 0)
    score_threshold: float = 0.3
    nms_iou: float = 0.65  # high: boxers in a clinch overlap
    min_box_px: float = 8.0  # smaller boxes (frame px) are dropped
    providers: tuple[str, ...] = ("CUDAExecutionProvider", "CPUExecutionProvider")
    threads: int = 0  # onnxruntime intra-op threads; 0 = all cores

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if self.channel_order not in ("bgr", "rgb"):
            raise ConfigError(f"detection.channel_order must be 'bgr' or 'rgb', got {self.channel_order!r}")
        if len(self.mean) != len(self.std) or len(self.mean) not in (0, 3):
            raise ConfigError("detection.mean and detection.std must both be empty or have 3 values")
        if not 0 <= self.score_threshold <= 1 or not 0 < self.nms_iou <= 1:
            raise ConfigError("detection.score_threshold must lie in [0, 1] and nms_iou in (0, 1]")
        if not self.decoded and not self.strides:
            raise ConfigError("detection.strides must list the pyramid strides when outputs are not decoded")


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


def postprocess(pred: np.ndarray, r: float, pad: tuple[float, float], image_wh: tuple[int, int],
                settings: DetectorSettings) -> tuple[np.ndarray, np.ndarray]:
    """Decoded (N, 5+C) in input px -> (boxes (M, 4) frame px x0, y0, x1, y1; scores (M,)), after NMS."""
    if pred.shape[1] < 5 + settings.person_class + 1 and pred.shape[1] != 5:
        raise StageError(f"detector output has {pred.shape[1]} columns, too few for class {settings.person_class}")
    cls = pred[:, 5 + settings.person_class] if pred.shape[1] > 5 else 1.0
    scores = pred[:, 4] * cls
    keep = scores >= settings.score_threshold
    pred, scores = pred[keep], scores[keep]
    if len(pred) == 0:
        return np.zeros((0, 4), np.float32), np.zeros(0, np.float32)
    cx, cy, bw, bh = ((pred[:, i] - (pad[i % 2] if i < 2 else 0.0)) / r for i in range(4))
    w, h = image_wh
    boxes = np.stack([np.clip(cx - bw / 2, 0, w), np.clip(cy - bh / 2, 0, h),
                      np.clip(cx + bw / 2, 0, w), np.clip(cy + bh / 2, 0, h)], axis=1)
    big = ((boxes[:, 2] - boxes[:, 0]) >= settings.min_box_px) & ((boxes[:, 3] - boxes[:, 1]) >= settings.min_box_px)
    boxes, scores = boxes[big], scores[big]
    xywh = np.concatenate([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]], axis=1)
    kept = cv2.dnn.NMSBoxes(xywh.tolist(), scores.tolist(), settings.score_threshold, settings.nms_iou)
    idx = np.asarray(kept, dtype=np.int64).reshape(-1)
    return boxes[idx].astype(np.float32), scores[idx].astype(np.float32)


class Detector:
    """A YOLOX-contract ONNX person detector. ``detect(frame)``: (h, w, 3) uint8 BGR -> boxes (M, 4) px, scores."""

    def __init__(self, settings: DetectorSettings) -> None:
        settings.validate()
        self.settings = settings
        self.session = open_session(settings.model, settings.providers, settings.threads)
        self.input_name = self.session.get_inputs()[0].name
        self.input_hw = input_hw(self.session, settings.input_hw)

    def preprocess(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, float, tuple[float, float]]:
        """(h, w, 3) uint8 BGR -> ((1, 3, H, W) float32 blob, r, pad)."""
        boxed, r, pad = letterbox(frame_bgr, self.input_hw, self.settings.letterbox_center)
        if self.settings.channel_order == "rgb":
            boxed = boxed[..., ::-1]
        blob: np.ndarray = boxed.astype(np.float32)
        if self.settings.mean:
            blob = (blob - np.asarray(self.settings.mean, np.float32)) / np.asarray(self.settings.std, np.float32)
        return np.ascontiguousarray(blob.transpose(2, 0, 1)[None]), r, pad

    def detect(self, frame_bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        blob, r, pad = self.preprocess(frame_bgr)
        raw = self.session.run(None, {self.input_name: blob})[0]
        if raw.ndim != 3 or raw.shape[0] != 1 or raw.shape[2] < 5:
            raise StageError(f"detector {self.settings.model!r} returned shape {raw.shape}, expected (1, N, 5+C)")
        pred = raw[0] if self.settings.decoded else decode_grid(raw[0], self.input_hw, self.settings.strides)
        return postprocess(pred, r, pad, (frame_bgr.shape[1], frame_bgr.shape[0]), self.settings)
