"""The tracks table of one camera (``kind = "tracks"``), written by the ``track`` rule. Columns, units and metadata
keys: the contract (:data:`ringcap.io.tables.TRACKS_SCHEMA`, documented in docs/formats.md, generated from it).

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

from ringcap.errors import StageError
from ringcap.io import tables
from ringcap.io.tables import BOX_COLUMNS, TRACKS_SCHEMA

KIND = "tracks"
SCHEMA = TRACKS_SCHEMA  # the contract's (ringcap.io.tables)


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
    """A tracks file -> (Tracks, its ringcap metadata) (:func:`ringcap.io.tables.read`); raises StageError naming
    the file."""
    table, meta = tables.read(path, KIND)
    return Tracks.from_table(table, str(meta.get("camera", ""))), meta
