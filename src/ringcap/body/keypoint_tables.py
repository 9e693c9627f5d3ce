"""Keypoint tables a user brings: which mesh vertices make each of the 2D detector's keypoints.

The body model's own COCO17 regressor (``BodyModelData.coco_regressor``) puts the hips, shoulders and ears where
its joints and a few face vertices are; a detector trained on COCO or OpenPose labels puts them elsewhere. A table
learned for the detector (e.g. EasyMocap's ``J_regressor_body25.npy`` for SMPL) replaces it: each row is a point
on the mesh, a combination of vertices whose weights sum to 1 (learned tables may hold negative weights).

Read: ``.npy`` (a dense array), ``.npz`` (the array under ``regressor``, or the only array it holds, or a
``scipy.sparse.save_npz`` matrix); shape (17, V) in COCO17 order (:data:`ringcap.joints.COCO17`) or (25, V) in
OpenPose BODY_25 order (its neck, mid-hip and feet rows are dropped), V the body model's vertices.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import scipy.sparse

from ringcap.errors import ConfigError
from ringcap.joints import BODY25_TO_COCO17, COCO17

LAYOUTS = ("read: a .npy array, or a .npz holding it under 'regressor' (or as its only array) or written by "
           "scipy.sparse.save_npz; shape (17, V) in COCO17 order or (25, V) in OpenPose BODY_25 order, V the body "
           "model's vertices, each row's weights summing to 1")
ROW_SUM_TOLERANCE = 1e-3
NUM_BODY25 = 25


def load_keypoint_regressor(
    path: str | os.PathLike[str], num_vertices: int, *, rest_vertices: np.ndarray | None = None
) -> np.ndarray:
    """Read a keypoint table and return it as the body model's COCO17 regressor.

    Args:
        path: ``.npy`` or ``.npz`` file (layouts in the module docstring).
        num_vertices: V, the vertices of the body model the table is for.
        rest_vertices: (V, 3) m, the model's rest mesh (SMPL's frame: Y up, left +X); when given, the table's
            keypoints on it must lie as a body's do (:func:`check_rest_layout`), which catches a table in another
            order (e.g. OpenPose BODY_25B, also 25 rows, read as BODY_25).

    Returns:
        (17, V) float64, row k the vertex weights of COCO17 keypoint k (rows sum to 1; weights may be negative).

    Raises:
        ConfigError: missing or unreadable file, unknown suffix, shape not (17 | 25, V), V not the model's,
            NaN / inf weights, a row whose weights do not sum to 1 within 1e-3, or keypoints out of a body's
            layout on ``rest_vertices`` (the message names the file).
    """
    path = Path(path)
    if not path.is_file():
        raise _error(path, "the file does not exist")
    if path.suffix == ".npy":
        table = _read_npy(path)
    elif path.suffix == ".npz":
        table = _read_npz(path)
    else:
        raise _error(path, f"unknown suffix {path.suffix!r}, expected .npy or .npz")
    coco = _to_coco17(table, path, num_vertices)
    if rest_vertices is not None:
        check_rest_layout(coco @ np.asarray(rest_vertices, dtype=np.float64), path)
    return coco


# Keypoint groups from the top of the rest body down (arms left out: their height depends on the rest pose), and
# the left/right pairs (left = +X in the body's frame).
_TOP_DOWN = (("face", ("nose", "left_eye", "right_eye", "left_ear", "right_ear")),
             ("shoulders", ("left_shoulder", "right_shoulder")), ("hips", ("left_hip", "right_hip")),
             ("knees", ("left_knee", "right_knee")), ("ankles", ("left_ankle", "right_ankle")))
_SIDES = ("eye", "ear", "shoulder", "elbow", "wrist", "hip", "knee", "ankle")


def check_rest_layout(points: np.ndarray, path: str | os.PathLike[str]) -> None:
    """(17, 3) m COCO17 keypoints on the rest mesh (Y up, left +X): ConfigError unless face, shoulders, hips, knees
    and ankles lie one group below the other and each left keypoint lies left (+X) of its right one."""
    y = {name: float(points[COCO17.index(name), 1]) for name in COCO17}
    for (upper, up_names), (lower, low_names) in zip(_TOP_DOWN, _TOP_DOWN[1:]):
        if min(y[n] for n in up_names) <= max(y[n] for n in low_names):
            raise _error(Path(path), f"on the body model's rest mesh the {upper} keypoints are not all above the "
                                     f"{lower}: its rows are not in COCO17 / BODY_25 order")
    for part in _SIDES:
        left, right = points[COCO17.index(f"left_{part}")], points[COCO17.index(f"right_{part}")]
        if left[0] <= right[0]:
            raise _error(Path(path), f"on the body model's rest mesh left_{part} is not left (+X) of right_{part}: "
                                     "its rows are not in COCO17 / BODY_25 order (left and right swapped?)")


def _error(path: Path, cause: str) -> ConfigError:
    return ConfigError(f"keypoint regressor file {path}: {cause} ({LAYOUTS})")


def _as_float(array: object, path: Path) -> np.ndarray:
    if scipy.sparse.issparse(array):
        array = scipy.sparse.csr_matrix(array).toarray()
    try:
        return np.asarray(array, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _error(path, f"not a numeric array ({exc})") from exc


def _check_header(path: Path, magic: bytes, kind: str) -> None:
    """np.load takes a file with neither header for a pickle: say what the file is not instead."""
    with open(path, "rb") as fh:
        if fh.read(len(magic)) != magic:
            raise _error(path, f"not a readable {kind} (no {kind} header)")


def _unreadable(path: Path, kind: str, exc: Exception) -> ConfigError:
    if "pickle" in str(exc):  # object arrays need pickle: refused, as for body model files
        return _error(path, f"unreadable without pickle ({exc})")
    return _error(path, f"not a readable {kind} ({exc})")


def _read_npy(path: Path) -> np.ndarray:
    _check_header(path, b"\x93NUMPY", ".npy")
    try:
        return _as_float(np.load(path, allow_pickle=False), path)
    except (ValueError, OSError, EOFError) as exc:
        raise _unreadable(path, ".npy", exc) from exc


def _read_npz(path: Path) -> np.ndarray:
    _check_header(path, b"PK", ".npz")
    try:
        with np.load(path, allow_pickle=False) as npz:
            keys = list(npz.files)
            if "format" in keys and "shape" in keys:  # scipy.sparse.save_npz
                return _as_float(scipy.sparse.load_npz(path), path)
            if "regressor" in keys:
                return _as_float(npz["regressor"], path)
            if len(keys) == 1:
                return _as_float(npz[keys[0]], path)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise _unreadable(path, ".npz", exc) from exc
    raise _error(path, f"holds arrays {keys}, none named 'regressor'" if keys else "holds no arrays")


def _to_coco17(table: np.ndarray, path: Path, num_vertices: int) -> np.ndarray:
    """Validate a (17 | 25, V) table and return its (17, V) COCO17 rows."""
    if table.ndim != 2 or table.shape[0] not in (len(COCO17), NUM_BODY25):
        raise _error(path, f"shape {table.shape}, expected (17, V) or (25, V)")
    if table.shape[1] != num_vertices:
        raise _error(path, f"{table.shape[1]} columns, but the body model has {num_vertices} vertices")
    if not np.all(np.isfinite(table)):
        raise _error(path, "holds NaN or infinite weights")
    if table.shape[0] == NUM_BODY25:
        rows = np.asarray(BODY25_TO_COCO17, dtype=np.int64)
    else:
        rows = np.arange(len(COCO17))
    coco = table[rows]
    sums = coco.sum(axis=1)
    bad = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOLERANCE)
    if bad.size:
        named = ", ".join(f"{COCO17[k]} (row {rows[k]}) sums to {sums[k]:.6g}" for k in bad)
        raise _error(path, f"rows not summing to 1 within {ROW_SUM_TOLERANCE:g}: {named}")
    return coco
