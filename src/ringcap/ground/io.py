"""The ground stage's input: the triangulation's ``joints3d`` table, read through its one reader
(:func:`ringcap.triangulate.table.read_joints3d`), as the arrays the floor fit works on."""

from __future__ import annotations

import os

import numpy as np

from ringcap.errors import StageError
from ringcap.triangulate.stage import Source
from ringcap.triangulate.table import read_joints3d as read_joints3d_table

TRUSTED_SOURCES = (Source.TRIANGULATED, Source.SPLINE)  # not EKF guesses


def read_joints3d(path: str | os.PathLike[str], bout: str | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``results/triangulate/{bout}/{camset}.parquet`` -> frames (T,), person ids (P,), points (T, P, 17, 3) m
    (NaN where missing), usable (T, P, 17) bool (triangulated or spline-filled) and views (T, P, 17) int (cameras
    the triangulation used, 0 for filled joints)."""
    joints = read_joints3d_table(path, bout)
    if joints.frame.size == 0:
        raise StageError(f"{path}: the triangulation has no rows", bout=bout)
    usable = np.isin(joints.source, TRUSTED_SOURCES)
    return joints.frame, joints.person_id, joints.points, usable, joints.n_views.astype(np.int64)
