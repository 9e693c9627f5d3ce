"""The ground stage's floor as other stages read it: the floor frame transform of
``results/ground/{bout}/{camset}.json`` (written by :mod:`ringcap.ground`). Here, in ``io``, so that its readers
(QA) depend on the file's format, not on how the floor was estimated."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from ringcap.errors import StageError


def world_to_floor_of(document: dict[str, Any], where: str = "ground json") -> np.ndarray:
    """The (4, 4) world -> floor transform of a ground json document, checked to be rigid."""
    try:
        matrix = np.asarray(document["world_to_floor"], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise StageError(f"{where}: no 4x4 'world_to_floor'") from None
    if matrix.shape != (4, 4) or not np.allclose(matrix[:3, :3] @ matrix[:3, :3].T, np.eye(3), atol=1e-6) \
            or np.linalg.det(matrix[:3, :3]) < 0 or not np.allclose(matrix[3], [0, 0, 0, 1]):
        raise StageError(f"{where}: 'world_to_floor' is not a rigid 4x4 transform")
    return matrix


def read_floor_plane(path: str | os.PathLike[str]) -> tuple[np.ndarray, float]:
    """The floor of a ground json file as (unit normal (3,), offset m), ``normal . x + offset = 0``: the floor
    frame's z row of :func:`world_to_floor_of`, so heights over it are the floor frame's z."""
    with open(path, encoding="utf-8") as fh:
        matrix = world_to_floor_of(json.load(fh), str(path))
    return matrix[2, :3].copy(), float(matrix[2, 3])
