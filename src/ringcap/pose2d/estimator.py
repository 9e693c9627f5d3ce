"""Top-down 2D pose with the ViTPose ONNX contract, batched across persons, cameras and frames.

Contract: input ``(B, 3, 256, 192)`` float32 (h x w; read from the model when static), RGB, ImageNet mean/std,
the crop an mmpose ``TopDownAffine`` of the box padded by 1.25 at the input's aspect ratio; output
``(B, 17, 64, 48)`` COCO17 heatmaps (any stride: the map size is read from the output). Keypoints are decoded with
DARK (or the quarter-pixel shift), optionally averaged with the flipped crop's maps, and mapped back to frame px.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.detect.runtime import input_hw, open_session
from ringcap.errors import ConfigError, StageError
from ringcap.joints import COCO17_FLIP
from ringcap.pose2d.crop import (box_center_scale, crop_affines, heatmap_to_frame, normalize_crops, normalized_crops,
                                 warp_crops)
from ringcap.pose2d.decode import decode_heatmaps, flip_back


@dataclass(frozen=True)
class PoseSettings:
    """How to run the top-down pose model. Defaults fit the shipped demo model."""

    model: str = "ringcap_pose.onnx"  # path, or the name of a shipped asset
    input_hw: tuple[int, int] = (256, 192)  # px, used when the model's input shape is dynamic
    padding: float = 1.25  # box enlargement before the crop
    decode: str = "dark"  # "dark", "quarter" or "argmax"
    blur_kernel: int = 11  # DARK's Gaussian, heatmap px (odd)
    flip_test: bool = False  # average with the horizontally flipped crop (2x cost)
    flip_shift: bool = True  # shift flipped maps 1 px (non-UDP models such as ViTPose's classic head)
    batch_size: int = 32  # crops per InferenceSession.run
    providers: tuple[str, ...] = ("CUDAExecutionProvider", "CPUExecutionProvider")
    threads: int = 0  # onnxruntime intra-op threads; 0 = all cores
    # Keypoint confidences of a hidden boxer's box (tracks score 0: carried or interpolated, no detection) are scaled
    # by this: his crop shows mostly the boxer in front of him, whose joints the model then reports.
    hidden_confidence: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if self.decode not in ("dark", "quarter", "argmax"):
            raise ConfigError(f"pose2d.decode must be dark, quarter or argmax, got {self.decode!r}")
        if self.blur_kernel % 2 == 0 or self.blur_kernel < 1:
            raise ConfigError(f"pose2d.blur_kernel must be an odd positive number, got {self.blur_kernel}")
        if self.batch_size < 1 or self.padding <= 0:
            raise ConfigError("pose2d.batch_size must be >= 1 and padding > 0")
        if not 0 <= self.hidden_confidence <= 1:
            raise ConfigError(f"pose2d.hidden_confidence must lie in [0, 1], got {self.hidden_confidence}")


class PoseEstimator:
    """``estimate(crops, center, scale)`` on uint8 crops from ``crops_of(frame, boxes)``, or ``infer(blob, center,
    scale)`` on the normalised crops of ``blob_of(frame, boxes)`` (the stage's path: crop and normalisation fused)."""

    def __init__(self, settings: PoseSettings) -> None:
        settings.validate()
        self.settings = settings
        self.session = open_session(settings.model, settings.providers, settings.threads)
        self.input_name = self.session.get_inputs()[0].name
        self.input_hw = input_hw(self.session, settings.input_hw)
        self._fixed_batch = self.session.get_inputs()[0].shape[0]
        if not isinstance(self._fixed_batch, int):
            self._fixed_batch = None

    def crops_of(self, frame_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, W, 3) uint8, (N, 4) px -> crops (N, h, w, 3) uint8 BGR, centres (N, 2) px, scales (N, 2) px."""
        center, scale = box_center_scale(boxes, self.input_hw, self.settings.padding)
        return warp_crops(frame_bgr, crop_affines(center, scale, self.input_hw), self.input_hw), center, scale

    def blob_of(self, frame_bgr: np.ndarray, boxes: np.ndarray, out: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, W, 3) uint8, (N, 4) px -> normalised crops (N, 3, h, w) float32 (written into ``out`` when given),
        centres (N, 2) px, scales (N, 2) px."""
        center, scale = box_center_scale(boxes, self.input_hw, self.settings.padding)
        blob = normalized_crops(frame_bgr, crop_affines(center, scale, self.input_hw), self.input_hw, out)
        return blob, center, scale

    def run(self, blob: np.ndarray) -> np.ndarray:
        """(B, 3, h, w) float32 -> (B, 17, hh, ww) heatmaps, in chunks of ``batch_size`` (or the model's batch)."""
        step = self._fixed_batch or self.settings.batch_size
        outs = []
        for i in range(0, len(blob), step):
            chunk = blob[i:i + step]
            n = len(chunk)
            if self._fixed_batch and n < step:  # a static-batch export: pad the last chunk
                chunk = np.concatenate([chunk, np.zeros((step - n,) + chunk.shape[1:], chunk.dtype)])
            out = self.session.run(None, {self.input_name: chunk})[0][:n]
            if out.ndim != 4 or out.shape[1] != 17:
                raise StageError(f"pose model {self.settings.model!r} returned shape {out.shape}, "
                                 "expected (B, 17, h, w) COCO17 heatmaps")
            outs.append(out)
        if len(outs) == 1:
            return outs[0]  # one chunk (the stage's usual batch): no 3 MB copy
        return np.concatenate(outs) if outs else np.zeros((0, 17) + tuple(s // 4 for s in self.input_hw),
                                                            np.float32)

    def estimate(self, crops_bgr: np.ndarray, center: np.ndarray, scale: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Crops (N, h, w, 3) uint8 BGR with their centres/scales (N, 2) px -> keypoints (N, 17, 2) frame px,
        scores (N, 17) in [0, 1]."""
        if len(crops_bgr) == 0:
            return np.zeros((0, 17, 2), np.float32), np.zeros((0, 17), np.float32)
        return self.infer(normalize_crops(crops_bgr), center, scale)

    def infer(self, blob: np.ndarray, center: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised crops (N, 3, h, w) float32 (:func:`~ringcap.pose2d.crop.normalize_crops`) -> keypoints
        (N, 17, 2) frame px, scores (N, 17): the model run and the decoding, without the Python-heavy crop work (so
        that it can overlap the next batch's preparation in another thread: onnxruntime releases the GIL)."""
        if len(blob) == 0:
            return np.zeros((0, 17, 2), np.float32), np.zeros((0, 17), np.float32)
        heat = self.run(blob)
        if self.settings.flip_test:
            flipped = self.run(np.ascontiguousarray(blob[..., ::-1]))
            heat = 0.5 * (heat + flip_back(flipped, COCO17_FLIP, self.settings.flip_shift))
        locs, scores = decode_heatmaps(heat, self.settings.decode, self.settings.blur_kernel)
        xy = heatmap_to_frame(locs, center, scale, heat.shape[2:])
        return xy.astype(np.float32), scores.astype(np.float32)
