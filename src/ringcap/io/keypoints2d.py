"""2D keypoint evidence of one camera set: an in-memory container and its Parquet table.

One row is one detection (one person box in one camera image at one frame); frames are ragged (any number of
detections per camera and frame) and flattened to rows. Joints are COCO17 (:data:`ringcap.joints.COCO17`).

Parquet table ``kind = "keypoints2d"``: its columns, units and metadata keys are the contract's
(:data:`ringcap.io.tables.KEYPOINTS2D_SCHEMA`, documented in docs/formats.md, generated from it).
The metadata also records ``joint_names`` (COCO17) and ``units``; callers add bout, fps and camera set.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np
import pyarrow as pa

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.tables import BOX_COLUMNS, KEYPOINTS2D_SCHEMA
from ringcap.joints import COCO17

N_JOINTS = len(COCO17)
KIND = "keypoints2d"

SCHEMA = KEYPOINTS2D_SCHEMA  # the contract's (ringcap.io.tables)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Keypoints2D:
    """2D keypoints of many detections, one row each. Arrays are read-only.

    frame: (N,) int64; camera: (N,) str; track_id: (N,) int64 (per-view, -1 unknown);
    xy: (N, 17, 2) float32 px, distorted image coordinates, NaN where missing;
    confidence: (N, 17) float32 in [0, 1] (0 where missing); box: (N, 4) float32 px (x0, y0, x1, y1).
    """

    frame: np.ndarray
    camera: np.ndarray
    track_id: np.ndarray
    xy: np.ndarray
    confidence: np.ndarray
    box: np.ndarray

    def __post_init__(self) -> None:
        frame = np.asarray(self.frame, dtype=np.int64).reshape(-1)
        n = frame.shape[0]
        camera = np.asarray(self.camera, dtype=str).reshape(-1)
        if camera.shape[0] == 0:
            camera = np.zeros(0, dtype="<U1")
        track_id = np.asarray(self.track_id, dtype=np.int64).reshape(-1)
        xy = np.asarray(self.xy, dtype=np.float32)
        confidence = np.asarray(self.confidence, dtype=np.float32)
        box = np.asarray(self.box, dtype=np.float32)
        if n == 0:
            xy, confidence, box = (a.reshape(shape) for a, shape in
                                   ((xy, (0, N_JOINTS, 2)), (confidence, (0, N_JOINTS)), (box, (0, 4))))
        for name, value, shape in (("camera", camera, (n,)), ("track_id", track_id, (n,)),
                                   ("xy", xy, (n, N_JOINTS, 2)), ("confidence", confidence, (n, N_JOINTS)),
                                   ("box", box, (n, 4))):
            if value.shape != shape:
                raise ValueError(f"Keypoints2D.{name} has shape {value.shape}, expected {shape}")
        for name, value in (("frame", frame), ("camera", camera), ("track_id", track_id), ("xy", xy),
                            ("confidence", confidence), ("box", box)):
            object.__setattr__(self, name, _readonly(np.array(value)))

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    # --- views ------------------------------------------------------------------------------------------------
    @property
    def cameras(self) -> tuple[str, ...]:
        """Camera names present, sorted."""
        return tuple(str(c) for c in np.unique(self.camera))

    @property
    def frames(self) -> np.ndarray:
        """(F,) int64 sorted unique frame indices present."""
        return np.unique(self.frame)

    @property
    def predicted_xy(self) -> np.ndarray:
        """(N, 17, 2) px: ``xy`` with NaN where the confidence is 0 (no prediction: missing, or a hidden person's
        joint, which his crop shows of the person in front)."""
        return np.where(self.confidence[..., None] > 0, self.xy, np.nan)

    def select(self, mask: np.ndarray) -> "Keypoints2D":
        """Rows where the (N,) bool ``mask`` is true, or rows at the given integer indices (in that order)."""
        idx = np.asarray(mask)
        return Keypoints2D(self.frame[idx], self.camera[idx], self.track_id[idx], self.xy[idx],
                           self.confidence[idx], self.box[idx])

    def for_camera(self, name: str) -> "Keypoints2D":
        """Rows of camera ``name``."""
        return self.select(self.camera == name)

    def for_frame(self, frame: int) -> "Keypoints2D":
        """Rows of one frame."""
        return self.select(self.frame == frame)

    @classmethod
    def empty(cls) -> "Keypoints2D":
        return cls(np.zeros(0, np.int64), np.zeros(0, str), np.zeros(0, np.int64),
                   np.zeros((0, N_JOINTS, 2), np.float32), np.zeros((0, N_JOINTS), np.float32),
                   np.zeros((0, 4), np.float32))

    @classmethod
    def concat(cls, parts: Iterable["Keypoints2D"]) -> "Keypoints2D":
        """Rows of all ``parts`` in order."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("frame", "camera", "track_id", "xy", "confidence", "box")))

    def sorted(self) -> "Keypoints2D":
        """Rows ordered by (frame, camera, track_id), stable."""
        return self.select(np.lexsort((self.track_id, self.camera, self.frame)))

    # --- Arrow ------------------------------------------------------------------------------------------------
    def to_table(self) -> pa.Table:
        """The rows as an Arrow table with :data:`SCHEMA`."""
        n = len(self)

        def fixed(values: np.ndarray) -> pa.FixedSizeListArray:
            return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), pa.float32()), N_JOINTS)

        columns: list[pa.Array] = [
            pa.array(self.frame.astype(np.int32), pa.int32()),
            pa.array(self.camera.astype(object) if n else [], pa.string()).dictionary_encode(),
            pa.array(self.track_id.astype(np.int32), pa.int32()),
            fixed(self.xy[..., 0]), fixed(self.xy[..., 1]), fixed(self.confidence),
            *[pa.array(self.box[:, i], pa.float32()) for i in range(4)],
        ]
        return pa.Table.from_arrays(columns, schema=SCHEMA)

    @classmethod
    def from_table(cls, table: pa.Table) -> "Keypoints2D":
        """Inverse of :meth:`to_table`; the camera column may be plain or dictionary-encoded strings."""
        missing = [n for n in SCHEMA.names if n not in table.column_names]
        if missing:
            raise StageError(f"keypoints2d table lacks columns {missing}")

        def fixed(name: str) -> np.ndarray:
            col = table.column(name).combine_chunks()
            if not pa.types.is_fixed_size_list(col.type) or col.type.list_size != N_JOINTS:
                raise StageError(f"keypoints2d column {name!r} has type {col.type}, "
                                 f"expected fixed_size_list<float32>[{N_JOINTS}]")
            flat = col.flatten().to_numpy(zero_copy_only=False).astype(np.float32)
            return flat.reshape(len(table), N_JOINTS)

        camera = table.column("camera").cast(pa.string()).to_numpy(zero_copy_only=False)
        return cls(
            frame=table.column("frame").to_numpy().astype(np.int64),
            camera=np.asarray(camera, dtype=str) if len(table) else np.zeros(0, str),
            track_id=table.column("track_id").to_numpy().astype(np.int64),
            xy=np.stack([fixed("x_px"), fixed("y_px")], axis=-1),
            confidence=fixed("confidence"),
            box=np.stack([table.column(c).to_numpy().astype(np.float32) for c in BOX_COLUMNS], axis=-1)
            if len(table) else np.zeros((0, 4), np.float32),
        )


def boxes_from_keypoints(xy: np.ndarray, confidence: np.ndarray, min_confidence: float = 0.0) -> np.ndarray:
    """(N, J, 2) px, (N, J) -> (N, 4) px boxes (x0, y0, x1, y1): the extent of joints with confidence above
    ``min_confidence``; NaN for a detection without any."""
    ok = np.isfinite(xy).all(axis=-1) & (confidence > min_confidence)
    masked = np.where(ok[..., None], xy, np.nan)
    box = np.full((xy.shape[0], 4), np.nan, dtype=np.float32)
    has = ok.any(axis=1)
    if has.any():
        box[has, :2] = np.nanmin(masked[has], axis=1)
        box[has, 2:] = np.nanmax(masked[has], axis=1)
    return box


def write_keypoints2d(kp: Keypoints2D, path: str | os.PathLike[str],
                      extra_meta: Mapping[str, Any] | None = None) -> None:
    """Write ``kp`` to Parquet at ``path`` atomically; ``extra_meta`` (JSON-able: bout, fps, source) joins the
    ringcap metadata next to ``joint_names`` and ``units``."""
    meta: dict[str, Any] = {"joint_names": list(COCO17), "units": {"x_px": "px", "y_px": "px", "box": "px"},
                            "image_coordinates": "distorted"}
    meta.update(extra_meta or {})
    tables.write(kp.to_table(), path, KIND, meta)


def read_keypoints2d(path: str | os.PathLike[str]) -> Keypoints2D:
    """Read a ``keypoints2d`` table (:func:`ringcap.io.tables.read`); raises :class:`StageError` naming the file."""
    table, meta = tables.read(path, KIND)
    names = meta.get("joint_names")
    if names is not None and tuple(names) != COCO17:
        raise StageError(f"{os.fspath(path)!r}: joint_names are not COCO17")
    try:
        return Keypoints2D.from_table(table)
    except StageError as exc:
        raise StageError(f"{os.fspath(path)!r}: {exc}") from exc


def read_camera_set(paths: Iterable[str | os.PathLike[str]]) -> Keypoints2D:
    """The per-camera keypoint files of one camera set, as one container."""
    return Keypoints2D.concat(read_keypoints2d(p) for p in paths)
