"""The one reader of the triangulation's ``joints3d`` table: Parquet rows back into a dense :class:`Joints3D`.

The writer is :meth:`Joints3D.to_table` (schema :data:`ringcap.io.tables.JOINTS3D_SCHEMA`); the fit, QA and export
all read through :func:`read_joints3d` / :func:`joints3d_from_table`.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np
import pyarrow as pa

from ringcap.io import tables
from ringcap.io.ground_truth import fixed_list_to_numpy
from ringcap.joints import COCO17
from ringcap.triangulate.stage import KIND, Joints3D, Source

N_JOINTS = len(COCO17)


def joints3d_from_table(table: pa.Table, metadata: Mapping[str, Any]) -> Joints3D:
    """A ``joints3d`` table (one row per frame x person present) and its metadata (``cameras``: the rig order of
    ``views_mask``'s bits) -> :class:`Joints3D` on the dense frame grid from its first to last frame; absent
    (frame, person) cells are NaN with source MISSING. An empty table gives an empty Joints3D."""
    cameras = tuple(metadata.get("cameras", ()))
    if table.num_rows == 0:
        empty = np.zeros((0, 0, N_JOINTS))
        return Joints3D(np.zeros(0, np.int64), np.zeros(0, np.int64), cameras, empty[..., None].repeat(3, -1),
                        empty, np.zeros((0, 0, N_JOINTS, len(cameras)), bool), empty.astype(np.int8))
    frame_rows = table["frame"].to_numpy().astype(np.int64)
    person_rows = table["person_id"].to_numpy().astype(np.int64)
    frames = np.arange(frame_rows.min(), frame_rows.max() + 1)
    persons = np.unique(person_rows)
    ti, pi = frame_rows - frames[0], np.searchsorted(persons, person_rows)
    shape = (len(frames), len(persons), N_JOINTS)
    points = np.full(shape + (3,), np.nan)
    points[ti, pi] = np.stack([fixed_list_to_numpy(table[c], (N_JOINTS,)) for c in ("x_m", "y_m", "z_m")], -1)
    reproj = np.full(shape, np.nan)
    reproj[ti, pi] = fixed_list_to_numpy(table["reproj_error_px"], (N_JOINTS,))
    source = np.full(shape, Source.MISSING, dtype=np.int8)
    source[ti, pi] = fixed_list_to_numpy(table["source"], (N_JOINTS,))
    bits = np.zeros(shape, dtype=np.int64)
    bits[ti, pi] = fixed_list_to_numpy(table["views_mask"], (N_JOINTS,))
    views = ((bits[..., None] >> np.arange(len(cameras))) & 1).astype(bool)
    role = None
    if "role" in table.column_names:
        by_person = dict(zip(person_rows.tolist(), table["role"].to_pylist()))
        role = tuple(str(by_person[int(p)]) for p in persons)
    return Joints3D(frames, persons, cameras, points, reproj, views, source, role)


def read_joints3d(path: str | os.PathLike[str], bout: str | None = None) -> Joints3D:
    """A ``joints3d`` Parquet file -> :class:`Joints3D` (:func:`ringcap.io.tables.read` checks kind and columns;
    :class:`~ringcap.errors.StageError` naming the file and ``bout`` otherwise)."""
    return joints3d_from_table(*tables.read(path, KIND, bout=bout))
