"""Training samples from synthetic bouts (``ringcap.synth`` output directories): detector images and pose crops.

Both read the bout's videos (the same lossy mp4 the stages see) and its ``gt_keypoints2d`` table: every rendered
person (boxers, referee, people outside the ring) is a target. Samples are kept as uint8 arrays so that a few
thousand fit in memory; augmentation happens in the training scripts. Detector samples optionally keep each
person's mask (COCO RLE, decoded when drawn) for the background replacement of :mod:`ringcap.training.randomise`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from ringcap.detect.detector import letterbox
from ringcap.io.ground_truth import KIND_KEYPOINTS2D, decode_mask, fixed_list_to_numpy, read_ground_truth
from ringcap.io.video import iter_frames
from ringcap.pose2d.crop import box_center_scale, crop_affines, warp_crops

MIN_MASK_PX = 150  # persons smaller than this in a frame are not training targets (barely visible slivers)
STORE_PADDING = 1.6  # pose crops are stored with more context than the 1.25 used at inference, for augmentation


@dataclass
class DetectorSamples:
    """images (S, H, W, 3) uint8 BGR letterboxed; boxes: S lists of (M, 4) input px; masks: None, or per image
    the RLE of every person's mask in the frame (the slivers too) with the frame's (h, w) and letterbox scale."""

    images: np.ndarray
    boxes: list[np.ndarray]
    masks: list[tuple[list[str], tuple[int, int], float]] | None = None

    def person_masks(self, i: int) -> list[np.ndarray]:
        """Image ``i``'s person masks, (H, W) bool each in input px (letterboxed as the image)."""
        if self.masks is None:
            return []
        rles, (h, w), r = self.masks[i]
        H, W = self.images.shape[1:3]
        out = []
        for rle in rles:
            m = decode_mask(rle, h, w)
            if r != 1.0:
                m = cv2.resize(m.astype(np.uint8), (int(round(w * r)), int(round(h * r))),
                               interpolation=cv2.INTER_NEAREST).astype(bool)
            full = np.zeros((H, W), bool)
            full[:m.shape[0], :m.shape[1]] = m[:H, :W]
            out.append(full)
        return out


@dataclass
class PoseSamples:
    """crops (S, H, W, 3) uint8 BGR at ``STORE_PADDING``; xy (S, 17, 2) crop px; visible (S, 17) bool;
    in_image (S, 17) bool (projects inside the frame)."""

    crops: np.ndarray
    xy: np.ndarray
    visible: np.ndarray
    in_image: np.ndarray


def _bout_rows(bout_dir: Path) -> dict[str, np.ndarray]:
    table = read_ground_truth(bout_dir / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D, roles=None)
    return {
        "frame": table.column("frame").to_numpy(), "camera": table.column("camera").cast("string").to_numpy(
            zero_copy_only=False).astype(str),
        "xy": np.stack([fixed_list_to_numpy(table.column("x_px"), (17,)),
                        fixed_list_to_numpy(table.column("y_px"), (17,))], axis=-1),
        "visible": fixed_list_to_numpy(table.column("visible"), (17,)).astype(bool),
        "box": np.stack([table.column(c).to_numpy(zero_copy_only=False) for c in
                         ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")], axis=1).astype(np.float64),
        "area": table.column("mask_area_px").to_numpy(),
        "rle": table.column("mask_rle").to_numpy(zero_copy_only=False),
    }


def bout_frames(bout_dir: Path) -> Iterable[tuple[str, int, np.ndarray, dict[str, np.ndarray], np.ndarray]]:
    """(camera, frame, image BGR, rows, row indices of that frame) over every camera video of a bout. ``rows``: the
    ground truth's 2D table as arrays (``frame``, ``camera``, ``xy`` (R, 17, 2) px, ``visible`` (R, 17), ``box``
    (R, 4) px, ``area`` mask px, ``rle``)."""
    rows = _bout_rows(bout_dir)
    for video in sorted((bout_dir / "videos").glob("*.mp4")):
        cam = video.stem
        of_cam = rows["camera"] == cam
        for frame, image in iter_frames(video, cam):
            idx = np.nonzero(of_cam & (rows["frame"] == frame))[0]
            yield cam, frame, image, rows, idx


def detector_samples(bout_dirs: Iterable[Path], input_hw: tuple[int, int], every: int = 1,
                     with_masks: bool = False) -> DetectorSamples:
    """Letterboxed frames (every ``every``-th) with the boxes of persons whose mask has >= MIN_MASK_PX pixels;
    ``with_masks``: and every person's mask RLE (for background replacement)."""
    images, boxes = [], []
    masks: list[tuple[list[str], tuple[int, int], float]] = []
    for bout_dir in bout_dirs:
        for _, frame, image, rows, idx in bout_frames(Path(bout_dir)):
            if frame % every:
                continue
            boxed, r, _ = letterbox(image, input_hw)
            keep = idx[(rows["area"][idx] >= MIN_MASK_PX) & np.isfinite(rows["box"][idx]).all(axis=1)]
            images.append(boxed)
            boxes.append((rows["box"][keep] * r).astype(np.float32))
            if with_masks:
                shown = idx[rows["area"][idx] > 0]
                masks.append(([str(v) for v in rows["rle"][shown]], image.shape[:2], float(r)))
    return DetectorSamples(np.stack(images), boxes, masks if with_masks else None)


def pose_samples(bout_dirs: Iterable[Path], input_hw: tuple[int, int] = (256, 192)) -> PoseSamples:
    """One crop per person and frame (mask >= MIN_MASK_PX), around its mask box at ``STORE_PADDING``."""
    crops, xys, vis, inside = [], [], [], []
    for bout_dir in bout_dirs:
        for _, _, image, rows, idx in bout_frames(Path(bout_dir)):
            keep = idx[(rows["area"][idx] >= MIN_MASK_PX) & np.isfinite(rows["box"][idx]).all(axis=1)]
            if len(keep) == 0:
                continue
            center, scale = box_center_scale(rows["box"][keep], input_hw, STORE_PADDING)
            A = crop_affines(center, scale, input_hw)
            crops.append(warp_crops(image, A, input_hw))
            xy = rows["xy"][keep]
            h, w = image.shape[:2]
            ok = np.isfinite(xy).all(axis=-1) & (xy[..., 0] >= 0) & (xy[..., 0] < w) & (xy[..., 1] >= 0) \
                & (xy[..., 1] < h)
            xy = np.where(np.isfinite(xy), xy, 0.0)
            xys.append(np.einsum("nij,nkj->nki", A[:, :, :2], xy) + A[:, None, :, 2])
            vis.append(rows["visible"][keep])
            inside.append(ok)
    return PoseSamples(np.concatenate(crops), np.concatenate(xys).astype(np.float32), np.concatenate(vis),
                       np.concatenate(inside))
