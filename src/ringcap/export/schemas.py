"""The documented Arrow schema and required metadata of every per-bout table kind, and a validator.

One registry (:data:`TABLES`, kind -> :class:`TableSpec`) is the reference for docs/formats.md (its table
section is :func:`formats_markdown`, a test keeps the two equal) and for :func:`validate_table`. Column types come
from the writers' own schemas where those exist (``ringcap.io.keypoints2d.SCHEMA``, ...), so the registry cannot
drift from what the stages write without a test noticing.

Metadata lives under the Parquet key ``ringcap`` as JSON (:mod:`ringcap.io.parquet`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Mapping

import pyarrow as pa
import pyarrow.parquet as pq

from ringcap.associate.result import SCHEMA as ASSOCIATION_SCHEMA
from ringcap.errors import StageError
from ringcap.io import ground_truth as gt
from ringcap.io.keypoints2d import SCHEMA as KEYPOINTS2D_SCHEMA
from ringcap.io.parquet import METADATA_KEY
from ringcap.joints import COCO17, SMPL24
from ringcap.physics.stage import KIND as PHYSICS_KIND, PHYSICS_SCHEMA

# Keys write_table puts in every file, then the ones every table of the dataset must carry.
BASE_METADATA = ("kind", "schema_version", "ringcap_version", "world_frame")
STAGE_METADATA = BASE_METADATA + ("bout", "camset", "cameras", "fps", "units", "config_hash")
GROUND_TRUTH_METADATA = BASE_METADATA + ("bout", "fps", "units", "seed")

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
    "source_codes": "meaning of the joints3d source codes (missing 0, triangulated 1, spline 2, ekf 3)",
    "image_coordinates": "\"distorted\": pixel coordinates as in the video (apply the calibration to undistort)",
    "source": "where the 2D evidence came from (\"imported\", \"ground_truth+noise\", a detector)",
    "seed": "random seed of the synthetic bout",
    "smpl24": "SMPL24 joint order (gt_joints3d smpl24_m)",
    "coco17": "COCO17 joint order (gt_joints3d coco17_m)",
    "body_model": "name of the body model the parameters drive (\"ringcap-anny\" = the shipped one)",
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
    ``fixed_metadata`` are values a key must have (joint orders). ``scope`` says what one file covers.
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

    def __post_init__(self) -> None:
        if list(self.columns) != self.schema.names:
            raise ValueError(f"table spec {self.kind!r}: documented columns {list(self.columns)} differ from the "
                             f"schema's {self.schema.names}")


def _coco(name: str, t: pa.DataType) -> tuple[str, pa.DataType]:
    return name, pa.list_(t, len(COCO17))


JOINTS3D_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person_id", pa.int32()),
    _coco("x_m", pa.float32()), _coco("y_m", pa.float32()), _coco("z_m", pa.float32()),
    _coco("reproj_error_px", pa.float32()), _coco("n_views", pa.int8()), _coco("views_mask", pa.int32()),
    _coco("source", pa.int8()),
])

# The fitting stage's table (ringcap.fit.result.SMPLFit.to_table).
SMPL_FIT_SCHEMA = pa.schema([
    ("frame", pa.int32()), ("person_id", pa.int32()),
    ("betas", pa.list_(pa.float32(), 16)), ("global_orient", pa.list_(pa.float32(), 3)),
    ("body_pose", pa.list_(pa.float32(), 69)), ("transl", pa.list_(pa.float64(), 3)),
    ("joints_smpl24_m", pa.list_(pa.float32(), 3 * len(SMPL24))),
    ("joints_coco17_m", pa.list_(pa.float32(), 3 * len(COCO17))),
])

_FRAME = ColumnDoc("frame", "frame index on the bout's synchronized timeline (0-based)")
_PERSON_ID = ColumnDoc("", "global person id, stable over the bout (from the association)")
_GT_PERSON = ColumnDoc("", "boxer index (0 red corner, 1 blue corner)")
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
        STAGE_METADATA + ("joint_names", "image_coordinates", "source"), {"joint_names": list(COCO17)}),
    TableSpec(
        "association", "cross-view association", "one bout x camera set", ASSOCIATION_SCHEMA,
        {"frame": _FRAME, "person_id": _PERSON_ID, "camera": _CAMERA,
         "row": ColumnDoc("", "row index into the camera set's keypoints2d table (its cameras' files in order)"),
         "track_id": ColumnDoc("", "that row's per-view track id (-1 unknown)"),
         "n_views": ColumnDoc("views", "views of this person in this frame; 1 = 2D-only, not triangulated"),
         "epipolar_error_px": ColumnDoc("px", "mean epipolar cost to the person's other views; NaN with 1 view"),
         "reprojection_error_px": ColumnDoc("px", "reprojection error of the rough triangulation; NaN with 1 view")},
        STAGE_METADATA, {}),
    TableSpec(
        "joints3d", "triangulated 3D joints", "one bout x camera set", JOINTS3D_SCHEMA,
        {"frame": _FRAME, "person_id": _PERSON_ID,
         "x_m": ColumnDoc("m", "world x of each COCO17 joint; NaN = missing"),
         "y_m": ColumnDoc("m", "world y of each COCO17 joint; NaN = missing"),
         "z_m": ColumnDoc("m", "world z (up) of each COCO17 joint; NaN = missing"),
         "reproj_error_px": ColumnDoc("px", "mean reprojection error over the views used (or seen)"),
         "n_views": ColumnDoc("views", "views used by the triangulation (0 for spline / EKF)"),
         "views_mask": ColumnDoc("bits", "bit c set = camera c of metadata cameras used"),
         "source": ColumnDoc("code", "0 missing, 1 triangulated, 2 spline-filled, 3 EKF")},
        STAGE_METADATA + ("joint_names", "source_codes"), {"joint_names": list(COCO17)}),
    TableSpec(
        "smpl_fit", "SMPL fit", "one bout x camera set", SMPL_FIT_SCHEMA,
        {"frame": _FRAME, "person_id": _PERSON_ID,
         "betas": ColumnDoc("", "shape coefficients of the body model (width = its shape components)"),
         "global_orient": ColumnDoc("rad", f"root {_AXIS_ANGLE}, canonical body frame -> Z-up world"),
         "body_pose": ColumnDoc("rad", f"23 joints x {_AXIS_ANGLE}, relative to the parent (SMPL24 order)"),
         "transl": ColumnDoc("m", "SMPL translation (posed pelvis = rest pelvis + transl)"),
         "joints_smpl24_m": ColumnDoc("m", "posed SMPL24 joints of the body model, 24 x (x, y, z), world frame"),
         "joints_coco17_m": ColumnDoc("m", "COCO17 keypoints regressed from the posed mesh, 17 x (x, y, z), world")},
        STAGE_METADATA + ("joint_names", "body_model"), {"joint_names": list(SMPL24)},
        variable_width=("betas",)),
    TableSpec(
        PHYSICS_KIND, "physics: simulated states, controls and plausibility", "one bout x camera set",
        PHYSICS_SCHEMA,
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
         "kinematic_feet_in_contact": ColumnDoc("count", "the fit's foot joints within 5 cm of the floor")},
        STAGE_METADATA, {}),
    TableSpec(
        gt.KIND_SMPL, "ground-truth SMPL (synthetic bouts)", "one bout", gt.smpl_schema(16),
        {"frame": _FRAME, "person": _GT_PERSON,
         "global_orient": ColumnDoc("rad", f"root {_AXIS_ANGLE}, canonical body frame -> Z-up world"),
         "body_pose": ColumnDoc("rad", f"23 joints x {_AXIS_ANGLE}, relative to the parent (SMPL24 order)"),
         "transl": ColumnDoc("m", "SMPL translation"),
         "betas": ColumnDoc("", "shape coefficients of the shipped body model"),
         "action": ColumnDoc("", "what the boxer does ('guard', 'step', 'jab', 'slip', ...)"),
         "left_foot_planted": ColumnDoc("", "the left foot is on the floor and not moving"),
         "right_foot_planted": ColumnDoc("", "the right foot is on the floor and not moving"),
         "clinch": ColumnDoc("", "the boxers are in a clinch")},
        GROUND_TRUTH_METADATA + ("joint_names",), {"joint_names": list(SMPL24)}, variable_width=("betas",)),
    TableSpec(
        gt.KIND_JOINTS3D, "ground-truth 3D joints (synthetic bouts)", "one bout", gt.JOINTS3D_SCHEMA,
        {"frame": _FRAME, "person": _GT_PERSON,
         "smpl24_m": ColumnDoc("m", "24 SMPL24 joints x (x, y, z), world frame"),
         "coco17_m": ColumnDoc("m", "17 COCO17 keypoints x (x, y, z), regressed from the mesh")},
        GROUND_TRUTH_METADATA + ("smpl24", "coco17"), {"smpl24": list(SMPL24), "coco17": list(COCO17)}),
    TableSpec(
        gt.KIND_KEYPOINTS2D, "ground-truth 2D keypoints and masks (synthetic bouts)", "one bout",
        gt.KEYPOINTS2D_SCHEMA,
        {"frame": ColumnDoc("frame", "frame index in that camera's video (0 = its first)"),
         "bout_frame": _FRAME, "camera": _CAMERA, "person": _GT_PERSON,
         "x_px": ColumnDoc("px", "COCO17 keypoint x in the distorted image; NaN behind the camera"),
         "y_px": ColumnDoc("px", "COCO17 keypoint y in the distorted image; NaN behind the camera"),
         "depth_m": ColumnDoc("m", "keypoint depth along the optical axis"),
         "visible": ColumnDoc("", "inside the image and not hidden"),
         "occluded_by": ColumnDoc("", "-1 visible, -2 outside the image, occluder's person id, 127 scenery"),
         **{k: ColumnDoc("px", v.doc + ", at pixel edges") for k, v in _BOX.items()},
         "mask_area_px": ColumnDoc("px", "pixels of the person's mask"),
         "mask_rle": ColumnDoc("", "COCO compressed RLE of the (H, W) mask, column-major")},
        GROUND_TRUTH_METADATA + ("joint_names", "cameras"), {"joint_names": list(COCO17)}),
)}


def _type_ok(expected: pa.DataType, found: pa.DataType, variable_width: bool) -> bool:
    if pa.types.is_dictionary(expected):  # dictionary-encoded or plain strings both read back the same
        found_values = found.value_type if pa.types.is_dictionary(found) else found
        return found_values == expected.value_type
    if variable_width and pa.types.is_fixed_size_list(expected):
        return pa.types.is_fixed_size_list(found) and found.value_type == expected.value_type
    return found == expected


def schema_problems(schema: pa.Schema, metadata: Mapping[str, object], spec: TableSpec) -> list[str]:
    """Everything wrong with a table's schema and ringcap metadata against ``spec`` (empty = valid)."""
    problems = []
    for field in spec.schema:
        if field.name not in schema.names:
            problems.append(f"column {field.name!r} is missing")
            continue
        found = schema.field(field.name).type
        if not _type_ok(field.type, found, field.name in spec.variable_width):
            problems.append(f"column {field.name!r} has type {type_name(found)}, expected {type_name(field.type)}")
    extra = [n for n in schema.names if n not in spec.schema.names]
    if extra:
        problems.append(f"undocumented column(s) {extra}")
    missing = [k for k in spec.required_metadata if k not in metadata]
    if missing:
        problems.append(f"metadata lacks {missing}")
    for key, value in spec.fixed_metadata.items():
        if key in metadata and metadata[key] != value:
            problems.append(f"metadata {key!r} is {metadata[key]!r}, expected {value!r}")
    fps = metadata.get("fps")
    if "fps" in metadata and not (isinstance(fps, (int, float)) and fps > 0):
        problems.append(f"metadata fps is {fps!r}, expected a positive number")
    return problems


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
    for spec in TABLES.values():
        out += [f"### `{spec.kind}`: {spec.title}", "", f"One file covers {spec.scope}."
                + (" **Provisional**: the stage is being written." if spec.provisional else ""), "",
                "| column | Arrow type | unit | meaning |", "|---|---|---|---|"]
        for field in spec.schema:
            col = spec.columns[field.name]
            kind = type_name(field.type, "B" if field.name in spec.variable_width else None)
            out.append(f"| `{field.name}` | `{kind}` | {col.unit} | {col.doc} |")
        fixed = ", ".join(f"`{k}` = {'COCO17' if v == list(COCO17) else 'SMPL24' if v == list(SMPL24) else v}"
                          for k, v in spec.fixed_metadata.items())
        out += ["", "Required metadata: " + ", ".join(f"`{k}`" for k in spec.required_metadata)
                + (f"; fixed: {fixed}" if fixed else "") + ".", ""]
    out += ["### Metadata keys", "", "| key | meaning |", "|---|---|"]
    out += [f"| `{k}` | {v} |" for k, v in METADATA_DOC.items()]
    return "\n".join(out) + "\n"
