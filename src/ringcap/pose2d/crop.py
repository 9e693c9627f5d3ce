"""Top-down crops with mmpose's conventions (``bbox_xyxy2cs`` + ``TopDownAffine``, non-UDP) and their inverse.

A box (x0, y0, x1, y1) px becomes a centre and a scale ``(w, h) * padding``, widened or heightened to the input's
aspect ratio; the affine maps that region onto the ``(H, W)`` input. Heatmap pixel ``(i, j)`` of a ``(h, w)`` map
maps back to ``centre + ((i, j) / (w, h) - 0.5) * scale`` (mmpose's MSRAHeatmap decode).
"""

from __future__ import annotations

import cv2
import numpy as np

IMAGENET_MEAN_RGB = np.array([123.675, 116.28, 103.53], np.float32)
IMAGENET_STD_RGB = np.array([58.395, 57.12, 57.375], np.float32)


def box_center_scale(boxes: np.ndarray, input_hw: tuple[int, int], padding: float = 1.25
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(N, 4) px x0, y0, x1, y1 -> centres (N, 2) px, scales (N, 2) px (w, h) at the input's aspect ratio."""
    boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    center = (boxes[:, :2] + boxes[:, 2:]) / 2
    scale = (boxes[:, 2:] - boxes[:, :2]) * padding
    aspect = input_hw[1] / input_hw[0]
    w, h = scale[:, 0], scale[:, 1]
    wide = w > h * aspect
    scale = np.stack([np.where(wide, w, h * aspect), np.where(wide, w / aspect, h)], axis=1)
    return center, np.maximum(scale, 1e-3)


def crop_affines(center: np.ndarray, scale: np.ndarray, input_hw: tuple[int, int]) -> np.ndarray:
    """Centres (N, 2) px, scales (N, 2) px -> (N, 2, 3) affines frame px -> input px (rotation 0)."""
    H, W = input_hw
    s = W / scale[:, 0]  # scale[:, 1] * s == H by the aspect fix
    A = np.zeros((len(center), 2, 3))
    A[:, 0, 0] = s
    A[:, 1, 1] = s
    A[:, 0, 2] = W / 2 - s * center[:, 0]
    A[:, 1, 2] = H / 2 - s * center[:, 1]
    return A


def warp_crops(frame_bgr: np.ndarray, affines: np.ndarray, input_hw: tuple[int, int],
               out: np.ndarray | None = None) -> np.ndarray:
    """(h, w, 3) uint8 BGR, (N, 2, 3) -> (N, H, W, 3) uint8 BGR crops (written into ``out`` when given)."""
    H, W = input_hw
    crops = out if out is not None else np.empty((len(affines), H, W, 3), np.uint8)
    for i, A in enumerate(affines):
        cv2.warpAffine(frame_bgr, A, (W, H), dst=crops[i], flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                       borderValue=(0, 0, 0))
    return crops


# A normalisation as lookup tables: per output channel, the frame's (BGR) plane it reads and a float32 table of 256
# entries, value v -> (v - mean) / std.
NormTables = tuple[tuple[int, np.ndarray], ...]


def normalization_tables(mean: tuple[float, ...] | np.ndarray = tuple(IMAGENET_MEAN_RGB),
                         std: tuple[float, ...] | np.ndarray = tuple(IMAGENET_STD_RGB), channel_order: str = "rgb"
                         ) -> NormTables:
    """Lookup tables for ``(v - mean[c]) / std[c]`` with ``mean``/``std`` (0..255 scale) in ``channel_order``
    ("rgb": output channel 0 is the frame's red plane; "bgr": its blue one)."""
    plane = (2, 1, 0) if channel_order == "rgb" else (0, 1, 2)
    return tuple((plane[c], ((np.arange(256, dtype=np.float32) - np.float32(mean[c])) / np.float32(std[c])
                             ).astype(np.float32).reshape(1, 256)) for c in range(3))


IMAGENET_RGB_TABLES = normalization_tables()


def _normalize_into(crop_bgr: np.ndarray, out_chw: np.ndarray, tables: NormTables = IMAGENET_RGB_TABLES) -> None:
    """(H, W, 3) uint8 BGR -> ``out_chw`` (3, H, W) float32 normalised by ``tables``, in place.

    ``cv2.split`` makes the three planes contiguous and ``cv2.LUT`` writes each normalised plane straight into its
    output plane: no strided HWC -> CHW copy (measured: 2x faster, crop included, than a 3-channel LUT followed by
    a transposing copy, and about 3x faster than ``cv2.dnn.blobFromImages``)."""
    planes = cv2.split(crop_bgr)
    for c, (source, table) in enumerate(tables):
        target = out_chw[c]
        result = cv2.LUT(planes[source], table, dst=target)
        if result.ctypes.data != target.ctypes.data:  # OpenCV allocated instead of writing in place
            target[...] = result


def normalize_crops(crops_bgr: np.ndarray, tables: NormTables = IMAGENET_RGB_TABLES) -> np.ndarray:
    """(N, H, W, 3) uint8 BGR -> (N, 3, H, W) float32 normalised (default: RGB, ImageNet mean/std: mmpose's data
    preprocessor)."""
    n, h, w = crops_bgr.shape[:3]
    out = np.empty((n, 3, h, w), np.float32)
    for i in range(n):
        _normalize_into(crops_bgr[i], out[i], tables)
    return out


def normalized_crops(frame_bgr: np.ndarray, affines: np.ndarray, input_hw: tuple[int, int],
                     out: np.ndarray | None = None, tables: NormTables = IMAGENET_RGB_TABLES) -> np.ndarray:
    """(h, w, 3) uint8 BGR, (N, 2, 3) affines -> (N, 3, H, W) float32 normalised crops: :func:`warp_crops`
    then :func:`normalize_crops`, one crop at a time through a reused buffer (written into ``out`` when given)."""
    H, W = input_hw
    blob = out if out is not None else np.empty((len(affines), 3, H, W), np.float32)
    crop = np.empty((H, W, 3), np.uint8)
    for i, A in enumerate(affines):
        cv2.warpAffine(frame_bgr, A, (W, H), dst=crop, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                       borderValue=(0, 0, 0))
        _normalize_into(crop, blob[i], tables)
    return blob


def heatmap_to_frame(coords_hm: np.ndarray, center: np.ndarray, scale: np.ndarray, heatmap_hw: tuple[int, int]
                     ) -> np.ndarray:
    """(N, J, 2) heatmap px (x, y) -> (N, J, 2) frame px."""
    size = np.array([heatmap_hw[1], heatmap_hw[0]], np.float64)
    return center[:, None] + (coords_hm / size - 0.5) * scale[:, None]


def frame_to_heatmap(xy: np.ndarray, center: np.ndarray, scale: np.ndarray, heatmap_hw: tuple[int, int]
                     ) -> np.ndarray:
    """Inverse of :func:`heatmap_to_frame` (training targets): (N, J, 2) frame px -> heatmap px."""
    size = np.array([heatmap_hw[1], heatmap_hw[0]], np.float64)
    return ((xy - center[:, None]) / scale[:, None] + 0.5) * size
