"""Top-down 2D pose through onnxruntime with the exports users have, batched across persons, cameras and frames.

Contract shared by both families (:mod:`ringcap.pose2d.families`): the crop an mmpose ``TopDownAffine`` of the box
padded by 1.25 at the input's aspect ratio, input ``(B, 3, H, W)`` or ``(B, H, W, 3)`` float32 (size and layout
read from the model when static; ViTPose / RTMPose body models take 256 x 192, h x w), channels RGB with ImageNet
mean/std (mmpose's and RTMPose's; both from the settings). Outputs: ``heatmap`` ``(B, K, h, w)`` decoded with
DARK (or the quarter-pixel shift), or ``simcc`` ``simcc_x``/``simcc_y`` decoded by their argmax over
``simcc_split_ratio`` bins per input px (RTMPose); the first 17 (COCO) keypoints are kept, optionally averaged with
the flipped crop's, and mapped back to frame px.

A ``.tflite`` model (family ``blazepose``) is MediaPipe BlazePose's full-body landmark model, run with LiteRT per
frame (:meth:`PoseEstimator.estimate_boxes`): each box's region found by BlazePose's detector (``region_model``) and
turned upright, its 33 landmarks regressed in crop px give the COCO17 keypoints, each scored by its visibility
times the crop's pose presence (``config/models/blazepose.yaml``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.detect.runtime import model_io, open_session
from ringcap.errors import ConfigError, StageError
from ringcap.joints import COCO17_FLIP
from ringcap.models import resolve_model_path
from ringcap.models.blazepose import (BLAZEPOSE_TO_COCO17, LANDMARK_INPUT, N_BODY_LANDMARKS, BlazePoseDetector,
                                      BlazePoseLandmarks, PersonRegion, region_of)
from ringcap.pose2d.crop import (box_center_scale, crop_affines, heatmap_to_frame, normalization_tables,
                                 normalize_crops, normalized_crops, warp_crops)
from ringcap.pose2d.decode import decode_heatmaps, flip_back
from ringcap.pose2d.families import POSE_FAMILIES, pose_family, simcc_outputs
from ringcap.pose2d.simcc import decode_simcc, flip_back_simcc

N_KEYPOINTS = 17
BLAZEPOSE = "blazepose"
BLAZEPOSE_NORMALISATION = ((0.0, 0.0, 0.0), (255.0, 255.0, 255.0))  # mean, std: RGB values / 255


@dataclass(frozen=True)
class PoseSettings:
    """How to run the top-down pose model. Defaults fit the shipped demo model (and ViTPose / RTMPose exports)."""

    model: str = "ringcap_pose.onnx"  # path, or the name of a shipped asset
    # "auto" (from the graph's outputs; a .tflite file: blazepose), "heatmap", "simcc" or "blazepose"
    family: str = "auto"
    # blazepose: BlazePose's detector, which turns each box's neighbourhood into the landmark model's upright region
    region_model: str = "mediapipe/pose_detection.tflite"
    # blazepose: landmark passes per box. Pass 1 crops the detector's region; each further pass crops the region of
    # the previous landmarks' own alignment points (hip centre, full-body point), as MediaPipe's video mode crops
    # each frame from the last frame's landmarks (pose_landmarks_to_roi).
    landmark_passes: int = 3
    input_hw: tuple[int, int] = (256, 192)  # px, used when the model's input shape is dynamic
    padding: float = 1.25  # box enlargement before the crop
    channel_order: str = "rgb"  # channel order the model reads ("rgb": mmpose, RTMPose; "bgr")
    mean: tuple[float, ...] = (123.675, 116.28, 103.53)  # per channel in channel_order, 0..255 scale
    std: tuple[float, ...] = (58.395, 57.12, 57.375)
    decode: str = "dark"  # heatmap: "dark", "quarter" or "argmax"
    blur_kernel: int = 11  # DARK's Gaussian, heatmap px (odd)
    simcc_split_ratio: float = 2.0  # simcc: bins per input px
    simcc_score: str = "min"  # simcc: keypoint score from the x and y maxima, "min" (mmpose, rtmlib) or "mean"
    flip_test: bool = False  # average with the horizontally flipped crop (2x cost)
    flip_shift: bool = True  # heatmap: shift flipped maps 1 px (non-UDP models such as ViTPose's classic head)
    batch_size: int = 32  # crops per InferenceSession.run
    providers: tuple[str, ...] = ("CUDAExecutionProvider", "CPUExecutionProvider")
    threads: int = 0  # onnxruntime intra-op threads; 0 = all cores
    # Keypoint confidences of a hidden boxer's box (tracks score 0: carried or interpolated, no detection) are scaled
    # by this: his crop shows mostly the boxer in front of him, whose joints the model then reports.
    hidden_confidence: float = 0.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        if self.family not in ("auto", *POSE_FAMILIES, BLAZEPOSE):
            raise ConfigError(f"pose2d.family must be auto, heatmap, simcc or blazepose, got {self.family!r}")
        if self.decode not in ("dark", "quarter", "argmax"):
            raise ConfigError(f"pose2d.decode must be dark, quarter or argmax, got {self.decode!r}")
        if self.blur_kernel % 2 == 0 or self.blur_kernel < 1:
            raise ConfigError(f"pose2d.blur_kernel must be an odd positive number, got {self.blur_kernel}")
        if self.batch_size < 1 or self.padding <= 0:
            raise ConfigError("pose2d.batch_size must be >= 1 and padding > 0")
        if not 1 <= self.landmark_passes <= 4:
            raise ConfigError(f"pose2d.landmark_passes must be 1..4, got {self.landmark_passes}")
        if not 0 <= self.hidden_confidence <= 1:
            raise ConfigError(f"pose2d.hidden_confidence must lie in [0, 1], got {self.hidden_confidence}")
        if self.channel_order not in ("rgb", "bgr"):
            raise ConfigError(f"pose2d.channel_order must be 'rgb' or 'bgr', got {self.channel_order!r}")
        if len(self.mean) != 3 or len(self.std) != 3 or any(s <= 0 for s in self.std):
            raise ConfigError("pose2d.mean and pose2d.std must have 3 values each, std positive")
        if self.simcc_split_ratio <= 0 or self.simcc_score not in ("min", "mean"):
            raise ConfigError("pose2d.simcc_split_ratio must be > 0 and simcc_score 'min' or 'mean'")

    @property
    def is_blazepose(self) -> bool:
        """The model is MediaPipe BlazePose's landmark model (named, or ``auto`` and a ``.tflite`` file)."""
        return self.family == BLAZEPOSE or (self.family == "auto" and self.model.lower().endswith(".tflite"))

    def check_blazepose(self) -> None:
        """BlazePose reads 256 x 256 RGB crops in [0, 1]: other input settings are a ConfigError saying what to set."""
        mean, std = BLAZEPOSE_NORMALISATION
        if (self.channel_order != "rgb" or tuple(self.mean) != mean or tuple(self.std) != std
                or tuple(self.input_hw) != (LANDMARK_INPUT, LANDMARK_INPUT)):
            raise ConfigError(f"pose2d.model {self.model!r} is BlazePose's landmark model: set pose2d.input_hw "
                              f"[256, 256], channel_order rgb, mean [0, 0, 0], std [255, 255, 255] "
                              f"(config/models/blazepose.yaml); got input_hw {list(self.input_hw)}, channel_order "
                              f"{self.channel_order}, mean {list(self.mean)}, std {list(self.std)}")


class PoseEstimator:
    """``estimate(crops, center, scale)`` on uint8 crops from ``crops_of(frame, boxes)``, or ``infer(blob, center,
    scale)`` on the normalised crops of ``blob_of(frame, boxes)`` (the stage's path: crop and normalisation fused).
    ``family`` and ``io`` say what was read from the graph."""

    def __init__(self, settings: PoseSettings) -> None:
        settings.validate()
        self.settings = settings
        self._tables = normalization_tables(settings.mean, settings.std, settings.channel_order)
        self._fixed_batch: int | None = None
        if settings.is_blazepose:
            settings.check_blazepose()
            self.family, self.input_hw = BLAZEPOSE, (LANDMARK_INPUT, LANDMARK_INPUT)
            self.blazepose = BlazePoseLandmarks(resolve_model_path(settings.model), settings.threads)
            self.region_detector = BlazePoseDetector(resolve_model_path(settings.region_model),
                                                     threads=settings.threads)
            return
        self.session = open_session(settings.model, settings.providers, settings.threads)
        self.io = model_io(self.session, settings.model, "pose model")
        self.input_name = self.io.input_name
        self.input_hw = self.io.input_hw(settings.input_hw)
        self.family = pose_family(self.io, settings.family)
        self._fixed_batch = self.io.fixed_batch
        picked = (simcc_outputs(self.io) or (0, 1)) if self.family == "simcc" else (0,)
        self._outputs = [self.io.outputs[i][0] for i in picked]
        if self.family == "simcc":
            self._check_split_ratio()

    def _check_split_ratio(self) -> None:
        """Static SimCC lengths must be the input size times the split ratio (load-time error naming both)."""
        ix, iy = simcc_outputs(self.io) or (0, 1)
        sx, sy = self.io.outputs[ix][1], self.io.outputs[iy][1]
        H, W = self.input_hw
        r = self.settings.simcc_split_ratio
        for length, size, axis in ((sx[2], W, "x"), (sy[2], H, "y")):
            if isinstance(length, int) and abs(length - size * r) > 0.5:
                raise StageError(f"pose model {self.settings.model!r}: simcc_{axis} has {length} bins for an input "
                                 f"{size} px wide/high, not {size} x simcc_split_ratio {r} (set "
                                 f"pose2d.simcc_split_ratio to {length / size:g})")

    def crops_of(self, frame_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, W, 3) uint8, (N, 4) px -> crops (N, h, w, 3) uint8 BGR, centres (N, 2) px, scales (N, 2) px."""
        center, scale = box_center_scale(boxes, self.input_hw, self.settings.padding)
        return warp_crops(frame_bgr, crop_affines(center, scale, self.input_hw), self.input_hw), center, scale

    def blob_of(self, frame_bgr: np.ndarray, boxes: np.ndarray, out: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, W, 3) uint8, (N, 4) px -> normalised crops (N, 3, h, w) float32 (written into ``out`` when given),
        centres (N, 2) px, scales (N, 2) px."""
        center, scale = box_center_scale(boxes, self.input_hw, self.settings.padding)
        blob = normalized_crops(frame_bgr, crop_affines(center, scale, self.input_hw), self.input_hw, out,
                                self._tables)
        return blob, center, scale

    def run_outputs(self, blob: np.ndarray) -> list[np.ndarray]:
        """(B, 3, h, w) float32 -> the family's outputs for the first 17 keypoints (heatmaps (B, 17, hh, ww), or
        simcc_x (B, 17, Wx) and simcc_y (B, 17, Hy)), in chunks of ``batch_size`` (or the model's batch)."""
        step = self._fixed_batch or self.settings.batch_size
        chunks: list[list[np.ndarray]] = []
        for i in range(0, len(blob), step):
            chunk = blob[i:i + step]
            n = len(chunk)
            if self._fixed_batch and n < step:  # a static-batch export: pad the last chunk
                chunk = np.concatenate([chunk, np.zeros((step - n,) + chunk.shape[1:], chunk.dtype)])
            outs = self.session.run(self._outputs, {self.input_name: self.io.to_input(chunk)})
            chunks.append([self._checked(o, name)[:n, :N_KEYPOINTS] for o, name in zip(outs, self._outputs)])
        if len(chunks) == 1:
            return chunks[0]  # one chunk (the stage's usual batch): no copy
        if chunks:
            return [np.concatenate(parts) for parts in zip(*chunks)]
        if self.family == "simcc":
            r = self.settings.simcc_split_ratio
            return [np.zeros((0, N_KEYPOINTS, int(round(s * r))), np.float32) for s in self.input_hw[::-1]]
        return [np.zeros((0, N_KEYPOINTS) + tuple(s // 4 for s in self.input_hw), np.float32)]

    def _checked(self, out: np.ndarray, name: str) -> np.ndarray:
        rank = 3 if self.family == "simcc" else 4
        if out.ndim != rank or out.shape[1] < N_KEYPOINTS:
            want = "(B, K, bins) SimCC vectors" if rank == 3 else "(B, 17, h, w) COCO17 heatmaps"
            raise StageError(f"pose model {self.settings.model!r} returned {name} of shape {out.shape}, "
                             f"expected {want}")
        return out

    def run(self, blob: np.ndarray) -> np.ndarray:
        """(B, 3, h, w) float32 -> (B, 17, hh, ww) heatmaps (the heatmap family's one output)."""
        if self.family != "heatmap":
            raise StageError(f"pose model {self.settings.model!r} is a {self.family} model, not heatmaps")
        return self.run_outputs(blob)[0]

    def estimate(self, crops_bgr: np.ndarray, center: np.ndarray, scale: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Crops (N, h, w, 3) uint8 BGR with their centres/scales (N, 2) px -> keypoints (N, 17, 2) frame px,
        scores (N, 17) in [0, 1]."""
        if len(crops_bgr) == 0:
            return np.zeros((0, 17, 2), np.float32), np.zeros((0, 17), np.float32)
        return self.infer(normalize_crops(crops_bgr, self._tables), center, scale)

    def infer(self, blob: np.ndarray, center: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised crops (N, 3, h, w) float32 (:func:`~ringcap.pose2d.crop.normalize_crops`) -> keypoints
        (N, 17, 2) frame px, scores (N, 17): the model run and the decoding, without the Python-heavy crop work (so
        that it can overlap the next batch's preparation in another thread: onnxruntime releases the GIL)."""
        if len(blob) == 0:
            return np.zeros((0, 17, 2), np.float32), np.zeros((0, 17), np.float32)
        if self.family == BLAZEPOSE:
            raise StageError(f"pose model {self.settings.model!r} (BlazePose) runs on frames: estimate_boxes")
        outs = self.run_outputs(blob)
        flipped = self.run_outputs(np.ascontiguousarray(blob[..., ::-1])) if self.settings.flip_test else None
        if self.family == "simcc":
            sx, sy = outs
            if flipped is not None:
                fx, fy = flip_back_simcc(flipped[0], flipped[1], COCO17_FLIP)
                sx, sy = 0.5 * (sx + fx), 0.5 * (sy + fy)
            locs, scores = decode_simcc(sx, sy, self.settings.simcc_split_ratio, self.settings.simcc_score)
            xy = heatmap_to_frame(locs, center, scale, self.input_hw)  # input px over the input size
        else:
            heat = outs[0]
            if flipped is not None:
                heat = 0.5 * (heat + flip_back(flipped[0], COCO17_FLIP, self.settings.flip_shift))
            locs, scores = decode_heatmaps(heat, self.settings.decode, self.settings.blur_kernel)
            xy = heatmap_to_frame(locs, center, scale, heat.shape[2:])
        return xy.astype(np.float32), scores.astype(np.float32)

    def estimate_boxes(self, frame_bgr: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """BlazePose on one frame's boxes (N, 4) px -> COCO17 keypoints (N, 17, 2) frame px, scores (N, 17).

        Pass 1 crops each box's :meth:`box_region`; each of the ``landmark_passes`` after it crops again around the
        last pass's alignment points (landmarks 33, 34), as MediaPipe's video mode crops from the last landmarks."""
        rgb = np.ascontiguousarray(frame_bgr[..., ::-1])
        xy = np.full((len(boxes), N_KEYPOINTS, 2), np.nan, np.float32)
        scores = np.zeros((len(boxes), N_KEYPOINTS), np.float32)
        for i, box in enumerate(np.asarray(boxes, np.float64).reshape(-1, 4)):
            marks, visibility, presence = self.blazepose.in_region(rgb, self.box_region(rgb, box))
            for _ in range(self.settings.landmark_passes - 1):
                region = region_of(presence, marks[N_BODY_LANDMARKS:N_BODY_LANDMARKS + 4])
                marks, visibility, presence = self.blazepose.in_region(rgb, region)
            xy[i] = marks[list(BLAZEPOSE_TO_COCO17)]
            scores[i] = visibility[list(BLAZEPOSE_TO_COCO17)] * presence
        return xy, scores

    def box_region(self, rgb: np.ndarray, box: np.ndarray) -> PersonRegion:
        """The landmark model's first region for a box (4,) px of an RGB frame.

        The landmark model needs the person turned upright (a lunging or falling person's unrotated crop is
        misread), so the box's square neighbourhood (long side x ``padding``) goes through BlazePose's detector: its
        region whose hip centre lies in the box, nearest the box's centre, sets the crop's centre, size and
        rotation; without one, the unrotated square around the box."""
        h, w = rgb.shape[:2]
        centre = (box[:2] + box[2:]) / 2
        side = float(max(box[2] - box[0], box[3] - box[1]) * self.settings.padding)
        x0, y0 = (int(max(v, 0)) for v in centre - side / 2)
        x1, y1 = int(min(centre[0] + side / 2, w)), int(min(centre[1] + side / 2, h))
        if x1 - x0 >= 8 and y1 - y0 >= 8:
            inside = [r for r in self.region_detector.regions(rgb[y0:y1, x0:x1])
                      if np.all((r.centre + (x0, y0) >= box[:2]) & (r.centre + (x0, y0) <= box[2:]))]
            if inside:
                best = min(inside, key=lambda r: float(np.linalg.norm(r.centre + (x0, y0) - centre)))
                return region_of(best.score, best.keypoints + np.array([x0, y0], np.float64))
        return PersonRegion(0.0, np.repeat(centre[None], 4, axis=0), centre, side, 0.0)
