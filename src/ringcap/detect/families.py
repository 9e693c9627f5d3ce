"""The person-detector export families ringcap reads, told apart by their ONNX outputs, and their decoders.

* ``yolox``: one output ``(1, N, 5 + C)``, per anchor ``(cx, cy, w, h, objectness, C class scores)`` (sigmoid-ed);
  raw grid offsets and log sizes over the ``strides`` pyramid (YOLOX's ``tools/export_onnx.py`` default) or, with
  ``decoded``, input px. Score = objectness x person class score. Preprocessing: BGR, 0..255, top-left letterbox.
* ``rtmdet``: ``dets`` ``(1, N, 5)`` (x0, y0, x1, y1 input px, score) and ``labels`` ``(1, N)`` class indices: an
  mmdeploy end-to-end export with NMS inside (RTMDet, and any mmdet detector exported so, YOLOX included), as rtmlib
  publishes them. Preprocessing: BGR, mmdet's mean 103.53, 116.28, 123.675 / std 57.375, 57.12, 58.395 (in BGR
  order), top-left letterbox.
* ``yolov8``: one output ``(1, 4 + C, N)``, per anchor ``(cx, cy, w, h)`` input px then C class scores, no
  objectness (Ultralytics ``yolo export format=onnx``). Preprocessing: RGB, / 255, centred letterbox.

Every decoder returns candidate boxes ``(M, 4)`` x0, y0, x1, y1 in input px and their person scores ``(M,)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.detect.runtime import Dim, ModelIO, choose_family
from ringcap.errors import StageError

FAMILIES = ("yolox", "rtmdet", "yolov8")

LAYOUTS_READ = ("yolox: one output (1, N, 5 + C) = cx, cy, w, h, objectness, class scores (raw over strides, or "
                "decoded); rtmdet: 'dets' (1, N, 5) = x0, y0, x1, y1, score and 'labels' (1, N) (mmdeploy); "
                "yolov8: one output (1, 4 + C, N) = cx, cy, w, h, class scores")


@dataclass(frozen=True)
class Preprocessing:
    """A family's input conventions: channel order, mean/std per channel (0..255 scale, in channel order; empty =
    none) and whether the letterbox is centred."""

    channel_order: str
    mean: tuple[float, ...]
    std: tuple[float, ...]
    letterbox_center: bool


FAMILY_PREPROCESSING = {
    "yolox": Preprocessing("bgr", (), (), False),
    "rtmdet": Preprocessing("bgr", (103.53, 116.28, 123.675), (57.375, 57.12, 58.395), False),
    "yolov8": Preprocessing("rgb", (0.0, 0.0, 0.0), (255.0, 255.0, 255.0), True),
}


def _static(d: Dim) -> int | None:
    return d if isinstance(d, int) else None


def _is_yolox(shape: tuple[Dim, ...]) -> bool:
    """(1, N, 5 + C): the last axis static and >= 5, the anchors (dynamic or more numerous) in the middle."""
    if len(shape) != 3 or (c := _static(shape[2])) is None or c < 5:
        return False
    n = _static(shape[1])
    return n is None or n > c


def _is_yolov8(shape: tuple[Dim, ...]) -> bool:
    """(1, 4 + C, N): the middle axis static and >= 5, the anchors (dynamic or more numerous) last."""
    if len(shape) != 3 or (c := _static(shape[1])) is None or c < 5:
        return False
    n = _static(shape[2])
    return n is None or n > c


def _dets_labels(io: ModelIO) -> tuple[int, int] | None:
    """Indices of the (1, N, 5) boxes and (1, N) labels outputs (by name ``dets``/``labels``, else by shape)."""
    names = [name for name, _ in io.outputs]
    if "dets" in names and "labels" in names:
        d, lab = names.index("dets"), names.index("labels")
    elif len(io.outputs) == 2:
        ranks = [len(shape) for _, shape in io.outputs]
        if sorted(ranks) != [2, 3]:
            return None
        d, lab = ranks.index(3), ranks.index(2)
    else:
        return None
    dshape, lshape = io.outputs[d][1], io.outputs[lab][1]
    if len(dshape) == 3 and dshape[2] == 5 and len(lshape) == 2:
        return d, lab
    return None


def fits(io: ModelIO, family: str) -> bool:
    """Whether the outputs of ``io`` have the signature of ``family``."""
    if family == "rtmdet":
        return _dets_labels(io) is not None
    if len(io.outputs) != 1:
        return False
    shape = io.outputs[0][1]
    return _is_yolox(shape) if family == "yolox" else _is_yolov8(shape) if family == "yolov8" else False


def detect_family(io: ModelIO, family: str) -> str:
    """The family of a detector's graph: ``family`` checked against its outputs, or found from them for ``auto``.

    An unknown signature raises :class:`StageError` naming the file, its outputs and the layouts ringcap reads."""
    return choose_family(io, family, FAMILIES, fits, "detector", "detector", "tracking.detector.family", LAYOUTS_READ)


def yolox_candidates(pred: np.ndarray, person_class: int) -> tuple[np.ndarray, np.ndarray]:
    """Decoded YOLOX rows (N, 5 + C) (cx, cy, w, h input px, objectness, class scores) -> boxes (N, 4) x0, y0, x1,
    y1 input px, scores (N,) = objectness x person class score (objectness alone when C = 0)."""
    if pred.shape[1] < 6 + person_class and pred.shape[1] != 5:
        raise StageError(f"detector output has {pred.shape[1]} columns, too few for class {person_class}")
    cls = pred[:, 5 + person_class] if pred.shape[1] > 5 else 1.0
    return _xyxy(pred[:, :4]), (pred[:, 4] * cls).astype(np.float32)


def yolov8_candidates(raw: np.ndarray, person_class: int) -> tuple[np.ndarray, np.ndarray]:
    """YOLOv8 output (4 + C, N) -> boxes (N, 4) x0, y0, x1, y1 input px, scores (N,) = person class score."""
    if raw.shape[0] < 5 + person_class:
        raise StageError(f"detector output has {raw.shape[0] - 4} classes, too few for class {person_class}")
    return _xyxy(raw[:4].T), raw[4 + person_class].astype(np.float32)


def dets_candidates(dets: np.ndarray, labels: np.ndarray, person_class: int) -> tuple[np.ndarray, np.ndarray]:
    """mmdeploy ``dets`` (N, 5) x0, y0, x1, y1, score and ``labels`` (N,) -> the person class's boxes and scores."""
    person = labels.reshape(-1).astype(np.int64) == person_class
    return dets[person, :4].astype(np.float32), dets[person, 4].astype(np.float32)


def _xyxy(cxcywh: np.ndarray) -> np.ndarray:
    c, half = cxcywh[:, :2], cxcywh[:, 2:4] / 2
    return np.concatenate([c - half, c + half], axis=1).astype(np.float32)
