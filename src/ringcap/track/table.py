"""The tracks table of one camera (``kind = "tracks"``), written by the ``track`` rule.

==============  ===================================  ==============================================================
column          Arrow type                           meaning
==============  ===================================  ==============================================================
frame           int32                                frame index in the camera's video (0 = its first)
bout_frame      int32                                bout timeline frame: ``frame + frame_offset`` of the camera
camera          dictionary<int32, string>            camera name
track_id        int32                                per-view track id (>= 0), stable through occlusions
box_x0_px ...   float32 (box_x0/y0/x1/y1_px)         person box (x0, y0, x1, y1), px in the distorted image
score           float32                              detector score in (0, 1]; 0 = no detection: the person was
                                                     hidden and the box is the tracker's prediction or the
                                                     interpolation between his detections around the gap
mask_rle        string (nullable)                    COCO RLE of the person's mask when a segmenter ran; null here
==============  ===================================  ==============================================================

One row per confirmed track and frame in which it was detected or hidden behind another person (score 0):
interpolated across gaps of up to ``tracking.max_gap_frames`` between two detections, else carried on the
tracker's prediction for up to ``tracking.tracker.max_coast_frames`` (no rows for tracks that are simply lost).
Metadata:
``bout``, ``camera``, ``fps``, ``frame_offset``, ``n_frames`` (video frames read), ``bad_frames`` (list of
undecodable frame indices), ``detector`` (model path).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io.parquet import read_metadata

KIND = "tracks"
BOX_COLUMNS = ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")
SCHEMA = pa.schema([
    ("frame", pa.int32()), ("bout_frame", pa.int32()), ("camera", pa.dictionary(pa.int32(), pa.string())),
    ("track_id", pa.int32()), *[(c, pa.float32()) for c in BOX_COLUMNS], ("score", pa.float32()),
    ("mask_rle", pa.string()),
])


@dataclass(frozen=True, eq=False)
class Tracks:
    """Rows R: frame (R,) video frames, bout_frame (R,), camera str, track_id (R,), box (R, 4) px, score (R,)."""

    camera: str
    frame: np.ndarray
    bout_frame: np.ndarray
    track_id: np.ndarray
    box: np.ndarray
    score: np.ndarray

    def __len__(self) -> int:
        return int(len(self.frame))

    def to_table(self) -> pa.Table:
        n = len(self)
        return pa.Table.from_arrays([
            pa.array(self.frame, pa.int32()), pa.array(self.bout_frame, pa.int32()),
            pa.array([self.camera] * n, pa.string()).dictionary_encode(), pa.array(self.track_id, pa.int32()),
            *[pa.array(np.asarray(self.box[:, i], np.float32), pa.float32()) for i in range(4)],
            pa.array(np.asarray(self.score, np.float32), pa.float32()), pa.nulls(n, pa.string()),
        ], schema=SCHEMA)

    @classmethod
    def from_table(cls, table: pa.Table, camera: str) -> "Tracks":
        missing = [c for c in SCHEMA.names if c not in table.column_names]
        if missing:
            raise StageError(f"tracks table lacks columns {missing}", camera=camera)
        col = lambda name: table.column(name).to_numpy(zero_copy_only=False)  # noqa: E731
        box = np.stack([col(c) for c in BOX_COLUMNS], axis=1).astype(np.float32) if len(table) else \
            np.zeros((0, 4), np.float32)
        return cls(camera, col("frame").astype(np.int64), col("bout_frame").astype(np.int64),
                   col("track_id").astype(np.int64), box, col("score").astype(np.float32))


def read_tracks(path: str | os.PathLike[str]) -> tuple[Tracks, dict]:
    """A tracks file -> (Tracks, its ringcap metadata); raises StageError naming the file."""
    try:
        meta = read_metadata(path)
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise StageError(f"cannot read tracks table {os.fspath(path)!r}: {exc}") from exc
    if meta.get("kind") != KIND:
        raise StageError(f"{os.fspath(path)!r} holds a {meta.get('kind')!r} table, not {KIND!r}")
    return Tracks.from_table(table, str(meta.get("camera", ""))), meta
