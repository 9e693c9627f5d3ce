"""The contract of every table kind ringcap writes: Arrow schema, column docs, metadata keys, writer and reader.

One registry, :data:`TABLES` (kind -> :class:`TableSpec`), is the single reference for

- the writers (:func:`write`, on top of :func:`ringcap.io.parquet.write_table`; the stages' ``to_table`` methods
  build their tables with the schemas defined here),
- the readers: :func:`read` (``(table, metadata)`` after checking the file's kind and columns: the one place that
  does "read metadata + read table + check kind") and :func:`load` (the typed object of the kinds that have one:
  ``Keypoints2D``, ``Association``, ``Tracks``, ``Joints3D``, ``SMPLFit``),
- :func:`validate_table` (a dataset file against its kind's schema and required metadata),
- docs/formats.md, whose table section is :func:`formats_markdown` (``python -m ringcap.io.tables`` rewrites it;
  a test keeps the committed file equal to it).

Metadata lives under the Parquet key ``ringcap`` as JSON (:mod:`ringcap.io.parquet`). This module imports no stage
package (they import it), so every stage, export and QA can use it without import cycles.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io import ground_truth as gt
from ringcap.io.parquet import METADATA_KEY, read_metadata, write_table
from ringcap.joints import COCO17, SMPL24

# Keys write_table puts in every file, then the ones every table of the dataset must carry.
BASE_METADATA = ("kind", "schema_version", "ringcap_version", "world_frame")
STAGE_METADATA = BASE_METADATA + ("bout", "camset", "cameras", "fps", "units", "config_hash")
GROUND_TRUTH_METADATA = BASE_METADATA + ("bout", "fps", "units", "seed")
TRACKS_METADATA = BASE_METADATA + ("bout", "camera", "fps", "frame_offset", "n_frames", "bad_frames", "detector",
                                   "config_hash")

METADATA_DOC: dict[str, str] = {
    "kind": "table kind (this registry's key)",
    "schema_version": "version of the column layout (ringcap.io.parquet.SCHEMA_VERSION)",
    "ringcap_version": "ringcap version that wrote the file",
    "world_frame": "always \"metres, Z up\"",
    "bout": "bout id (the sheet's bout_id)",
    "camset": "camera set name (config camera_sets)",
    "cameras": "camera names of the camera set, in rig order (bit c of views_mask = cameras[c])",
    "camera": "camera name (per-camera stage files)",
    "fps": "frame rate of the bout timeline, Hz",
    "units": "unit of each dimensional column (mapping column -> unit; ground truth: one string)",
    "config_hash": "16 hex digits: hash of the settings of the stage that wrote the table",
    "joint_names": "joint order of the per-joint columns (COCO17 or SMPL24)",
    "foot_names": "order of the per-foot-keypoint columns (feet2d: big toe, small toe, heel; left then right)",
    "source_codes": "meaning of the joints3d source codes (missing 0, triangulated 1, spline 2, ekf 3)",
    "image_coordinates": "\"distorted\": pixel coordinates as in the video (apply the calibration to undistort)",
    "source": "where the 2D evidence came from (\"imported\", \"ground_truth+noise\", a detector)",
    "seed": "random seed of the synthetic bout",
    "smpl24": "SMPL24 joint order (gt_joints3d smpl24_m)",
    "coco17": "COCO17 joint order (gt_joints3d coco17_m)",
    "body_model": "name of the body model the parameters drive (\"ringcap-anny\" = the shipped one)",
    "frame_offset": "video frame i of the camera shows bout frame i + frame_offset",
    "n_frames": "video frames read",
    "bad_frames": "indices of undecodable video frames (skipped)",
    "detector": "path of the person detector model",
}


@dataclass(frozen=True)
class ColumnDoc:
    """Unit ("" for unitless) and meaning of one column."""

    unit: str
    doc: str


@dataclass(frozen=True)
class TableSpec:
    """One table kind: Arrow schema, per-column docs, required metadata keys, fixed metadata values.

    ``variable_width`` names fixed_size_list columns whose width may vary (e.g. betas: the body model's count);
    ``optional`` names columns a file may lack (its doc says what their absence means); ``fixed_metadata`` are
    values a key must have (joint orders). ``scope`` says what one file covers.
    ``reader`` (``"module:function"``, path -> typed object) is the kind's typed reader, imported on use by
    :func:`load`; ``in_dataset`` says whether the kind is a table of ``results/dataset/``.
    """

    kind: str
    title: str
    scope: str
    schema: pa.Schema
    columns: Mapping[str, ColumnDoc]
    required_metadata: tuple[str, ...]
    fixed_metadata: Mapping[str, object]
    variable_width: tuple[str, ...] = ()
    provisional: bool = False
    reader: str | None = None
    in_dataset: bool = True
    optional: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if list(self.columns) != self.schema.names:
            raise ValueError(f"table spec {self.kind!r}: documented columns {list(self.columns)} differ from the "
                             f"schema's {self.schema.names}")


def _coco(name: str, t: pa.DataType) -> tuple[str, pa.DataType]:
    return name, pa.list_(t, len(COCO17))


BOX_COLUMNS = ("box_x0_px", "box_y0_px", "box_x1_px", "box_y1_px")
_CAMERA_TYPE = pa.dictionary(pa.int32(), pa.string())

# The 2D stages' table (ringcap.io.keypoints2d.Keypoints2D.to_table).
KEYPOINTS2D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("camera", _CAMERA_TYPE), ("track_id", pa.int32()),
    _coco("x_px", pa.float32()), _coco("y_px", pa.float32()), _coco("confidence", pa.float32()),
    *[(name, pa.float32()) for name in BOX_COLUMNS],
])

# Foot keypoints of imported 2D sources that carry them (OpenPose BODY_25 / BODY_25B), in this order
# (ringcap.io.feet2d.Feet2D.to_table): one row per row of the camera's keypoints2d table.
FOOT6: tuple[str, ...] = ("left_big_toe", "left_small_toe", "left_heel", "right_big_toe", "right_small_toe",
                          "right_heel")
FEET2D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("camera", _CAMERA_TYPE), ("track_id", pa.int32()),
    *[(name, pa.list_(pa.float32(), len(FOOT6))) for name in ("x_px", "y_px", "confidence")],
])

# The association stage's table (ringcap.associate.result.Association.to_table).
ASSOCIATION_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person_id", pa.int32()), ("camera", _CAMERA_TYPE), ("row", pa.int64()),
    ("track_id", pa.int32()), ("n_views", pa.int32()), ("epipolar_error_px", pa.float32()),
    ("reprojection_error_px", pa.float32()),
])

# The track stage's per-camera table (ringcap.track.table.Tracks.to_table).
TRACKS_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("bout_frame", pa.int32()), ("camera", _CAMERA_TYPE), ("track_id", pa.int32()),
    *[(c, pa.float32()) for c in BOX_COLUMNS], ("score", pa.float32()), ("mask_rle", pa.string()),
])

# The triangulation's table (ringcap.triangulate.stage.Joints3D.to_table).
JOINTS3D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person_id", pa.int32()),
    _coco("x_m", pa.float32()), _coco("y_m", pa.float32()), _coco("z_m", pa.float32()),
    _coco("reproj_error_px", pa.float32()), _coco("n_views", pa.int8()), _coco("views_mask", pa.int32()),
    _coco("source", pa.int8()),
])
JOINTS3D_ROLE = pa.field("role", pa.string())  # present where the triangulation assigned roles
ROLE_COLUMN = JOINTS3D_ROLE  # the same optional column in the fit's and the physics' tables, from the joints3d's


def role_map(table: pa.Table) -> dict[int, str] | None:
    """{person id: role} from a table's optional :data:`ROLE_COLUMN` (joints3d, SMPL fit, physics), None where it
    has none."""
    if ROLE_COLUMN.name not in table.column_names:
        return None
    persons, roles = table.column("person_id").to_pylist(), table.column(ROLE_COLUMN.name).to_pylist()
    return {int(p): str(r) for p, r in zip(persons, roles)}


def with_role_column(table: pa.Table, roles: Mapping[int, str] | None) -> pa.Table:
    """``table`` (with a ``person_id`` column) with :data:`ROLE_COLUMN` appended from ``roles`` {person id: role};
    unchanged for None. A person id without a role is a :class:`StageError`."""
    if roles is None:
        return table
    ids = table.column("person_id").to_numpy().astype(np.int64)
    unknown = sorted(set(ids.tolist()) - set(roles))
    if unknown:
        raise StageError(f"no role for person id(s) {unknown} (roles known for {sorted(roles)})")
    return table.append_column(ROLE_COLUMN, pa.array([roles[int(i)] for i in ids], pa.string()))


def smpl_fit_schema(n_betas: int) -> pa.Schema:
    """The fitting stage's table (ringcap.fit.result.SMPLFit.to_table) for a body model of ``n_betas`` shapes."""
    return pa.schema([
        ("frame", pa.int32()), ("person_id", pa.int32()),
        ("betas", pa.list_(pa.float32(), n_betas)), ("global_orient", pa.list_(pa.float32(), 3)),
        ("body_pose", pa.list_(pa.float32(), 69)), ("transl", pa.list_(pa.float64(), 3)),
        ("joints_smpl24_m", pa.list_(pa.float32(), 3 * len(SMPL24))),
        ("joints_coco17_m", pa.list_(pa.float32(), 3 * len(COCO17))),
    ])


SMPL_FIT_SCHEMA = smpl_fit_schema(16)  # the registry's; betas' width is the body model's (variable_width)

# The physics stage's table (ringcap.physics.stage.to_table).
PHYSICS_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person_id", pa.int8()),
    ("qpos", pa.list_(pa.float64(), 70)), ("qvel", pa.list_(pa.float64(), 69)), ("ctrl", pa.list_(pa.float32(), 69)),
    ("smpl24_m", pa.list_(pa.float64(), 72)),
    ("residual_force_n", pa.float32()), ("residual_torque_nm", pa.float32()), ("penetration_mm", pa.float32()),
    ("floor_penetration_mm", pa.float32()), ("n_contacts", pa.int16()), ("lost", pa.bool_()),
    ("kinematic_penetration_mm", pa.float32()), ("kinematic_floor_penetration_mm", pa.float32()),
    ("feet_in_contact", pa.int8()), ("kinematic_feet_in_contact", pa.int8()),
])

_FRAME = ColumnDoc("frame", "frame index on the bout's synchronized timeline (0-based)")
_PERSON_ID = ColumnDoc("", "global person id, stable over the bout (from the association)")
_GT_PERSON = ColumnDoc("", "boxer index (0 red corner, 1 blue corner); other people after the boxers")
_GT_ROLE = ColumnDoc("", "'boxer', 'referee' or 'other' (outside the ropes); optional: absent = all boxers")
_ROLE_FROM_JOINTS3D = ColumnDoc("", "'boxer', 'referee' or 'other', the joints3d table's role of the person; "
                                   "optional: absent where the joints3d table has none (all boxers)")
_CAMERA = ColumnDoc("", "camera name (dictionary-encoded string)")
_BOX = {f"box_{c}_px": ColumnDoc("px", f"person box {c} (x0, y0 top-left, x1, y1 bottom-right)")
        for c in ("x0", "y0", "x1", "y1")}
_AXIS_ANGLE = "axis-angle (rotation vector)"

TABLES: dict[str, TableSpec] = {spec.kind: spec for spec in (
    TableSpec(
        "keypoints2d", "2D keypoints", "one camera (stage file) or one camera set (dataset partition)",
        KEYPOINTS2D_SCHEMA,
        {"frame": _FRAME, "camera": _CAMERA,
         "track_id": ColumnDoc("", "per-view track id; -1 = unknown (no tracker ran)"),
         "x_px": ColumnDoc("px", "distorted image x of each COCO17 joint; NaN where missing"),
         "y_px": ColumnDoc("px", "distorted image y of each COCO17 joint; NaN where missing"),
         "confidence": ColumnDoc("0..1", "detector confidence of each joint; 0 where missing or hidden (a box "
                                 "behind another person)"), **_BOX},
        STAGE_METADATA + ("joint_names", "image_coordinates", "source"), {"joint_names": list(COCO17)},
        reader="ringcap.io.keypoints2d:read_keypoints2d"),
    TableSpec(
        "feet2d", "2D foot keypoints (imported 2D source; stage file, not in the dataset)",
        "one camera: row i is row i of the camera's keypoints2d file", FEET2D_SCHEMA,
        {"frame": _FRAME, "camera": _CAMERA, "track_id": ColumnDoc("", "the keypoints2d row's track id"),
         "x_px": ColumnDoc("px", "distorted image x of each foot keypoint (foot_names); NaN where missing or where "
                           "the source has no feet (COCO-17, OpenPose COCO-18)"),
         "y_px": ColumnDoc("px", "distorted image y of each foot keypoint; NaN where missing"),
         "confidence": ColumnDoc("0..1", "detector confidence of each foot keypoint; 0 where missing")},
        BASE_METADATA + ("bout", "camera", "fps", "config_hash", "foot_names", "image_coordinates", "source"),
        {"foot_names": list(FOOT6)}, reader="ringcap.io.feet2d:read_feet2d", in_dataset=False),
    TableSpec(
        "tracks", "per-camera person tracks (video 2D source; stage file, not in the dataset)", "one camera",
        TRACKS_SCHEMA,
        {"frame": ColumnDoc("frame", "frame index in the camera's video (0 = its first)"),
         "bout_frame": ColumnDoc("frame", "bout timeline frame: frame + frame_offset of the camera"),
         "camera": _CAMERA, "track_id": ColumnDoc("", "per-view track id (>= 0), stable through occlusions"),
         **{k: ColumnDoc("px", v.doc + ", distorted image") for k, v in _BOX.items()},
         "score": ColumnDoc("0..1", "detector score; 0 = no detection: the person was hidden and the box is the "
                            "tracker's prediction or the interpolation between his detections around the gap"),
         "mask_rle": ColumnDoc("", "COCO RLE of the person's mask when a segmenter ran; null otherwise")},
        TRACKS_METADATA, {}, reader="ringcap.track.table:read_tracks", in_dataset=False),
    TableSpec(
        "association", "cross-view association", "one bout x camera set", ASSOCIATION_SCHEMA,
        {"frame": _FRAME, "person_id": _PERSON_ID, "camera": _CAMERA,
         "row": ColumnDoc("", "row index into the camera set's keypoints2d table (its cameras' files in order)"),
         "track_id": ColumnDoc("", "that row's per-view track id (-1 unknown)"),
         "n_views": ColumnDoc("views", "views of this person in this frame; 1 = 2D-only, not triangulated"),
         "epipolar_error_px": ColumnDoc("px", "mean epipolar cost to the person's other views; NaN with 1 view"),
         "reprojection_error_px": ColumnDoc("px", "reprojection error of the rough triangulation; NaN with 1 view")},
        STAGE_METADATA, {}, reader="ringcap.associate.result:read_association"),
    TableSpec(
        "joints3d", "triangulated 3D joints", "one bout x camera set", JOINTS3D_SCHEMA.append(JOINTS3D_ROLE),
        {"frame": _FRAME, "person_id": _PERSON_ID,
         "x_m": ColumnDoc("m", "world x of each COCO17 joint; NaN = missing"),
         "y_m": ColumnDoc("m", "world y of each COCO17 joint; NaN = missing"),
         "z_m": ColumnDoc("m", "world z (up) of each COCO17 joint; NaN = missing"),
         "reproj_error_px": ColumnDoc("px", "mean reprojection error over the views used (or seen)"),
         "n_views": ColumnDoc("views", "views used by the triangulation (0 for spline / EKF)"),
         "views_mask": ColumnDoc("bits", "bit c set = camera c of metadata cameras used"),
         "source": ColumnDoc("code", "0 missing, 1 triangulated, 2 spline-filled, 3 EKF"),
         "role": ColumnDoc("", "'boxer', 'referee' or 'other', from how the person moves (ringcap.triangulate."
                               "roles); optional: absent = all boxers")},
        STAGE_METADATA + ("joint_names", "source_codes"), {"joint_names": list(COCO17)},
        reader="ringcap.triangulate.table:read_joints3d", optional=("role",)),
    TableSpec(
        "smpl_fit", "SMPL fit", "one bout x camera set", SMPL_FIT_SCHEMA.append(ROLE_COLUMN),
        {"frame": _FRAME, "person_id": _PERSON_ID,
         "betas": ColumnDoc("", "shape coefficients of the body model (width = its shape components)"),
         "global_orient": ColumnDoc("rad", f"root {_AXIS_ANGLE}, canonical body frame -> Z-up world"),
         "body_pose": ColumnDoc("rad", f"23 joints x {_AXIS_ANGLE}, relative to the parent (SMPL24 order)"),
         "transl": ColumnDoc("m", "SMPL translation (posed pelvis = rest pelvis + transl)"),
         "joints_smpl24_m": ColumnDoc("m", "posed SMPL24 joints of the body model, 24 x (x, y, z), world frame"),
         "joints_coco17_m": ColumnDoc("m", "COCO17 keypoints regressed from the posed mesh, 17 x (x, y, z), world"),
         "role": _ROLE_FROM_JOINTS3D},
        STAGE_METADATA + ("joint_names", "body_model"), {"joint_names": list(SMPL24)},
        variable_width=("betas",), reader="ringcap.fit.result:read_smpl_fit", optional=("role",)),
    TableSpec(
        "physics", "physics: simulated states, controls and plausibility", "one bout x camera set",
        PHYSICS_SCHEMA.append(ROLE_COLUMN),
        {"frame": _FRAME, "person_id": _PERSON_ID,
         "qpos": ColumnDoc("m, rad", "MuJoCo qpos: root position (m), root quaternion (w, x, y, z), 63 hinge angles "
                           "(SMPL joints 1..21 x 3, ringcap.physics.humanoid.EULER_ORDER)"),
         "qvel": ColumnDoc("m/s, rad/s", "MuJoCo qvel: root linear (world), root angular (root frame), 63 hinge rates"),
         "ctrl": ColumnDoc("rad, 1", "63 position-servo targets (rad), 6 root residuals as fractions of their bound"),
         "smpl24_m": ColumnDoc("m", "simulated SMPL24 joints, 24 x (x, y, z), world frame"),
         "residual_force_n": ColumnDoc("N", "magnitude of the root residual force"),
         "residual_torque_nm": ColumnDoc("N m", "magnitude of the root residual torque"),
         "penetration_mm": ColumnDoc("mm", "deepest overlap with another person's geoms (MuJoCo contacts)"),
         "floor_penetration_mm": ColumnDoc("mm", "deepest geom point below the floor (MuJoCo contacts)"),
         "n_contacts": ColumnDoc("count", "touching geom pairs with other persons"),
         "lost": ColumnDoc("", "tracking lost here (the person was reset to the reference)"),
         "kinematic_penetration_mm": ColumnDoc("mm", "the kinematic fit's overlap with another person (capsules)"),
         "kinematic_floor_penetration_mm": ColumnDoc("mm", "the kinematic fit's depth below the floor (capsules)"),
         "feet_in_contact": ColumnDoc("count", "simulated foot joints (ankles, toes) within 5 cm of the floor"),
         "kinematic_feet_in_contact": ColumnDoc("count", "the fit's foot joints within 5 cm of the floor"),
         "role": _ROLE_FROM_JOINTS3D},
        STAGE_METADATA, {}, optional=("role",)),
    TableSpec(
        gt.KIND_SMPL, "ground-truth SMPL (synthetic bouts)", "one bout", gt.smpl_schema(16).append(gt.ROLE_FIELD),
        {"frame": _FRAME, "person": _GT_PERSON,
         "global_orient": ColumnDoc("rad", f"root {_AXIS_ANGLE}, canonical body frame -> Z-up world"),
         "body_pose": ColumnDoc("rad", f"23 joints x {_AXIS_ANGLE}, relative to the parent (SMPL24 order)"),
         "transl": ColumnDoc("m", "SMPL translation"),
         "betas": ColumnDoc("", "shape coefficients of the shipped body model"),
         "action": ColumnDoc("", "what the person does ('guard', 'step', 'jab', 'slip', ...; not a boxer: 'stand', "
                                 "'walk', the referee's 'break')"),
         "left_foot_planted": ColumnDoc("", "the left foot is on the floor and not moving"),
         "right_foot_planted": ColumnDoc("", "the right foot is on the floor and not moving"),
         "clinch": ColumnDoc("", "the boxers are in a clinch"), "role": _GT_ROLE},
        GROUND_TRUTH_METADATA + ("joint_names",), {"joint_names": list(SMPL24)}, variable_width=("betas",),
        optional=("role",)),
    TableSpec(
        gt.KIND_JOINTS3D, "ground-truth 3D joints (synthetic bouts)", "one bout",
        gt.JOINTS3D_SCHEMA.append(gt.ROLE_FIELD),
        {"frame": _FRAME, "person": _GT_PERSON,
         "smpl24_m": ColumnDoc("m", "24 SMPL24 joints x (x, y, z), world frame"),
         "coco17_m": ColumnDoc("m", "17 COCO17 keypoints x (x, y, z), regressed from the mesh"), "role": _GT_ROLE},
        GROUND_TRUTH_METADATA + ("smpl24", "coco17"), {"smpl24": list(SMPL24), "coco17": list(COCO17)},
        optional=("role",)),
    TableSpec(
        gt.KIND_KEYPOINTS2D, "ground-truth 2D keypoints and masks (synthetic bouts)", "one bout",
        gt.KEYPOINTS2D_SCHEMA.append(gt.ROLE_FIELD),
        {"frame": ColumnDoc("frame", "frame index in that camera's video (0 = its first)"),
         "bout_frame": _FRAME, "camera": _CAMERA, "person": _GT_PERSON,
         "x_px": ColumnDoc("px", "COCO17 keypoint x in the distorted image; NaN behind the camera"),
         "y_px": ColumnDoc("px", "COCO17 keypoint y in the distorted image; NaN behind the camera"),
         "depth_m": ColumnDoc("m", "keypoint depth along the optical axis"),
         "visible": ColumnDoc("", "inside the image and not hidden"),
         "occluded_by": ColumnDoc("", "-1 visible, -2 outside the image, occluder's person id, 127 scenery"),
         **{k: ColumnDoc("px", v.doc + ", at pixel edges") for k, v in _BOX.items()},
         "mask_area_px": ColumnDoc("px", "pixels of the person's mask"),
         "mask_rle": ColumnDoc("", "COCO compressed RLE of the (H, W) mask, column-major"), "role": _GT_ROLE},
        GROUND_TRUTH_METADATA + ("joint_names", "cameras"), {"joint_names": list(COCO17)}, optional=("role",)),
)}


DATASET_KINDS: tuple[str, ...] = tuple(k for k, s in TABLES.items() if s.in_dataset)


def spec(kind: str) -> TableSpec:
    """The registry entry of ``kind``; :class:`StageError` listing the known kinds otherwise."""
    if kind not in TABLES:
        raise StageError(f"unknown table kind {kind!r}; known: {', '.join(TABLES)}")
    return TABLES[kind]


def _type_ok(expected: pa.DataType, found: pa.DataType, variable_width: bool) -> bool:
    if pa.types.is_dictionary(expected):  # dictionary-encoded or plain strings both read back the same
        found_values = found.value_type if pa.types.is_dictionary(found) else found
        return found_values == expected.value_type
    if variable_width and pa.types.is_fixed_size_list(expected):
        return pa.types.is_fixed_size_list(found) and found.value_type == expected.value_type
    return found == expected


def column_problems(schema: pa.Schema, table_spec: TableSpec, *, per_column: bool = False) -> list[str]:
    """Missing or mistyped columns of ``schema`` against ``table_spec`` (extra columns are not a problem here);
    missing ones as one "lacks columns [...]" entry, or one entry each with ``per_column``."""
    missing = [f.name for f in table_spec.schema if f.name not in schema.names and f.name not in table_spec.optional]
    problems = ([f"column {name!r} is missing" for name in missing] if per_column else
                [f"{table_spec.kind} table lacks columns {missing}"] if missing else [])
    for field in table_spec.schema:
        if field.name in schema.names:
            found = schema.field(field.name).type
            if not _type_ok(field.type, found, field.name in table_spec.variable_width):
                problems.append(f"column {field.name!r} has type {type_name(found)}, "
                                f"expected {type_name(field.type)}")
    return problems


def schema_problems(schema: pa.Schema, metadata: Mapping[str, object], table_spec: TableSpec) -> list[str]:
    """Everything wrong with a dataset table's schema and ringcap metadata against ``table_spec`` (empty = valid):
    missing / mistyped / undocumented columns, missing required metadata, wrong fixed values, a bad fps."""
    problems = column_problems(schema, table_spec, per_column=True)
    extra = [n for n in schema.names if n not in table_spec.schema.names]
    if extra:
        problems.append(f"undocumented column(s) {extra}")
    missing = [k for k in table_spec.required_metadata if k not in metadata]
    if missing:
        problems.append(f"metadata lacks {missing}")
    for key, value in table_spec.fixed_metadata.items():
        if key in metadata and metadata[key] != value:
            problems.append(f"metadata {key!r} is {metadata[key]!r}, expected {value!r}")
    fps = metadata.get("fps")
    if "fps" in metadata and not (isinstance(fps, (int, float)) and fps > 0):
        problems.append(f"metadata fps is {fps!r}, expected a positive number")
    return problems


def write(table: pa.Table, path: str | os.PathLike[str], kind: str,
          metadata: Mapping[str, Any] | None = None) -> None:
    """Write a ``kind`` table atomically with its metadata, after checking its columns against the contract
    (a stage cannot write a table its readers would refuse)."""
    problems = column_problems(table.schema, spec(kind))
    if problems:
        raise StageError(f"{os.fspath(path)}: refusing to write a bad {kind!r} table: " + "; ".join(problems))
    write_table(table, path, kind=kind, extra=metadata)


def read(path: str | os.PathLike[str], kind: str, *, columns: Sequence[str] | None = None,
         bout: str | None = None) -> tuple[pa.Table, dict[str, Any]]:
    """A ``kind`` table and its ringcap metadata.

    Checks that the file is readable, that its metadata names ``kind`` (a file without ringcap metadata is judged
    by its columns alone) and that it has the kind's columns with their types; ``columns`` reads only those.
    Raises :class:`StageError` naming the file (and ``bout``) and the cause.
    """
    where = os.fspath(path)
    table_spec = spec(kind)
    try:
        meta = read_metadata(path)
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException, ValueError) as exc:
        raise StageError(f"cannot read {kind} table {where!r}: {exc}", bout=bout) from exc
    if meta.get("kind", kind) != kind:
        raise StageError(f"{where!r} holds a {meta.get('kind')!r} table, not {kind!r}", bout=bout)
    problems = column_problems(schema, table_spec)
    if problems:
        raise StageError(f"{where!r}: " + "; ".join(problems), bout=bout)
    try:
        table = pq.read_table(path, columns=list(columns) if columns is not None else None)
    except (OSError, pa.ArrowException) as exc:
        raise StageError(f"cannot read {kind} table {where!r}: {exc}", bout=bout) from exc
    return table, meta


def load(path: str | os.PathLike[str], kind: str) -> Any:
    """The typed object of a ``kind`` file (its spec's ``reader``), or ``(table, metadata)`` for kinds without one."""
    table_spec = spec(kind)
    if table_spec.reader is None:
        return read(path, kind)
    module, _, name = table_spec.reader.partition(":")
    return getattr(importlib.import_module(module), name)(path)


def validate_table(path: str | os.PathLike[str]) -> None:
    """Check a Parquet file against the registry entry of the kind its metadata names.

    Raises :class:`StageError` naming the file and listing every problem (unreadable file, no ringcap metadata,
    unknown kind, missing / mistyped / undocumented columns, missing metadata keys, wrong joint orders).
    """
    where = os.fspath(path)
    try:
        schema = pq.read_schema(path)
    except (OSError, pa.ArrowException) as exc:
        raise StageError(f"{where}: not a readable Parquet file ({exc})") from exc
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise StageError(f"{where}: no ringcap metadata (not written by ringcap.io.parquet.write_table)")
    try:
        metadata = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise StageError(f"{where}: ringcap metadata is not JSON ({exc})") from exc
    kind = metadata.get("kind")
    if kind not in TABLES:
        raise StageError(f"{where}: unknown table kind {kind!r}; known: {', '.join(TABLES)}")
    problems = schema_problems(schema, metadata, TABLES[kind])
    if problems:
        raise StageError(f"{where}: not a valid {kind!r} table: " + "; ".join(problems))


def type_name(t: pa.DataType, width: str | None = None) -> str:
    """Short Arrow type name as the docs write it: ``float32``, ``fixed_size_list<float32>[17]``,
    ``dictionary<int32, string>`` (``width`` replaces a list's size, e.g. ``"B"``)."""
    if pa.types.is_fixed_size_list(t):
        return f"fixed_size_list<{type_name(t.value_type)}>[{width or t.list_size}]"
    if pa.types.is_dictionary(t):
        return f"dictionary<{type_name(t.index_type)}, {type_name(t.value_type)}>"
    return {"float": "float32", "double": "float64", "halffloat": "float16"}.get(str(t), str(t))


def formats_markdown() -> str:
    """The per-table section of docs/formats.md, rendered from the registry."""
    out: list[str] = []
    for table_spec in TABLES.values():
        out += [f"### `{table_spec.kind}`: {table_spec.title}", "", f"One file covers {table_spec.scope}."
                + (" **Provisional**: the stage is being written." if table_spec.provisional else ""), "",
                "| column | Arrow type | unit | meaning |", "|---|---|---|---|"]
        for field in table_spec.schema:
            col = table_spec.columns[field.name]
            kind = type_name(field.type, "B" if field.name in table_spec.variable_width else None)
            out.append(f"| `{field.name}` | `{kind}` | {col.unit} | {col.doc} |")
        fixed = ", ".join(f"`{k}` = {'COCO17' if v == list(COCO17) else 'SMPL24' if v == list(SMPL24) else v}"
                          for k, v in table_spec.fixed_metadata.items())
        out += ["", "Required metadata: " + ", ".join(f"`{k}`" for k in table_spec.required_metadata)
                + (f"; fixed: {fixed}" if fixed else "") + ".", ""]
        if table_spec.reader:
            out += [f"Read with `ringcap.io.tables.load(path, \"{table_spec.kind}\")` "
                    f"(`{table_spec.reader.replace(':', '.')}`).", ""]
    out += ["### Metadata keys", "", "| key | meaning |", "|---|---|"]
    out += [f"| `{k}` | {v} |" for k, v in METADATA_DOC.items()]
    return "\n".join(out) + "\n"


FORMATS_BEGIN = "<!-- tables:begin (generated by ringcap.io.tables.formats_markdown; tests keep it equal) -->\n"
FORMATS_END = "<!-- tables:end -->"
_FORMATS_SECTION = re.compile(r"<!-- tables:begin[^\n]*-->\n.*?<!-- tables:end -->", re.S)


def render_formats_doc(doc: str) -> str:
    """``doc`` (docs/formats.md) with its generated table section replaced by :func:`formats_markdown`; the prose
    around it is kept. Raises ValueError when the section markers are absent."""
    if not _FORMATS_SECTION.search(doc):
        raise ValueError("docs/formats.md lacks the '<!-- tables:begin ... -->' ... '<!-- tables:end -->' section")
    return _FORMATS_SECTION.sub(lambda _: FORMATS_BEGIN + formats_markdown() + FORMATS_END, doc, count=1)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ringcap.io.tables [docs/formats.md]``: regenerate the table section of the formats doc."""
    args = list(sys.argv[1:] if argv is None else argv)
    path = Path(args[0] if args else "docs/formats.md")
    path.write_text(render_formats_doc(path.read_text(encoding="utf-8")), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
