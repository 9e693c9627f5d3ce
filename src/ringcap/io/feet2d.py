"""2D foot keypoints of one camera: the side table of an imported keypoints2d file, row for row.

The COCO17 keypoints (:mod:`ringcap.io.keypoints2d`) stop at the ankles; OpenPose BODY_25 and BODY_25B also carry
big toe, small toe and heel per foot, which put the sole on the floor without a body model's ankle height (the
ground stage, :mod:`ringcap.ground`). Their order is :data:`FOOT6`. Row i of a camera's ``feet2d`` file belongs to
row i of its ``keypoints2d`` file (same frame, camera, track id), so the association's ``row`` index into the
camera set's concatenated keypoints (its cameras' files in order) indexes the concatenated feet as well.

Parquet table ``kind = "feet2d"``: columns, units and metadata keys are the contract's
(:data:`ringcap.io.tables.FEET2D_SCHEMA`, documented in docs/formats.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np
import pyarrow as pa

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.io.tables import FEET2D_SCHEMA, FOOT6

KIND = "feet2d"
N_FOOT = len(FOOT6)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Feet2D:
    """Foot keypoints of many detections, one row each (the rows of a :class:`Keypoints2D`). Read-only arrays.

    frame (N,) int64; camera (N,) str; track_id (N,) int64; xy (N, 6, 2) float32 distorted px in :data:`FOOT6`
    order, NaN where missing; confidence (N, 6) float32 in [0, 1], 0 where missing.
    """

    frame: np.ndarray
    camera: np.ndarray
    track_id: np.ndarray
    xy: np.ndarray
    confidence: np.ndarray

    def __post_init__(self) -> None:
        frame = np.asarray(self.frame, dtype=np.int64).reshape(-1)
        n = len(frame)
        camera = np.asarray(self.camera, dtype=str).reshape(-1) if n else np.zeros(0, "<U1")
        xy = np.asarray(self.xy, dtype=np.float32)
        confidence = np.asarray(self.confidence, dtype=np.float32)
        if n == 0:
            xy, confidence = xy.reshape(0, N_FOOT, 2), confidence.reshape(0, N_FOOT)
        values = {"frame": frame, "camera": camera,
                  "track_id": np.asarray(self.track_id, dtype=np.int64).reshape(-1), "xy": xy,
                  "confidence": confidence}
        shapes = {"frame": (n,), "camera": (n,), "track_id": (n,), "xy": (n, N_FOOT, 2), "confidence": (n, N_FOOT)}
        for name, value in values.items():
            if value.shape != shapes[name]:
                raise ValueError(f"Feet2D.{name} has shape {value.shape}, expected {shapes[name]}")
            object.__setattr__(self, name, _readonly(np.array(value)))

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    @classmethod
    def missing_for(cls, keypoints: Keypoints2D) -> "Feet2D":
        """The rows of ``keypoints`` without any foot keypoint (a source that has none)."""
        n = len(keypoints)
        return cls(keypoints.frame, keypoints.camera, keypoints.track_id, np.full((n, N_FOOT, 2), np.nan),
                   np.zeros((n, N_FOOT)))

    @classmethod
    def concat(cls, parts: Iterable["Feet2D"]) -> "Feet2D":
        """Rows of all ``parts`` in order."""
        parts = list(parts)
        if not parts:
            return cls(np.zeros(0), np.zeros(0, str), np.zeros(0), np.zeros((0, N_FOOT, 2)), np.zeros((0, N_FOOT)))
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("frame", "camera", "track_id", "xy", "confidence")))

    @property
    def any_present(self) -> bool:
        """Whether any row has a foot keypoint."""
        return bool((self.confidence > 0).any())

    def to_table(self) -> pa.Table:
        """The rows as an Arrow table with :data:`ringcap.io.tables.FEET2D_SCHEMA`."""
        def fixed(values: np.ndarray) -> pa.FixedSizeListArray:
            return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), pa.float32()), N_FOOT)

        return pa.Table.from_arrays([
            pa.array(self.frame.astype(np.int32), pa.int32()),
            pa.array(self.camera.astype(object), pa.string()).dictionary_encode(),
            pa.array(self.track_id.astype(np.int32), pa.int32()),
            fixed(self.xy[..., 0]), fixed(self.xy[..., 1]), fixed(self.confidence)], schema=FEET2D_SCHEMA)

    @classmethod
    def from_table(cls, table: pa.Table) -> "Feet2D":
        """Inverse of :meth:`to_table`."""
        def fixed(name: str) -> np.ndarray:
            col = table.column(name).combine_chunks()
            return col.flatten().to_numpy(zero_copy_only=False).astype(np.float32).reshape(len(table), N_FOOT)

        camera = table.column("camera").cast(pa.string()).to_numpy(zero_copy_only=False)
        return cls(table.column("frame").to_numpy().astype(np.int64),
                   np.asarray(camera, dtype=str) if len(table) else np.zeros(0, str),
                   table.column("track_id").to_numpy().astype(np.int64),
                   np.stack([fixed("x_px"), fixed("y_px")], axis=-1), fixed("confidence"))


def write_feet2d(feet: Feet2D, path: str | os.PathLike[str], extra_meta: Mapping[str, Any] | None = None) -> None:
    """Write ``feet`` atomically (:func:`ringcap.io.tables.write`); ``extra_meta`` (bout, camera, fps, source,
    config_hash) joins ``foot_names`` and ``units``."""
    meta: dict[str, Any] = {"foot_names": list(FOOT6), "units": {"x_px": "px", "y_px": "px"},
                            "image_coordinates": "distorted"}
    meta.update(extra_meta or {})
    tables.write(feet.to_table(), path, KIND, meta)


def read_feet2d(path: str | os.PathLike[str]) -> Feet2D:
    """Read a ``feet2d`` table; raises :class:`StageError` naming the file when it is not one."""
    table, meta = tables.read(path, KIND)
    if tuple(meta.get("foot_names", FOOT6)) != FOOT6:
        raise StageError(f"{os.fspath(path)!r}: foot_names are {meta.get('foot_names')}, expected {list(FOOT6)}")
    return Feet2D.from_table(table)


def read_camera_set_feet(paths: Iterable[str | os.PathLike[str]]) -> Feet2D:
    """The per-camera foot files of one camera set, concatenated in the given (camera set) order."""
    return Feet2D.concat(read_feet2d(p) for p in paths)
