"""Ground-truth tables of a synthetic bout (written by ``ringcap.synth``), their Arrow schemas and mask codec.

All tables are written with :func:`ringcap.io.parquet.write_table` (metadata: ``kind``, bout, fps, joint names,
units). World frame metres, Z up. ``person`` is the boxer index (0 red corner, 1 blue corner); a bout with other
people (a referee, people outside the ropes) gives them the ids after the boxers' and every table a ``role`` column
(``dictionary<int32, string>``: 'boxer', 'referee' or 'other'); a table without it holds boxers only. Their
``action`` is 'stand', 'walk' or (the referee stepping between the boxers) 'break'.

``kind = "gt_smpl"`` — one row per bout frame and person:

==================  ==================================  =========================================================
frame               int32                               bout frame (the synchronized timeline, 0-based)
person              int8                                boxer index
global_orient       fixed_size_list<float32>[3]         SMPL root axis-angle, rad (canonical body -> Z-up world)
body_pose           fixed_size_list<float32>[69]        SMPL body pose, 23 joints x axis-angle, rad
transl              fixed_size_list<float64>[3]         SMPL translation, m
betas               fixed_size_list<float32>[B]         shape coefficients of the shipped body model
action              dictionary<int32, string>           what the boxer does ('guard', 'step', 'jab', 'slip', ...)
left_foot_planted   bool                                the left foot is on the floor and not moving
right_foot_planted  bool                                the right foot is on the floor and not moving
clinch              bool                                the boxers are in a clinch (body contact allowed)
==================  ==================================  =========================================================

``kind = "gt_joints3d"`` — one row per bout frame and person: ``frame`` int32, ``person`` int8, ``smpl24_m``
fixed_size_list<float64>[72] (24 joints x (x, y, z), SMPL24 order), ``coco17_m`` fixed_size_list<float64>[51]
(17 keypoints x (x, y, z), COCO17 order, regressed from the mesh).

``kind = "gt_keypoints2d"`` — one row per camera, video frame and person:

==================  ==================================  =========================================================
frame               int32                               frame index in *that camera's video* (0 = its first)
bout_frame          int32                               bout frame shown: ``frame + frame_offset`` of the camera
camera              dictionary<int32, string>           camera name
person              int8                                boxer index
x_px, y_px          fixed_size_list<float64>[17]        COCO17 keypoints in the distorted image, px (pixel-centre
                                                        origin as OpenCV); NaN behind the camera
depth_m             fixed_size_list<float32>[17]        keypoint depth along the optical axis, m
visible             fixed_size_list<bool>[17]           inside the image and not hidden (see below)
occluded_by         fixed_size_list<int8>[17]           -1 visible; -2 outside the image; person id of the
                                                        occluder (own id: self-occluded); 127 scenery (ropes, posts)
box_x0_px ...       float32 (box_x0/y0/x1/y1_px)        box of the person's mask, pixel *edges* (x1 = last col + 1
                                                        - 0.5); NaN when the person is not in view
mask_area_px        int32                               pixels of the mask
mask_rle            string                              COCO compressed RLE of the (H, W) mask (column-major)
==================  ==================================  =========================================================

A keypoint is visible when it projects inside the image and the rendered pixel there belongs to its own person
(self-occlusion by a limb in front of it by more than ``SELF_OCCLUSION_M`` makes it self-occluded) or nothing
rendered there is in front of it.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from pycocotools import mask as coco_mask

from ringcap.errors import StageError
from ringcap.io.parquet import read_metadata, write_table
from ringcap.joints import COCO17, SMPL24

KIND_SMPL, KIND_JOINTS3D, KIND_KEYPOINTS2D = "gt_smpl", "gt_joints3d", "gt_keypoints2d"
ROLE_BOXER, ROLE_REFEREE, ROLE_OTHER = "boxer", "referee", "other"
ROLES = (ROLE_BOXER, ROLE_REFEREE, ROLE_OTHER)
IN_RING = (ROLE_BOXER, ROLE_REFEREE)  # the persons tracking, association and triangulation keep
ROLE_FIELD = pa.field("role", pa.dictionary(pa.int32(), pa.string()))  # optional last column of every table
OCCLUDED_OUTSIDE, OCCLUDED_SCENERY, VISIBLE = -2, 127, -1
BOX_COLUMNS = ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")


def smpl_schema(n_betas: int) -> pa.Schema:
    return pa.schema([
        ("frame", pa.int32()), ("person", pa.int8()),
        ("global_orient", pa.list_(pa.float32(), 3)), ("body_pose", pa.list_(pa.float32(), 69)),
        ("transl", pa.list_(pa.float64(), 3)), ("betas", pa.list_(pa.float32(), n_betas)),
        ("action", pa.dictionary(pa.int32(), pa.string())),
        ("left_foot_planted", pa.bool_()), ("right_foot_planted", pa.bool_()), ("clinch", pa.bool_()),
    ])


JOINTS3D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person", pa.int8()),
    ("smpl24_m", pa.list_(pa.float64(), 3 * len(SMPL24))), ("coco17_m", pa.list_(pa.float64(), 3 * len(COCO17))),
])

KEYPOINTS2D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("bout_frame", pa.int32()), ("camera", pa.dictionary(pa.int32(), pa.string())),
    ("person", pa.int8()),
    ("x_px", pa.list_(pa.float64(), 17)), ("y_px", pa.list_(pa.float64(), 17)),
    ("depth_m", pa.list_(pa.float32(), 17)), ("visible", pa.list_(pa.bool_(), 17)),
    ("occluded_by", pa.list_(pa.int8(), 17)),
    *[(name, pa.float32()) for name in BOX_COLUMNS],
    ("mask_area_px", pa.int32()), ("mask_rle", pa.string()),
])


def _fixed(values: np.ndarray, width: int, dtype: pa.DataType) -> pa.FixedSizeListArray:
    flat = np.ascontiguousarray(values).reshape(-1)
    return pa.FixedSizeListArray.from_arrays(pa.array(flat, type=dtype), width)


def fixed_list_to_numpy(column: pa.ChunkedArray | pa.Array, shape: tuple[int, ...]) -> np.ndarray:
    """A fixed_size_list column -> (rows, *shape) numpy array."""
    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    return arr.flatten().to_numpy(zero_copy_only=False).reshape((len(arr),) + shape)


def _with_role(table: pa.Table, role: Any) -> pa.Table:
    """``table`` with the ``role`` column (R,) str appended (None: unchanged)."""
    if role is None:
        return table
    unknown = set(role) - set(ROLES)
    if unknown:
        raise StageError(f"unknown ground-truth role(s) {sorted(unknown)}; known: {', '.join(ROLES)}")
    return table.append_column(ROLE_FIELD, pa.array(list(role), pa.string()).dictionary_encode())


def roles_of(table: pa.Table) -> np.ndarray:
    """(R,) str role of each row of a ground-truth table ('boxer' everywhere when it has no ``role`` column)."""
    if "role" not in table.schema.names:
        return np.full(table.num_rows, ROLE_BOXER, dtype=object)
    return table.column("role").cast(pa.string()).to_numpy(zero_copy_only=False)


def smpl_table(frame: np.ndarray, person: np.ndarray, global_orient: np.ndarray, body_pose: np.ndarray,
               transl: np.ndarray, betas: np.ndarray, action: np.ndarray, planted: np.ndarray,
               clinch: np.ndarray, role: np.ndarray | None = None) -> pa.Table:
    """Rows R: frame (R,), person (R,), global_orient (R, 3), body_pose (R, 23, 3), transl (R, 3) m, betas (R, B),
    action (R,) str, planted (R, 2) bool [left, right], clinch (R,) bool, optional role (R,) str -> the ``gt_smpl``
    table."""
    n_betas = betas.shape[1]
    return _with_role(pa.Table.from_arrays([
        pa.array(frame, pa.int32()), pa.array(person, pa.int8()),
        _fixed(global_orient, 3, pa.float32()), _fixed(body_pose, 69, pa.float32()), _fixed(transl, 3, pa.float64()),
        _fixed(betas, n_betas, pa.float32()), pa.array(list(action), pa.string()).dictionary_encode(),
        pa.array(planted[:, 0]), pa.array(planted[:, 1]), pa.array(clinch),
    ], schema=smpl_schema(n_betas)), role)


def joints3d_table(frame: np.ndarray, person: np.ndarray, smpl24_m: np.ndarray, coco17_m: np.ndarray,
                   role: np.ndarray | None = None) -> pa.Table:
    """frame (R,), person (R,), smpl24_m (R, 24, 3) m, coco17_m (R, 17, 3) m, optional role (R,) str -> the
    ``gt_joints3d`` table."""
    return _with_role(pa.Table.from_arrays([
        pa.array(frame, pa.int32()), pa.array(person, pa.int8()),
        _fixed(smpl24_m, 72, pa.float64()), _fixed(coco17_m, 51, pa.float64()),
    ], schema=JOINTS3D_SCHEMA), role)


def keypoints2d_table(columns: Mapping[str, Any]) -> pa.Table:
    """Columns by name (frame, bout_frame, camera (str), person (R,); x_px, y_px, depth_m, visible, occluded_by
    (R, 17); box_*_px (R,); mask_area_px (R,); mask_rle (R,) str; optionally role (R,) str) -> the
    ``gt_keypoints2d`` table."""
    arrays = []
    for field in KEYPOINTS2D_SCHEMA:
        value = columns[field.name]
        if pa.types.is_fixed_size_list(field.type):
            arrays.append(_fixed(np.asarray(value), 17, field.type.value_type))
        elif pa.types.is_dictionary(field.type):
            arrays.append(pa.array(list(value), pa.string()).dictionary_encode())
        else:
            arrays.append(pa.array(value, field.type))
    return _with_role(pa.Table.from_arrays(arrays, schema=KEYPOINTS2D_SCHEMA), columns.get("role"))


def write_ground_truth(table: pa.Table, path: str | os.PathLike[str], kind: str, extra: Mapping[str, Any]) -> None:
    """Write one ground-truth table (atomic, with ringcap metadata); ``extra`` adds bout, fps, units."""
    names = {KIND_SMPL: {"joint_names": list(SMPL24)}, KIND_JOINTS3D: {"smpl24": list(SMPL24), "coco17": list(COCO17)},
             KIND_KEYPOINTS2D: {"joint_names": list(COCO17)}}
    if kind not in names:
        raise StageError(f"unknown ground-truth kind {kind!r} for {path}")
    write_table(table, path, kind=kind, extra={**names[kind], **dict(extra)})


def read_ground_truth(path: str | os.PathLike[str], kind: str,
                      roles: tuple[str, ...] | None = (ROLE_BOXER,)) -> pa.Table:
    """Read a ground-truth table, checking its ``kind``: the rows of persons whose role is in ``roles`` (default
    the boxers: the stages and their metrics know no other role yet), every row with ``roles=None``."""
    found = read_metadata(path).get("kind")
    if found != kind:
        raise StageError(f"{path}: expected a {kind!r} table, found {found!r}")
    table = pq.read_table(path)
    if roles is None:
        return table
    keep = np.isin(roles_of(table), list(roles))
    return table if keep.all() else table.filter(pa.array(keep))


def encode_mask(mask: np.ndarray) -> str:
    """(H, W) bool mask -> COCO compressed RLE counts string (decode with :func:`decode_mask`)."""
    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    return rle["counts"].decode("ascii")


def decode_mask(counts: str, height: int, width: int) -> np.ndarray:
    """COCO compressed RLE counts of an (H, W) mask -> (H, W) bool."""
    return coco_mask.decode({"size": [int(height), int(width)], "counts": counts.encode("ascii")}).astype(bool)


def mask_box(mask: np.ndarray) -> tuple[float, float, float, float]:
    """(H, W) bool -> (x0, y0, x1, y1) px at pixel edges; NaNs for an empty mask."""
    cols = np.nonzero(mask.any(axis=0))[0]
    rows = np.nonzero(mask.any(axis=1))[0]
    if len(cols) == 0:
        return np.nan, np.nan, np.nan, np.nan
    return cols[0] - 0.5, rows[0] - 0.5, cols[-1] + 0.5, rows[-1] + 0.5
