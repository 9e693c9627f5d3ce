"""The bout sheet (config/bouts.tsv) and camera sets, parsed once into typed bouts.

Every error names the sheet, the row (1-based, the header is row 0), the bout and the column, so a user can find the
cell to fix. Validation of cell types and defaults comes from the JSON schema (workflow/schemas/bouts.schema.yaml);
this module adds what a schema cannot say (unique ids, per-camera maps naming known cameras, camera sets).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import jsonschema
import yaml

from ringcap.errors import ConfigError

SOURCES_NEEDING_VIDEO = ("video", "none")


@dataclass(frozen=True)
class Bout:
    """One row of the bout sheet, with per-camera paths resolved."""

    bout_id: str
    source2d: str  # "video" | "keypoints" | "ground_truth" | "none" (ingest and QA only)
    cameras: tuple[str, ...]
    videos: Mapping[str, str]  # camera -> path ({} when the bout brings keypoints only)
    keypoints: Mapping[str, str]  # camera -> path ({} unless source2d == "keypoints")
    keypoints_format: str
    calibration: str
    calibration_format: str
    fps: float  # Hz
    frame_offsets: Mapping[str, int]  # camera -> frames; every camera present
    n_boxers: int
    ground_truth: str | None
    camera_sets: tuple[str, ...]
    row: int  # 1-based row in the sheet, for messages
    floor: str | None = None  # the floor in the calibration's world: `z=<m>` or `nx,ny,nz,d` (ringcap.ground)
    referees: int = 0  # referees in the ring, reconstructed beside the boxers
    ring_centre_m: tuple[float, float, float] | None = None  # in the calibration's world (ringcap.triangulate.ring)

    @property
    def n_in_ring(self) -> int:
        """Persons in the ring that tracking, association and triangulation keep: the boxers and the referees."""
        return self.n_boxers + self.referees

    def camset_cameras(self, camset: str, camera_sets: Mapping[str, list[str]]) -> tuple[str, ...]:
        """The cameras of ``camset`` for this bout (an empty set definition means all cameras)."""
        names = camera_sets[camset]
        return tuple(names) if names else self.cameras


def load_schema(path: str | os.PathLike[str]) -> dict[str, Any]:
    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _per_camera(value: str, cameras: tuple[str, ...], where: str) -> dict[str, str]:
    """``videos/{camera}.mp4`` or ``cam01=a.mp4;cam02=b.mp4`` -> {camera: path}."""
    value = value.strip()
    if not value:
        return {}
    if "{camera}" in value:
        return {cam: value.replace("{camera}", cam) for cam in cameras}
    out: dict[str, str] = {}
    for item in value.split(";"):
        if not item.strip():
            continue
        if "=" not in item:
            raise ConfigError(f"{where}: expected `camera=path;...` or a template with {{camera}}, got {item!r}")
        cam, path = (s.strip() for s in item.split("=", 1))
        if cam not in cameras:
            raise ConfigError(f"{where}: camera {cam!r} is not in the row's cameras ({', '.join(cameras)})")
        out[cam] = path
    missing = [c for c in cameras if c not in out]
    if missing:
        raise ConfigError(f"{where}: no entry for camera(s) {', '.join(missing)}")
    return out


def _offsets(value: str, cameras: tuple[str, ...], where: str) -> dict[str, int]:
    offsets = {cam: 0 for cam in cameras}
    for item in value.split(";"):
        if not item.strip():
            continue
        cam, _, num = item.partition("=")
        cam = cam.strip()
        if cam not in cameras:
            raise ConfigError(f"{where}: camera {cam!r} is not in the row's cameras ({', '.join(cameras)})")
        try:
            offsets[cam] = int(num)
        except ValueError:
            raise ConfigError(f"{where}: offset of {cam!r} must be an integer number of frames, got {num!r}") from None
    return offsets


def _coerce(raw: Mapping[str, str], schema: Mapping[str, Any]) -> dict[str, Any]:
    """TSV cells are strings: convert the ones the schema types as numbers; drop empty cells (schema defaults)."""
    props = schema.get("properties", {})
    out: dict[str, Any] = {}
    for key, cell in raw.items():
        cell = (cell or "").strip()
        if cell == "":
            continue
        kind = props.get(key, {}).get("type")
        try:
            out[key] = int(cell) if kind == "integer" else float(cell) if kind == "number" else cell
        except ValueError:
            out[key] = cell  # the schema reports the type error with the column name
    return out


def _fill_defaults(record: dict[str, Any], schema: Mapping[str, Any]) -> dict[str, Any]:
    for key, prop in schema.get("properties", {}).items():
        if key not in record and "default" in prop:
            record[key] = prop["default"]
    return record


def load_bouts(sheet: str | os.PathLike[str], schema: Mapping[str, Any],
               camera_sets: Mapping[str, list[str]]) -> dict[str, Bout]:
    """Parse and validate the bout sheet; returns bouts keyed by id, in sheet order.

    Raises :class:`ConfigError` naming the sheet, row, bout and column of the first problem.
    """
    path = Path(sheet)
    if not path.is_file():
        raise ConfigError(f"bout sheet {str(path)!r} does not exist")
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh, delimiter="\t")
        header = reader.fieldnames or []
        allowed = set(schema.get("properties", {}))
        unknown = [h for h in header if h not in allowed]
        if unknown:
            raise ConfigError(f"{path}: unknown column(s) {', '.join(map(repr, unknown))}; "
                              f"allowed: {', '.join(sorted(allowed))}")
        rows = list(reader)
    if not rows:
        raise ConfigError(f"{path}: the sheet lists no bouts")

    validator = jsonschema.Draft202012Validator(schema)
    bouts: dict[str, Bout] = {}
    for number, raw in enumerate(rows, start=1):
        if None in raw:  # more cells than header columns
            raise ConfigError(f"{path} row {number}: {len(raw[None]) + len(header)} cells but {len(header)} "
                              f"columns in the header (a stray tab?)")
        record = _coerce(raw, schema)
        label = f"{path} row {number}" + (f" (bout {record['bout_id']!r})" if "bout_id" in record else "")
        for error in sorted(validator.iter_errors(record), key=lambda e: list(e.path)):
            column = error.path[0] if error.path else None
            if column is None and error.validator == "required":
                raise ConfigError(f"{label}: {error.message} (empty or missing column)")
            raise ConfigError(f"{label}, column {column!r}: {error.message}")
        record = _fill_defaults(record, schema)
        bout_id = record["bout_id"]
        if bout_id in bouts:
            raise ConfigError(f"{label}, column 'bout_id': duplicated bout id {bout_id!r} "
                              f"(first in row {bouts[bout_id].row})")
        bouts[bout_id] = _make_bout(record, number, label, camera_sets)
    return bouts


def _make_bout(record: dict[str, Any], row: int, label: str, camera_sets: Mapping[str, list[str]]) -> Bout:
    cameras = tuple(c.strip() for c in record["cameras"].split(",") if c.strip())
    if len(cameras) < 2:
        raise ConfigError(f"{label}, column 'cameras': need at least two cameras, got {cameras}")
    if len(set(cameras)) != len(cameras):
        raise ConfigError(f"{label}, column 'cameras': a camera is listed twice in {cameras}")
    source = record["source2d"]
    videos = _per_camera(record["videos"], cameras, f"{label}, column 'videos'")
    keypoints = _per_camera(record["keypoints"], cameras, f"{label}, column 'keypoints'")
    if source in SOURCES_NEEDING_VIDEO and not videos:
        raise ConfigError(f"{label}, column 'videos': source2d {source!r} needs one video per camera")
    if source == "keypoints" and not keypoints:
        raise ConfigError(f"{label}, column 'keypoints': source2d 'keypoints' needs per-camera keypoint files")
    if source == "keypoints" and not record["keypoints_format"]:
        raise ConfigError(f"{label}, column 'keypoints_format': required when source2d is 'keypoints'")
    if source == "ground_truth" and not record["ground_truth"]:
        raise ConfigError(f"{label}, column 'ground_truth': source2d 'ground_truth' needs a ground-truth directory")
    sets = tuple(s.strip() for s in record["camera_sets"].split(",") if s.strip()) or tuple(camera_sets)
    for name in sets:
        if name not in camera_sets:
            raise ConfigError(f"{label}, column 'camera_sets': unknown camera set {name!r} "
                              f"(config camera_sets has {', '.join(camera_sets)})")
        unknown = [c for c in camera_sets[name] if c not in cameras]
        if unknown:
            raise ConfigError(f"{label}, column 'camera_sets': camera set {name!r} names camera(s) "
                              f"{', '.join(unknown)} that the bout does not have ({', '.join(cameras)})")
        if 0 < len(camera_sets[name]) < 2:
            raise ConfigError(f"camera set {name!r}: needs at least two cameras to triangulate")
    return Bout(
        bout_id=record["bout_id"], source2d=source, cameras=cameras, videos=videos, keypoints=keypoints,
        keypoints_format=record["keypoints_format"], calibration=record["calibration"],
        calibration_format=record["calibration_format"], fps=float(record["fps"]),
        frame_offsets=_offsets(record["frame_offsets"], cameras, f"{label}, column 'frame_offsets'"),
        n_boxers=int(record["n_boxers"]), ground_truth=record["ground_truth"] or None, camera_sets=sets, row=row,
        floor=record.get("floor") or None, referees=int(record.get("referees") or 0),
        ring_centre_m=_point(record.get("ring_centre") or "", f"{label}, column 'ring_centre'"),
    )


def _point(text: str, where: str) -> tuple[float, float, float] | None:
    """``x,y,z`` (m) -> a point, "" -> None; the schema's pattern has checked the shape, this the values."""
    if not text:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{where}: expected three finite numbers x,y,z in metres, got {text!r}")
    return values[0], values[1], values[2]


def validate_config(config: dict[str, Any], schema: Mapping[str, Any]) -> dict[str, Any]:
    """Validate ``config`` against the config schema and fill top-level and section defaults in place.

    Strings where the schema declares a number, integer, boolean or null are converted first (see
    :func:`coerce_by_schema`): that is how Snakemake's ``--config 'physics={floor_z_m: -0.13}'`` delivers them.
    """
    coerce_by_schema(config, schema)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.path))
    if errors:
        err = errors[0]
        key = ".".join(str(p) for p in err.path) or "(top level)"
        raise ConfigError(f"config key {key!r}: {err.message}")
    _fill_object_defaults(config, schema)
    return config


_TRUE, _FALSE, _NULL = ("true", "yes", "on"), ("false", "no", "off"), ("null", "~", "none", "")


def _from_string(text: str, types: list[str]) -> Any:
    """``text`` as the first of ``types`` (JSON-schema names) it spells exactly, else ``text`` unchanged."""
    word = text.strip().lower()
    for kind in types:
        if kind == "string":
            return text
        if kind == "null" and word in _NULL:
            return None
        if kind == "boolean" and word in _TRUE + _FALSE:
            return word in _TRUE
        if kind == "integer":
            try:
                return int(word)
            except ValueError:
                pass
        if kind == "number":
            try:
                number = float(word)
            except ValueError:
                continue
            if math.isfinite(number):
                return number
    return text


def coerce_by_schema(value: Any, schema: Mapping[str, Any]) -> Any:
    """Convert, in place where ``value`` is a container, strings to the types ``schema`` declares for them.

    Snakemake parses ``--config key=value`` with ``int``, ``float``, then YAML's BaseLoader, which keeps every
    scalar of a nested value a string (``physics={floor_z_m: -0.13}`` gives ``{'floor_z_m': '-0.13'}``); this
    undoes that by the schema's ``type`` (number, integer, boolean, null; lists of them), through ``properties``,
    ``additionalProperties`` and ``items``, in the order the schema lists the types (``[integer, 'null', string]``
    takes "3" as 3 and "all" as "all"; ``[string, 'null']`` keeps every string). A string that spells none of the
    declared types is left for the validator to refuse. (Snakemake itself refuses dotted keys such as
    ``physics.floor_z_m=-0.13``.)
    """
    declared = schema.get("type")
    types = [declared] if isinstance(declared, str) else list(declared or [])
    if isinstance(value, str) and types:
        return _from_string(value, types)
    if isinstance(value, dict):
        props, extra = schema.get("properties", {}), schema.get("additionalProperties")
        for key, item in value.items():
            sub = props.get(key, extra if isinstance(extra, dict) else None)
            if sub is not None:
                value[key] = coerce_by_schema(item, sub)
    elif isinstance(value, list) and isinstance(schema.get("items"), dict):
        value[:] = [coerce_by_schema(item, schema["items"]) for item in value]
    return value


def _fill_object_defaults(value: dict[str, Any], schema: Mapping[str, Any]) -> None:
    """Fill schema defaults recursively: named properties, and every entry of an additionalProperties map."""
    for key, prop in schema.get("properties", {}).items():
        if key not in value and "default" in prop:
            value[key] = _copy(prop["default"])
        if isinstance(value.get(key), dict):
            _fill_object_defaults(value[key], prop)
    extra = schema.get("additionalProperties")
    if isinstance(extra, dict) and extra.get("type") == "object":
        for key, item in value.items():
            if key not in schema.get("properties", {}) and isinstance(item, dict):
                _fill_object_defaults(item, extra)


def _copy(default: Any) -> Any:
    return yaml.safe_load(yaml.safe_dump(default))


def check_synthetic_sources(synthetic: Mapping[str, Mapping[str, Any]], bouts: Mapping[str, Bout]) -> None:
    """A synthetic bout with blank videos (config ``synthetic.<bout>.videos: blank``) has nothing for the detector
    to see: reading it through the ``video`` 2D source is a ConfigError naming the bout, not an empty result."""
    for bout_id, settings in synthetic.items():
        if bout_id in bouts and settings.get("videos") == "blank" and bouts[bout_id].source2d == "video":
            raise ConfigError(f"bout {bout_id!r}: config synthetic.{bout_id}.videos is 'blank' (grey frames) but "
                              f"the sheet's source2d is 'video'; use source2d ground_truth, or videos: rendered")
