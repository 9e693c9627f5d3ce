"""Read the fitting stage's inputs from their stage files: the triangulation table back into a Joints3D."""

from __future__ import annotations

import os

from ringcap.errors import StageError
from ringcap.triangulate.stage import Joints3D
from ringcap.triangulate.table import read_joints3d as read_joints3d_table


def read_joints3d(path: str | os.PathLike[str]) -> Joints3D:
    """A ``joints3d`` Parquet file -> :class:`Joints3D` (dense frames first..last); the fit needs at least one row,
    so an empty triangulation is a :class:`StageError` naming the file."""
    joints = read_joints3d_table(path)
    if len(joints.frame) == 0:
        raise StageError(f"{path}: the triangulation has no rows")
    return joints
