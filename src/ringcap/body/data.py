"""The body model's arrays (SMPL layout) and the ringcap ``.npz`` file that stores them.

The ringcap file is an SMPL-style ``.npz``: the keys of the official ``SMPL_*.npz`` files (``v_template``,
``shapedirs``, ``posedirs``, ``J_regressor``, ``weights``, ``kintree_table``, ``f``) plus ``coco_regressor``,
``name``, ``gender`` and ``ringcap_body_format``. Readers of official SMPL ``.npz`` files (e.g. ``body-models``)
read it as they read SMPL.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ringcap.errors import ConfigError
from ringcap.io.atomic import atomic_path
from ringcap.joints import SMPL24_PARENTS

FORMAT_VERSION = 1
NUM_JOINTS = 24
NUM_POSE_FEATURES = 9 * (NUM_JOINTS - 1)  # 207: (R - I) of the 23 non-root joints


@dataclass(frozen=True, eq=False)
class BodyModelData:
    """A linear-blend-skinned body in SMPL layout; float64 arrays unless noted, lengths in metres.

    Canonical body frame (SMPL's): Y up, the body faces +Z, its left side is +X.

    Attributes:
        v_template: (V, 3) m, rest vertices (T-pose) of the mean shape.
        shapedirs: (V, 3, S) m per unit beta, S >= 10.
        posedirs: (V, 3, 207) m per unit of (R - I) of joints 1..23 (zeros when the model has no pose blend).
        J_regressor: (24, V) joint locations as vertex combinations (rows sum to 1).
        weights: (V, 24) skinning weights (rows sum to 1).
        parents: (24,) int64, parent joint index, -1 for the root (from ``kintree_table``).
        faces: (F, 3) int32 vertex indices.
        coco_regressor: (17, V) COCO17 keypoints as vertex combinations (rows sum to 1).
        name: where the model came from (file stem or ``"ringcap-anny"``).
        gender: ``"neutral"``, ``"male"`` or ``"female"``.
    """

    v_template: np.ndarray
    shapedirs: np.ndarray
    posedirs: np.ndarray
    J_regressor: np.ndarray
    weights: np.ndarray
    parents: np.ndarray
    faces: np.ndarray
    coco_regressor: np.ndarray
    name: str
    gender: str

    @property
    def num_vertices(self) -> int:
        return int(self.v_template.shape[0])

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[2])

    @property
    def has_pose_blend(self) -> bool:
        return bool(np.any(self.posedirs))

    def validate(self) -> None:
        """Raise ConfigError naming the model and the first inconsistent array."""
        v = self.num_vertices
        expect = {
            "v_template": (v, 3),
            "posedirs": (v, 3, NUM_POSE_FEATURES),
            "J_regressor": (NUM_JOINTS, v),
            "weights": (v, NUM_JOINTS),
            "parents": (NUM_JOINTS,),
            "coco_regressor": (17, v),
        }
        for key, shape in expect.items():
            got = getattr(self, key).shape
            if got != shape:
                raise ConfigError(f"body model {self.name!r}: {key} has shape {got}, expected {shape}")
        if self.shapedirs.ndim != 3 or self.shapedirs.shape[:2] != (v, 3):
            raise ConfigError(f"body model {self.name!r}: shapedirs has shape {self.shapedirs.shape}, "
                              f"expected ({v}, 3, S)")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or self.faces.min() < 0 or self.faces.max() >= v:
            raise ConfigError(f"body model {self.name!r}: faces are not (F, 3) indices into {v} vertices")
        later = np.arange(1, NUM_JOINTS)
        if self.parents[0] != -1 or np.any(self.parents[1:] >= later) or np.any(self.parents[1:] < 0):
            raise ConfigError(f"body model {self.name!r}: parents {self.parents.tolist()} are not a tree rooted at 0 "
                              "with parents before children")
        for key in ("weights",):
            if not np.allclose(getattr(self, key).sum(axis=1), 1.0, atol=1e-4):
                raise ConfigError(f"body model {self.name!r}: rows of {key} do not sum to 1")
        for key in ("J_regressor", "coco_regressor"):
            if not np.allclose(getattr(self, key).sum(axis=1), 1.0, atol=1e-3):
                raise ConfigError(f"body model {self.name!r}: rows of {key} do not sum to 1")


def make_body_model_data(
    *,
    v_template: np.ndarray,
    shapedirs: np.ndarray,
    J_regressor: np.ndarray,
    weights: np.ndarray,
    kintree_table: np.ndarray | None,
    faces: np.ndarray,
    coco_regressor: np.ndarray,
    posedirs: np.ndarray | None = None,
    name: str,
    gender: str,
) -> BodyModelData:
    """Assemble a validated BodyModelData from raw arrays (any float dtype; dense or scipy.sparse regressors).

    ``kintree_table`` is SMPL's (2, 24) table (row 0: parents, root entry any value); None means SMPL's tree.
    ``posedirs`` None means no pose blend (zeros).
    """
    v_template = _dense(v_template).reshape(-1, 3)
    v = v_template.shape[0]
    shapedirs = _dense(shapedirs)
    if shapedirs.ndim == 2:  # some exports flatten (V*3, S)
        shapedirs = shapedirs.reshape(v, 3, -1)
    posedirs = np.zeros((v, 3, NUM_POSE_FEATURES)) if posedirs is None else _dense(posedirs).reshape(v, 3, -1)
    if kintree_table is None:
        parents = np.asarray(SMPL24_PARENTS, dtype=np.int64)
    else:
        parents = np.asarray(kintree_table, dtype=np.int64).reshape(2, -1)[0].copy()
        parents[0] = -1
    data = BodyModelData(
        v_template=v_template,
        shapedirs=shapedirs,
        posedirs=posedirs,
        J_regressor=_dense(J_regressor),
        weights=_dense(weights),
        parents=parents,
        faces=np.asarray(faces, dtype=np.int32).reshape(-1, 3),
        coco_regressor=_dense(coco_regressor),
        name=name,
        gender=gender,
    )
    data.validate()
    return data


def kintree_table(parents: np.ndarray) -> np.ndarray:
    """(24,) parents -> SMPL's (2, 24) int64 kintree_table (root parent written as 2**32 - 1, as official files)."""
    table = np.stack([np.asarray(parents, dtype=np.int64), np.arange(len(parents), dtype=np.int64)])
    table[0, 0] = 2**32 - 1
    return table


def save_body_model(data: BodyModelData, path: str | Path, *, float_dtype: type = np.float32) -> Path:
    """Write ``data`` as a compressed SMPL-style ringcap ``.npz`` (atomically); returns the path.

    Arrays are stored as ``float_dtype`` (float32 keeps the shipped file small; loading returns float64).
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise ConfigError(f"body model file {path}: expected a .npz path")
    data.validate()
    arrays: dict[str, Any] = {  # Any: savez's **kwds share the signature with allow_pickle: bool
        "v_template": data.v_template.astype(float_dtype),
        "shapedirs": data.shapedirs.astype(float_dtype),
        "posedirs": data.posedirs.astype(float_dtype),
        "J_regressor": data.J_regressor.astype(float_dtype),
        "weights": data.weights.astype(float_dtype),
        "kintree_table": kintree_table(data.parents),
        "f": data.faces.astype(np.int32),
        "coco_regressor": data.coco_regressor.astype(float_dtype),
        "name": np.array(data.name),
        "gender": np.array(data.gender),
        "ringcap_body_format": np.array(FORMAT_VERSION),
    }
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return path


def _dense(array: object) -> np.ndarray:
    """numpy float64 array from a dense array, a scipy.sparse matrix or a chumpy shim."""
    if hasattr(array, "toarray"):
        array = array.toarray()
    return np.asarray(array, dtype=np.float64)
