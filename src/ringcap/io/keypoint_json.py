"""Import of 2D keypoints from JSON: OpenPose per-frame files (BODY_25, BODY_25B or COCO-18) and COCO-17 JSON.

OpenPose layouts: 18 keypoints are COCO-18. 25 keypoints are ambiguous: BODY_25 (nose, neck, right arm, ...) and
the experimental BODY_25B (COCO17 order first, then neck, head top, feet; what Pose2Sim's demo data holds) have the
same count. ``layout="auto"`` decides per directory from the geometry: in BODY_25 indices 15/16 are the eyes, next to
the nose (index 0); in BODY_25B they are the ankles, far from it, and indices 1/2 are the eyes.

Everything is mapped to COCO17 (:data:`ringcap.joints.COCO17`). Missing joints (OpenPose writes ``0, 0, 0``; COCO
writes visibility 0) become NaN pixels with confidence 0. The feet that BODY_25 and BODY_25B carry beyond COCO17
(big toe, small toe, heel per foot, at indices 19-24 in both) are kept apart, row for row, as a
:class:`ringcap.io.feet2d.Feet2D` in :data:`ringcap.io.tables.FOOT6` order (:func:`read_openpose_dir_with_feet`,
:func:`import_camera_keypoints_with_feet`); sources without feet (COCO-18, COCO-17) give all-missing feet.

Track ids: OpenPose's ``person_id`` is -1 (or ``[-1]``) unless a tracker filled it. A directory's ids are trusted
only if every id is non-negative and unique within its frame; otherwise every row gets track_id -1 ("unknown") and
the association stage (:mod:`ringcap.associate`) links detections across views and frames on geometry alone. The
row order inside a frame (the detection index) carries no identity.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ringcap.errors import ConfigError, StageError
from ringcap.joints import BODY25_TO_COCO17
from ringcap.io.feet2d import Feet2D
from ringcap.io.keypoints2d import N_JOINTS, Keypoints2D, boxes_from_keypoints

# OpenPose index of each COCO17 joint. BODY_25: ringcap.joints.BODY25_TO_COCO17 (the body's keypoint tables read it).
# COCO-18 (OpenPose "COCO" model): 0 Nose 1 Neck 2 RShoulder 3 RElbow 4 RWrist 5 LShoulder 6 LElbow 7 LWrist 8 RHip
#          9 RKnee 10 RAnkle 11 LHip 12 LKnee 13 LAnkle 14 REye 15 LEye 16 REar 17 LEar.
COCO18_TO_COCO17: tuple[int, ...] = (0, 15, 14, 17, 16, 5, 2, 6, 3, 7, 4, 11, 8, 12, 9, 13, 10)
# BODY_25B: 0-16 COCO17 order, 17 UpperNeck, 18 HeadTop, 19 LBigToe 20 LSmallToe 21 LHeel 22 RBigToe 23 RSmallToe
#          24 RHeel.
BODY25B_TO_COCO17: tuple[int, ...] = tuple(range(17))
OPENPOSE_LAYOUTS: dict[str, tuple[int, tuple[int, ...]]] = {
    "BODY_25": (25, BODY25_TO_COCO17), "BODY_25B": (25, BODY25B_TO_COCO17), "COCO_18": (18, COCO18_TO_COCO17)}
# OpenPose index of each foot keypoint (ringcap.io.tables.FOOT6: left big toe, small toe, heel, then right), for
# the layouts that have feet: BODY_25 and BODY_25B both put LBigToe LSmallToe LHeel RBigToe RSmallToe RHeel at 19-24.
OPENPOSE_FEET: dict[str, tuple[int, ...]] = {"BODY_25": (19, 20, 21, 22, 23, 24), "BODY_25B": (19, 20, 21, 22, 23, 24)}

_LAST_NUMBER = re.compile(r"(\d+)(?!.*\d)")


def frame_from_filename(path: str | os.PathLike[str]) -> int:
    """The last run of digits in the file name (``cam01.0042.json`` -> 42, ``v_000000000042_keypoints.json`` -> 42)."""
    match = _LAST_NUMBER.search(Path(path).name)
    if match is None:
        raise StageError(f"{os.fspath(path)!r}: file name carries no frame number")
    return int(match.group(1))


def _load_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise StageError(f"{os.fspath(path)!r}: bad JSON ({exc})") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise StageError(f"{os.fspath(path)!r}: cannot read ({exc})") from exc


def _triplets(values: Any, path: Path, what: str) -> np.ndarray:
    """Flat [x, y, c, ...] -> (K, 3) float64; raises naming ``path`` and ``what`` when malformed."""
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise StageError(f"{os.fspath(path)!r}: {what} is not a list of numbers") from exc
    if arr.size % 3:
        raise StageError(f"{os.fspath(path)!r}: {what} has {arr.size} values, not a multiple of 3")
    return arr.reshape(-1, 3)


def _person_id(value: Any) -> int:
    if isinstance(value, list):
        value = value[0] if value else -1
    try:
        return int(value)
    except (TypeError, ValueError):
        return -1


def _to_coco17(kps: np.ndarray, mapping: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(D, K, 3) source (x, y, c) -> ((D, J, 2) px with NaN where missing, (D, J) confidence) of the J = len(mapping)
    source keypoints ``mapping`` (COCO17's, or the feet's)."""
    sel = kps[:, list(mapping), :]
    conf = np.clip(sel[..., 2], 0.0, 1.0)
    missing = (conf <= 0) | ~np.isfinite(sel[..., :2]).all(axis=-1)
    xy = np.where(missing[..., None], np.nan, sel[..., :2])
    return xy.astype(np.float32), np.where(missing, 0.0, conf).astype(np.float32)


def detect_25_layout(kps: np.ndarray) -> str:
    """(D, 25, 3) OpenPose (x, y, c) -> ``"BODY_25"`` or ``"BODY_25B"``: whether indices 15/16 or 1/2 lie nearer
    the nose (index 0), by the median over every detected (joint, nose) pair, px. BODY_25 without evidence."""
    def median_to_nose(joints: list[int]) -> float:
        both = (kps[:, joints, 2] > 0) & (kps[:, None, 0, 2] > 0)  # (D, 2)
        if not both.any():
            return np.nan
        d = np.linalg.norm(kps[:, joints, :2] - kps[:, None, 0, :2], axis=-1)
        return float(np.median(d[both]))

    eyes_25, eyes_25b = median_to_nose([15, 16]), median_to_nose([1, 2])
    if np.isnan(eyes_25) or np.isnan(eyes_25b):
        return "BODY_25"
    return "BODY_25B" if eyes_25b < eyes_25 else "BODY_25"


def read_openpose_dir(directory: str | os.PathLike[str], camera: str, layout: str = "auto") -> Keypoints2D:
    """Read every ``*.json`` of an OpenPose output directory of one camera -> :class:`Keypoints2D` (COCO17); see
    :func:`read_openpose_dir_with_feet`."""
    return read_openpose_dir_with_feet(directory, camera, layout)[0]


def read_openpose_dir_with_feet(directory: str | os.PathLike[str], camera: str, layout: str = "auto"
                                ) -> tuple[Keypoints2D, Feet2D]:
    """Read every ``*.json`` of an OpenPose output directory of one camera -> (:class:`Keypoints2D` (COCO17), its
    :class:`Feet2D`, row for row: the layout's foot keypoints, all missing for COCO_18).

    ``layout``: ``"auto"`` (18 keypoints -> COCO_18; 25 -> BODY_25 or BODY_25B by :func:`detect_25_layout`), or
    one of ``"BODY_25"``, ``"BODY_25B"``, ``"COCO_18"``. The frame index is the file name's numeric suffix. Raises
    :class:`StageError` naming the file for bad JSON, a missing ``people`` / ``pose_keypoints_2d`` field, a keypoint
    count other than 18 or 25 (or other than the given layout's), mixed counts, or a repeated frame number.
    """
    if layout != "auto" and layout not in OPENPOSE_LAYOUTS:
        raise ConfigError(f"unknown OpenPose layout {layout!r}; expected auto, {', '.join(OPENPOSE_LAYOUTS)}")
    directory = Path(directory)
    files = sorted(directory.glob("*.json"))
    if not files:
        raise StageError(f"{os.fspath(directory)!r}: no OpenPose *.json files", camera=camera)
    counts = {n for n, _ in OPENPOSE_LAYOUTS.values()}
    expected = OPENPOSE_LAYOUTS[layout][0] if layout != "auto" else None
    count: int | None = None
    frames: list[int] = []
    kps: list[np.ndarray] = []
    person_ids: list[int] = []
    seen: dict[int, Path] = {}
    for path in files:
        frame = frame_from_filename(path)
        if frame in seen:
            raise StageError(f"{os.fspath(path)!r}: frame {frame} already read from {seen[frame].name}", camera=camera)
        seen[frame] = path
        data = _load_json(path)
        if not isinstance(data, dict) or not isinstance(data.get("people"), list):
            raise StageError(f"{os.fspath(path)!r}: missing field 'people' (a list)", camera=camera)
        for i, person in enumerate(data["people"]):
            if not isinstance(person, dict) or "pose_keypoints_2d" not in person:
                raise StageError(f"{os.fspath(path)!r}: people[{i}] lacks 'pose_keypoints_2d'", camera=camera)
            trip = _triplets(person["pose_keypoints_2d"], path, f"people[{i}].pose_keypoints_2d")
            if len(trip) == 0:
                continue  # OpenPose writes an empty list when only face/hands were run
            if len(trip) not in counts or (expected is not None and len(trip) != expected):
                want = f"{expected} ({layout})" if expected else "25 (BODY_25/BODY_25B) or 18 (COCO_18)"
                raise StageError(f"{os.fspath(path)!r}: people[{i}] has {len(trip)} keypoints; expected {want}",
                                 camera=camera)
            if count is not None and len(trip) != count:
                raise StageError(f"{os.fspath(path)!r}: {len(trip)} keypoints in a directory of {count}",
                                 camera=camera)
            count = len(trip)
            frames.append(frame)
            kps.append(trip)
            person_ids.append(_person_id(person.get("person_id", -1)))
    if count is None:
        return Keypoints2D.empty(), Feet2D.missing_for(Keypoints2D.empty())
    raw = np.stack(kps)
    if layout == "auto":
        layout = "COCO_18" if count == 18 else detect_25_layout(raw)
    frame_arr = np.asarray(frames, dtype=np.int64)
    ids = np.asarray(person_ids, dtype=np.int64)
    xy, conf = _to_coco17(raw, OPENPOSE_LAYOUTS[layout][1])
    kp = Keypoints2D(frame=frame_arr, camera=np.full(len(frames), camera), track_id=_trusted_ids(frame_arr, ids),
                     xy=xy, confidence=conf, box=boxes_from_keypoints(xy, conf))
    if layout not in OPENPOSE_FEET:
        return kp, Feet2D.missing_for(kp)
    foot_xy, foot_conf = _to_coco17(raw, OPENPOSE_FEET[layout])
    return kp, Feet2D(kp.frame, kp.camera, kp.track_id, foot_xy, foot_conf)


def _trusted_ids(frame: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``ids`` when all are >= 0 and unique within each frame, else all -1 (see the module docstring)."""
    if len(ids) == 0 or ids.min() < 0:
        return np.full_like(ids, -1)
    pairs = np.stack([frame, ids], axis=1)
    if len(np.unique(pairs, axis=0)) != len(pairs):
        return np.full_like(ids, -1)
    return ids


def _coco_frame_of_images(images: Any, path: Path) -> dict[int, int]:
    """COCO ``images`` list -> {image_id: frame}; frame from ``frame_id`` / ``frame`` or the file name's number."""
    if not isinstance(images, list):
        raise StageError(f"{os.fspath(path)!r}: field 'images' is not a list")
    out: dict[int, int] = {}
    for i, image in enumerate(images):
        if not isinstance(image, dict) or "id" not in image:
            raise StageError(f"{os.fspath(path)!r}: images[{i}] lacks 'id'")
        if "frame_id" in image or "frame" in image:
            out[int(image["id"])] = int(image["frame_id"] if "frame_id" in image else image["frame"])
        elif "file_name" in image:
            out[int(image["id"])] = frame_from_filename(image["file_name"])
        else:
            raise StageError(f"{os.fspath(path)!r}: images[{i}] has neither 'frame_id' nor 'file_name'")
    return out


def read_coco_keypoints_json(path: str | os.PathLike[str], camera: str) -> Keypoints2D:
    """Read COCO-17 keypoints of one camera -> :class:`Keypoints2D`.

    Accepts a results list (``[{"image_id", "keypoints": 51 numbers, "score", ...}]``: the third value per joint is
    its confidence) or an annotations file (``{"images": [...], "annotations": [...]}``: the third value is the
    visibility flag, 0 = missing, else confidence 1). The frame comes from a record's ``frame`` field, else from the
    ``images`` list (``frame_id``/``frame``, else the file name's number), else the ``image_id`` itself. The track id
    comes from ``track_id`` when present (-1 otherwise). The box is the record's ``bbox`` (x, y, w, h) when present,
    else the extent of the visible keypoints.
    """
    path = Path(path)
    data = _load_json(path)
    if isinstance(data, dict):
        if not isinstance(data.get("annotations"), list):
            raise StageError(f"{os.fspath(path)!r}: missing field 'annotations' (a list)")
        records, is_results = data["annotations"], False
        image_frame = _coco_frame_of_images(data["images"], path) if "images" in data else {}
    elif isinstance(data, list):
        records, is_results, image_frame = data, True, {}
    else:
        raise StageError(f"{os.fspath(path)!r}: expected a COCO results list or an annotations object")
    n = len(records)
    frames, tracks = np.zeros(n, np.int64), np.full(n, -1, np.int64)
    kps = np.zeros((n, N_JOINTS, 3))
    bbox = np.full((n, 4), np.nan, np.float32)
    for i, rec in enumerate(records):
        if not isinstance(rec, dict) or "keypoints" not in rec:
            raise StageError(f"{os.fspath(path)!r}: record {i} lacks 'keypoints'")
        trip = _triplets(rec["keypoints"], path, f"record {i} keypoints")
        if len(trip) != N_JOINTS:
            raise StageError(f"{os.fspath(path)!r}: record {i} has {len(trip)} keypoints, "
                             f"expected {N_JOINTS} (COCO-17)")
        if "frame" in rec:
            frames[i] = int(rec["frame"])
        elif "image_id" in rec:
            image_id = int(rec["image_id"])
            if image_frame and image_id not in image_frame:
                raise StageError(f"{os.fspath(path)!r}: record {i} refers to image_id {image_id} not in 'images'")
            frames[i] = image_frame.get(image_id, image_id)
        else:
            raise StageError(f"{os.fspath(path)!r}: record {i} has neither 'frame' nor 'image_id'")
        if rec.get("track_id") is not None:
            tracks[i] = int(rec["track_id"])
        if rec.get("bbox") is not None and len(rec["bbox"]) == 4:
            x, y, w, h = (float(v) for v in rec["bbox"])
            bbox[i] = (x, y, x + w, y + h)
        if not is_results:
            trip[:, 2] = trip[:, 2] > 0  # visibility flag -> confidence 0/1
        kps[i] = trip
    xy, conf = _to_coco17(kps, tuple(range(N_JOINTS)))
    from_kps = boxes_from_keypoints(xy, conf)
    box = np.where(np.isfinite(bbox).all(axis=1, keepdims=True), bbox, from_kps)
    return Keypoints2D(frame=frames, camera=np.full(n, camera), track_id=tracks, xy=xy, confidence=conf, box=box)


def import_camera_keypoints(source: str | os.PathLike[str], fmt: str, camera: str,
                            frame_offset: int = 0) -> Keypoints2D:
    """One camera's imported 2D keypoints on the bout's synchronised timeline (video frame + ``frame_offset``).

    ``fmt`` is the sheet's ``keypoints_format``: ``openpose`` (a directory of per-frame JSON) or ``coco17``.
    """
    return import_camera_keypoints_with_feet(source, fmt, camera, frame_offset)[0]


def import_camera_keypoints_with_feet(source: str | os.PathLike[str], fmt: str, camera: str,
                                      frame_offset: int = 0) -> tuple[Keypoints2D, Feet2D]:
    """:func:`import_camera_keypoints` and the foot keypoints of the same rows (all missing for ``coco17`` and
    OpenPose COCO_18, which have none)."""
    if fmt == "openpose":
        kp, feet = read_openpose_dir_with_feet(source, camera)
    elif fmt == "coco17":
        kp = read_coco_keypoints_json(source, camera)
        feet = Feet2D.missing_for(kp)
    else:
        raise ConfigError(f"camera {camera!r}: unknown keypoints format {fmt!r} (openpose or coco17)")
    if frame_offset:
        kp = dataclasses.replace(kp, frame=kp.frame + int(frame_offset))
        feet = dataclasses.replace(feet, frame=feet.frame + int(frame_offset))
    return kp, feet
