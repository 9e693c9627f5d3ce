"""Calibration files: read any supported layout into a :class:`~ringcap.cameras.Rig` in metres, write most of them.

Formats (``fmt``), each holding every camera of the rig in one file:

``"toml"`` - Pose2Sim / anipose (read, write). One table per camera, the table key free::

    [cam01]
    name = "cam01"
    size = [1088, 1920]                  # [w, h] px (Pose2Sim writes floats); or image_size
    matrix = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    distortions = [k1, k2, p1, p2]       # 4 or 5 (k3) values, OpenCV order
    rotation = [rx, ry, rz]              # Rodrigues vector, world -> camera
    translation = [tx, ty, tz]           # world -> camera
    fisheye = false                      # true is refused: the rig model is pinhole + OpenCV distortion
    [metadata]                           # Pose2Sim's; read for an optional units = "m" | "mm", else ignored
    adjusted = false
    error = 0.0

``"opencv_yaml"`` / ``"opencv_json"`` (read, write). Plain YAML / JSON, not cv2.FileStorage's ``!!opencv-matrix``::

    units: m                  # optional: m | cm | mm
    cameras:                  # a list of camera mappings, or a mapping name -> camera mapping
      - name: cam01
        image_size: [w, h]    # px; or size, imageSize, imgSize, resolution, or image_width + image_height
        K: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]   # or camera_matrix; flat (9) row-major also
        dist: [k1, k2, p1, p2, k3]                 # or dist_coeffs; 0, 4, 5, 8, 12 or 14 values
        R: [[...], [...], [...]]                   # world -> camera; or rvec: [rx, ry, rz]
        t: [tx, ty, tz]                            # or tvec; world -> camera

``"qca"`` - Qualisys QTM calibration XML (``.qca.txt``), read only. Follows Pose2Sim's ``calib_qca_fun``: intrinsics
are in sensor sub-pixels (64 per pixel, cf. ``sensorMaxU = 64 * fov right``), the principal point is taken
relative to ``fov_video``'s top-left, the image size is ``fov_video``'s; ``transform`` holds the camera position
(mm) and a matrix whose rows are the camera axes in the world, for a camera looking down its -Z with Y up, so the
OpenCV rotation is ``diag(1, -1, -1) @ rows`` and ``t = -R @ position``. As in Pose2Sim, the distortion
coefficients are divided by 64 too, and only video cameras are kept (``model`` naming video, hybrid or none).
``video_resolution`` below 1080p scales intrinsics and size by ``res / 1080`` (Pose2Sim's rule for binned video).
``viewrotation`` of 90, 180 or 270 rotates the image clockwise by that angle (assumed direction, not checked
against a QTM file with rotated cameras).

``"shelf_json"`` - the Shelf / Campus benchmark calibration as VoxelPose, mmpose and 4D Association ship it (read,
write). A mapping camera index -> camera, in one of these layouts:

- VoxelPose / mmpose: ``R`` (3, 3) world -> camera and ``T`` (3, 1), the camera *centre* in the world (their
  projection is ``R @ (X - T)``), or ``t``: an OpenCV world -> camera translation; intrinsics as ``fx, fy, cx, cy``
  or ``K``; distortion as ``k`` [[k1], [k2], [k3]] and ``p`` [[p1], [p2]] or a flat ``distCoeff`` (OpenCV order).
  VoxelPose's files carry no units (they are mm) and no image size.
- 4D Association (``data/shelf/calibration.json`` of its repository, and what its ``SerializeCameras`` writes): flat
  ``K`` (9, row-major), flat ``RT`` (12: the 3x4 ``[R | t]`` row-major, world -> camera) or ``R`` (9 flat, or a
  Rodrigues 3-vector) with ``T`` (3), here the world -> camera *translation*, as in OpenCV; ``imgSize`` [w, h];
  optional flat ``distCoeff`` (OpenCV order; none: no distortion); ``rectifyAlpha`` is how it rectifies its
  images, not part of the camera, and is ignored. An entry with ``RT``, ``imgSize`` or ``rectifyAlpha`` is read
  this way, so its ``T`` is a translation; without them ``T`` is VoxelPose's centre.

ringcap writes the VoxelPose layout plus ``units`` and ``image_size`` in each camera entry, keys VoxelPose ignores.
Without an image size in the file the size comes from the ``image_size`` argument, else from the benchmark the
file name names (Shelf 1032x776, Campus 360x288).

Image size: every reader refuses a camera whose size is missing (with no ``image_size`` argument to fill in) or not
positive, naming the file, the camera and the keys it looked for. ``image_size`` is one (w, h) for every camera, or
a mapping camera name -> (w, h) (ingest passes its videos' sizes, so a bout with videos needs none in the file).

Units: every reader returns metres. A declared unit (``units`` / ``unit`` key) is honoured; otherwise the camera
centres decide: beyond 100 in magnitude the file is taken as millimetres (a boxing rig stands within ~20 m).
"""

from __future__ import annotations

import json
import logging
import os
import re
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Callable, Mapping

import cv2
import numpy as np
import tomli_w
import yaml

from ringcap.cameras import Camera, Rig
from ringcap.errors import CalibrationError
from ringcap.io.atomic import write_text

logger = logging.getLogger(__name__)

FORMATS = ("toml", "opencv_yaml", "opencv_json", "qca", "shelf_json")
WRITABLE_FORMATS = ("toml", "opencv_yaml", "opencv_json", "shelf_json")
UNIT_SCALE_TO_M = {"m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0,
                   "cm": 1e-2, "mm": 1e-3, "millimetre": 1e-3, "millimeter": 1e-3, "millimetres": 1e-3,
                   "millimeters": 1e-3}
MM_DETECTION_THRESHOLD = 100.0  # a camera centre farther than this from the origin means the file is in mm
BENCHMARK_IMAGE_SIZES = {"shelf": (1032, 776), "campus": (360, 288)}  # (w, h) px of the public benchmarks
QCA_SUBPIXELS = 64.0  # Qualisys sensor units per pixel

# What each reader takes, for the errors that refuse a file (a user who brings another layout learns which exist).
LAYOUTS = {
    "toml": "Pose2Sim / anipose TOML: one table per camera with matrix (3x3), distortions, rotation (Rodrigues), "
            "translation, size [w, h]",
    "opencv_yaml": "plain YAML: cameras (a list or a mapping), each with K or camera_matrix, dist or dist_coeffs, "
                   "R or rvec, t or tvec, image_size [w, h]",
    "opencv_json": "plain JSON: cameras (a list or a mapping), each with K or camera_matrix, dist or dist_coeffs, "
                   "R or rvec, t or tvec, image_size [w, h]",
    "qca": "Qualisys QTM calibration XML (.qca.txt)",
    "shelf_json": "a mapping camera -> {R (3x3) + T (3x1 centre, mm) or t, fx fy cx cy or K, k + p or distCoeff} "
                  "(VoxelPose / mmpose Shelf and Campus), or {K (9), RT (12: [R | t] row-major), imgSize [w, h], "
                  "distCoeff} (4D Association)",
}
IMAGE_SIZE_KEYS = ("image_size", "size", "imageSize", "imgSize", "resolution")  # [w, h] px
IMAGE_SIZE_PAIRS = (("image_width", "image_height"), ("width", "height"))  # separate w and h keys (px)

CameraEntry = dict[str, Any]  # name, K, dist, R, t (file units), image_size: what _build_rig turns into Cameras
Parsed = tuple[list[CameraEntry], str | None]  # the entries and the declared length unit (None: undeclared)
ImageSize = tuple[int, int] | Mapping[str, tuple[int, int]] | None  # one size for all cameras, or per camera name


# --- public API -------------------------------------------------------------------------------------------------
def read_calibration(path: str | os.PathLike[str], fmt: str | None = None, *, image_size: ImageSize = None) -> Rig:
    """Read a calibration file into a validated rig in metres.

    ``fmt`` is one of :data:`FORMATS`, or None to detect it from the suffix and content. ``image_size`` (w, h) px,
    or a mapping camera name -> (w, h), fills in for cameras whose entry has no size. Raises
    :class:`CalibrationError` naming the file, the camera and the cause (and, for a layout it cannot read, the
    layouts it reads).
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: calibration file not found")
    fmt = fmt or detect_format(path)
    if fmt not in _READERS:
        raise CalibrationError(f"{path}: unknown calibration format {fmt!r} (known: {', '.join(FORMATS)})")
    try:
        entries, declared_unit = _READERS[fmt](path.read_text(encoding="utf-8"), path, image_size)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, ET.ParseError, yaml.YAMLError) as exc:
        # ValueError covers JSON, TOML and Unicode decoding errors
        raise CalibrationError(f"{path}: not a readable {fmt} calibration ({type(exc).__name__}: {exc}); "
                               f"{_layouts_read(fmt)}") from exc
    return _build_rig(entries, declared_unit, path)


def write_calibration(rig: Rig, path: str | os.PathLike[str], fmt: str | None = None) -> None:
    """Write ``rig`` (metres) atomically as ``fmt`` (one of :data:`WRITABLE_FORMATS`; None: from the suffix)."""
    path = Path(path)
    fmt = fmt or detect_format(path, sniff=False)
    if fmt == "qca":
        raise NotImplementedError(f"{path}: writing Qualisys .qca files is not supported; QTM produces them "
                                  f"(write one of {', '.join(WRITABLE_FORMATS)} instead)")
    if fmt not in _WRITERS:
        raise CalibrationError(f"{path}: unknown calibration format {fmt!r} (writable: {', '.join(WRITABLE_FORMATS)})")
    rig.validate()
    write_text(path, _WRITERS[fmt](rig, path))


def detect_format(path: str | os.PathLike[str], sniff: bool = True) -> str:
    """The format of ``path`` from its suffix, then (if ``sniff`` and the file exists) from its content."""
    path = Path(path)
    name = path.name.lower()
    by_suffix = {".toml": "toml", ".yaml": "opencv_yaml", ".yml": "opencv_yaml", ".qca": "qca", ".xml": "qca"}
    if name.endswith(".qca.txt"):
        return "qca"
    if path.suffix.lower() in by_suffix:
        return by_suffix[path.suffix.lower()]
    if not (sniff and path.is_file()):
        if path.suffix.lower() == ".json":
            return "shelf_json" if any(b in name for b in BENCHMARK_IMAGE_SIZES) else "opencv_json"
        raise CalibrationError(f"{path}: cannot tell the calibration format from the name; pass fmt")
    try:
        text = path.read_text(encoding="utf-8").lstrip()
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{path}: not a text calibration file ({exc})") from exc
    if text.startswith("<"):
        return "qca"
    if text.startswith(("{", "[")):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"{path}: looks like JSON but does not parse ({exc})") from exc
        return "opencv_json" if isinstance(data, list) or "cameras" in data else "shelf_json"
    try:
        tomllib.loads(text)
        return "toml"
    except tomllib.TOMLDecodeError:
        return "opencv_yaml"


def describe_rig(rig: Rig) -> str:
    """One line per camera: name, image size (px), fx (px), centre (m)."""
    width = max((len(c.name) for c in rig), default=0)
    lines = []
    for cam in rig:
        x, y, z = cam.center
        lines.append(f"{cam.name:<{width}}  {cam.image_size[0]}x{cam.image_size[1]} px  fx={cam.K[0, 0]:.1f} px  "
                     f"centre=({x:+.3f}, {y:+.3f}, {z:+.3f}) m")
    return "\n".join(lines)


# --- units, validation ------------------------------------------------------------------------------------------
def _unit_scale(unit: str, path: Path) -> float:
    try:
        return UNIT_SCALE_TO_M[unit.strip().lower()]
    except (KeyError, AttributeError):
        raise CalibrationError(f"{path}: unknown length unit {unit!r} (use m, cm or mm)") from None


def _build_rig(entries: list[CameraEntry], declared_unit: str | None, path: Path) -> Rig:
    """Turn parsed entries into a validated rig, converting translations to metres."""
    if not entries:
        raise CalibrationError(f"{path}: no cameras found")
    cameras = []
    for entry in entries:
        try:
            cameras.append(Camera(**entry))
        except (TypeError, ValueError) as exc:
            raise CalibrationError(f"{path}: camera {entry.get('name')!r}: malformed values ({exc})") from exc
    if declared_unit is not None:
        scale = _unit_scale(declared_unit, path)
    else:
        farthest = max(float(np.linalg.norm(c.center)) for c in cameras)
        scale = 1e-3 if farthest > MM_DETECTION_THRESHOLD else 1.0
        logger.info("%s: no length unit declared; farthest camera centre %.4g from the origin -> reading as %s",
                    path, farthest, "millimetres" if scale != 1.0 else "metres")
    if scale != 1.0:
        cameras = [Camera(c.name, c.K, c.dist, c.R, c.t * scale, c.image_size) for c in cameras]
    try:
        rig = Rig(tuple(cameras))
        rig.validate()
    except CalibrationError as exc:
        raise CalibrationError(f"{path}: {exc}") from exc
    return rig


def _rotation(entry: Mapping[str, Any], matrix_key: str, rvec_key: str) -> np.ndarray:
    if matrix_key in entry:
        return np.asarray(entry[matrix_key], dtype=np.float64).reshape(3, 3)
    rvec = np.asarray(entry[rvec_key], dtype=np.float64).reshape(-1)
    if rvec.size == 9:  # some writers put the matrix under the vector's key
        return rvec.reshape(3, 3)
    return cv2.Rodrigues(rvec.reshape(3, 1))[0]


def _pick(entry: Mapping[str, Any], *keys: str) -> Any:
    for key in keys:
        if key in entry:
            return entry[key]
    raise KeyError(" or ".join(keys))


def _layouts_read(fmt: str) -> str:
    """The layout ``fmt`` reads and the other formats, for an error that refuses a file."""
    others = ", ".join(f for f in FORMATS if f != fmt)
    return f"the {fmt} layout ringcap reads: {LAYOUTS[fmt]} (other formats, by fmt=: {others})"


def _camera_error(path: Path, name: object, exc: Exception, fmt: str) -> CalibrationError:
    return CalibrationError(f"{path}: camera {name!r}: {type(exc).__name__}: missing or malformed {exc}; "
                            f"{_layouts_read(fmt)}")


def _image_size(cam: Mapping[str, Any], name: str, path: Path, fallback: ImageSize) -> tuple[int, int]:
    """(w, h) px of a camera entry under any common key, else from ``fallback``; refuses a missing or empty size."""
    size: Any = None
    for key in IMAGE_SIZE_KEYS:
        if key in cam:
            size, where = cam[key], f"key {key!r}"
            break
    else:
        pair = next((p for p in IMAGE_SIZE_PAIRS if p[0] in cam and p[1] in cam), None)
        if pair is not None:
            size, where = (cam[pair[0]], cam[pair[1]]), f"keys {pair[0]!r}, {pair[1]!r}"
        elif isinstance(fallback, Mapping):
            size, where = fallback.get(name), "the image sizes given for the cameras"
        else:
            size, where = fallback, "the image_size given"
    if size is None:
        keys = ", ".join([*IMAGE_SIZE_KEYS, *(" + ".join(p) for p in IMAGE_SIZE_PAIRS)])
        raise CalibrationError(f"{path}: camera {name!r}: no image size (looked for {keys}); add one [w, h] px "
                               f"to the file, or pass image_size (ingest takes it from the bout's videos)")
    try:
        width, height = (float(v) for v in np.asarray(size, dtype=np.float64).reshape(2))
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{path}: camera {name!r}: image size from {where} is not [w, h] ({size!r})") from exc
    if not (width > 0 and height > 0 and width.is_integer() and height.is_integer()):
        raise CalibrationError(f"{path}: camera {name!r}: image size from {where} must be positive whole pixels, "
                               f"got {width:g} x {height:g}")
    return int(width), int(height)


# --- TOML (Pose2Sim / anipose) ------------------------------------------------------------------------------------
def _read_toml(text: str, path: Path, image_size: ImageSize) -> Parsed:
    data = tomllib.loads(text)
    meta = data.get("metadata", {})
    entries = []
    for key, cam in data.items():
        if key == "metadata" or not isinstance(cam, dict):
            continue
        name = str(cam.get("name", key))
        try:
            if cam.get("fisheye", False):
                raise CalibrationError(f"{path}: camera {name!r}: fisheye cameras are not supported "
                                       f"(ringcap's model is pinhole + OpenCV distortion)")
            entries.append({"name": name, "K": cam["matrix"], "dist": cam.get("distortions", []),
                            "R": _rotation(cam, "rotation_matrix", "rotation"), "t": cam["translation"],
                            "image_size": _image_size(cam, name, path, image_size)})
        except (KeyError, TypeError, ValueError) as exc:
            raise _camera_error(path, name, exc, "toml") from exc
    unit = meta.get("units", meta.get("unit")) if isinstance(meta, dict) else None
    return entries, unit


def _write_toml(rig: Rig, path: Path) -> str:
    doc: dict[str, Any] = {}
    for cam in rig:
        if cam.name == "metadata":
            raise CalibrationError(f"{path}: a camera named 'metadata' collides with the TOML metadata table")
        doc[cam.name] = {"name": cam.name, "size": list(cam.image_size), "matrix": cam.K.tolist(),
                         "distortions": cam.dist.tolist(), "rotation": cam.rvec.tolist(),
                         "translation": cam.t.tolist(), "fisheye": False}
    doc["metadata"] = {"adjusted": False, "error": 0.0, "units": "m"}
    return tomli_w.dumps(doc)


# --- plain YAML / JSON ----------------------------------------------------------------------------------------------
def _read_opencv(data: Any, path: Path, image_size: ImageSize, fmt: str) -> Parsed:
    unit = None
    cams = data
    if isinstance(data, dict):
        unit = data.get("units", data.get("unit"))
        cams = data["cameras"]
    items = list(cams.items()) if isinstance(cams, dict) else [(None, c) for c in cams]
    entries = []
    for i, (key, cam) in enumerate(items):
        name = str(cam.get("name", key if key is not None else f"cam{i}"))
        try:
            entries.append({"name": name, "K": _pick(cam, "K", "camera_matrix"),
                            "dist": cam.get("dist", cam.get("dist_coeffs", [])), "R": _rotation(cam, "R", "rvec"),
                            "t": _pick(cam, "t", "tvec"), "image_size": _image_size(cam, name, path, image_size)})
        except (KeyError, TypeError, ValueError) as exc:
            raise _camera_error(path, name, exc, fmt) from exc
    return entries, unit


def _read_opencv_yaml(text: str, path: Path, image_size: ImageSize) -> Parsed:
    return _read_opencv(yaml.safe_load(text), path, image_size, "opencv_yaml")


def _read_opencv_json(text: str, path: Path, image_size: ImageSize) -> Parsed:
    return _read_opencv(json.loads(text), path, image_size, "opencv_json")


def _opencv_doc(rig: Rig) -> dict[str, Any]:
    return {"units": "m", "cameras": [c.to_dict() for c in rig]}


def _write_opencv_yaml(rig: Rig, path: Path) -> str:
    return yaml.safe_dump(_opencv_doc(rig), sort_keys=False, default_flow_style=None, width=120)


def _write_opencv_json(rig: Rig, path: Path) -> str:
    return json.dumps(_opencv_doc(rig), indent=2) + "\n"


# --- Shelf / Campus (VoxelPose, mmpose and 4D Association layouts) --------------------------------------------------
FOUR_D_ASSOCIATION_KEYS = ("RT", "imgSize", "rectifyAlpha")  # any of them: a 4D Association entry (T: translation)


def _shelf_extrinsics(cam: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """R (3, 3) and t (3,) world -> camera, file units, of a Shelf / Campus entry in any of its layouts."""
    if "RT" in cam:  # 4D Association: [R | t] (3, 4) row-major
        Rt = np.asarray(cam["RT"], dtype=np.float64).reshape(3, 4)
        return Rt[:, :3].copy(), Rt[:, 3].copy()
    flat = np.asarray(_pick(cam, "R", "RT"), dtype=np.float64).reshape(-1)
    R = cv2.Rodrigues(flat.reshape(3, 1))[0] if flat.size == 3 else flat.reshape(3, 3)  # 4DA allows a 3-vector
    if "t" in cam:
        return R, np.asarray(cam["t"], dtype=np.float64).reshape(3)
    T = np.asarray(cam["T"], dtype=np.float64).reshape(3)
    if any(key in cam for key in FOUR_D_ASSOCIATION_KEYS):  # 4D Association's T is OpenCV's translation
        return R, T
    return R, -R @ T  # VoxelPose: T is the camera centre


def _read_shelf_json(text: str, path: Path, image_size: ImageSize) -> Parsed:
    data = json.loads(text)
    top_unit = data.get("units", data.get("unit"))
    benchmark = next((b for b in BENCHMARK_IMAGE_SIZES if b in path.name.lower()), None)
    entries, units = [], set()
    for key, cam in data.items():
        if not isinstance(cam, dict):
            continue
        name = str(cam.get("name", key))
        try:
            K = (np.asarray(cam["K"], dtype=np.float64).reshape(3, 3) if "K" in cam else
                 np.array([[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]], dtype=float))
            if "distCoeff" in cam or "dist" in cam:
                dist = np.asarray(_pick(cam, "distCoeff", "dist"), dtype=np.float64).reshape(-1)
            else:
                k = np.asarray(cam.get("k", [0.0, 0.0, 0.0]), dtype=np.float64).reshape(-1)
                p = np.asarray(cam.get("p", [0.0, 0.0]), dtype=np.float64).reshape(-1)
                dist = np.array([k[0], k[1], p[0], p[1], k[2] if k.size > 2 else 0.0])
            R, t = _shelf_extrinsics(cam)
            has_size = any(k in cam for k in IMAGE_SIZE_KEYS) or any(a in cam and b in cam for a, b in IMAGE_SIZE_PAIRS)
            fallback = image_size.get(name) if isinstance(image_size, Mapping) else image_size
            if not has_size and fallback is None and benchmark is not None:
                size = BENCHMARK_IMAGE_SIZES[benchmark]
                logger.info("%s: camera %r has no image size; using the %s benchmark's %dx%d", path, name,
                            benchmark, *size)
            else:
                size = _image_size(cam, name, path, image_size)
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            raise _camera_error(path, name, exc, "shelf_json") from exc
        units.add(cam.get("units", cam.get("unit", top_unit)))
        entries.append({"name": name, "K": K, "dist": dist, "R": R, "t": t, "image_size": size})
    if len(units) > 1:
        raise CalibrationError(f"{path}: cameras declare different units {sorted(map(str, units))}")
    return entries, units.pop() if units else None


def _write_shelf_json(rig: Rig, path: Path) -> str:
    doc = {}
    for cam in rig:
        dist = np.pad(cam.dist, (0, max(0, 5 - cam.dist.size)))
        if np.any(dist[5:] != 0) or cam.K[0, 1] != 0:
            raise CalibrationError(f"{path}: camera {cam.name!r}: shelf_json holds k1..k3, p1, p2 and no skew; "
                                   f"this camera has more (write toml or opencv_json instead)")
        k1, k2, p1, p2, k3 = dist[:5]
        doc[cam.name] = {"k": [[k1], [k2], [k3]], "p": [[p1], [p2]], "R": cam.R.tolist(),
                         "T": (cam.center * 1000.0).reshape(3, 1).tolist(),
                         "fx": cam.K[0, 0], "fy": cam.K[1, 1], "cx": cam.K[0, 2], "cy": cam.K[1, 2],
                         "image_size": list(cam.image_size), "units": "mm"}
    return json.dumps(doc, indent=2) + "\n"


# --- Qualisys QCA ---------------------------------------------------------------------------------------------------
def _natural_key(text: str) -> list[int | str]:
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", text)]


_QCA_INTRINSICS = ("focalLengthU", "focalLengthV", "centerPointU", "centerPointV", "skew", "radialDistortion1",
                   "radialDistortion2", "radialDistortion3", "tangentalDistortion1", "tangentalDistortion2")


def _xml_number(element: ET.Element, key: str) -> float:
    """Attribute ``key`` of a QCA element as a number; KeyError naming it when absent."""
    value = element.get(key)
    if value is None:
        raise KeyError(f"{element.tag}.{key}")
    return float(value)


def _rotate_view_clockwise(entry: CameraEntry) -> CameraEntry:
    """The same camera with its image turned 90 degrees clockwise: pixel (u, v) -> (h - 1 - v, u)."""
    K, dist = np.asarray(entry["K"]), np.array(entry["dist"], dtype=np.float64)
    w, h = entry["image_size"]
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # camera axes: x' = -y, y' = x
    K_new = np.array([[K[1, 1], 0.0, h - 1 - K[1, 2]], [0.0, K[0, 0], K[0, 2]], [0.0, 0.0, 1.0]])
    dist[2], dist[3] = dist[3], -dist[2]  # tangential terms follow the axes; radial ones do not change
    return {**entry, "K": K_new, "dist": dist, "R": turn @ entry["R"], "t": turn @ entry["t"], "image_size": (h, w)}


def _read_qca(text: str, path: Path, image_size: ImageSize) -> Parsed:
    root = ET.fromstring(text)
    entries = []
    for cam in root.iter("camera"):
        name = cam.get("serial", "?")
        model = cam.get("model", "none").lower()
        if not any(kind in model for kind in ("video", "hybrid", "none")):
            logger.info("%s: skipping camera %r, a %r (marker camera, no video)", path, name, cam.get("model"))
            continue
        try:
            fov, intr, tr = cam.find("fov_video"), cam.find("intrinsic"), cam.find("transform")
            if fov is None or intr is None or tr is None:
                raise CalibrationError(f"{path}: camera {name!r}: lacks fov_video, intrinsic or transform")
            left, top = float(fov.get("left", 0)), float(fov.get("top", 0))
            width, height = _xml_number(fov, "right") - left + 1, _xml_number(fov, "bottom") - top + 1
            res = cam.get("video_resolution")
            scale = min(1.0, float(res.rstrip("p")) / 1080.0) if res else 1.0
            px = {key: float(intr.get(key, 0.0)) / QCA_SUBPIXELS for key in _QCA_INTRINSICS}  # sub-pixels -> px
            K = np.array([[px["focalLengthU"] * scale, px["skew"] * scale, (px["centerPointU"] - left) * scale],
                          [0.0, px["focalLengthV"] * scale, (px["centerPointV"] - top) * scale], [0.0, 0.0, 1.0]])
            dist = np.array([px["radialDistortion1"], px["radialDistortion2"], px["tangentalDistortion1"],
                             px["tangentalDistortion2"], px["radialDistortion3"]])
            rows = np.array([[_xml_number(tr, f"r{i}{j}") for j in (1, 2, 3)] for i in (1, 2, 3)])
            R = np.diag([1.0, -1.0, -1.0]) @ rows  # Qualisys camera looks down -Z with Y up; OpenCV: +Z, Y down
            position_mm = np.array([_xml_number(tr, axis) for axis in ("x", "y", "z")])
            entry: CameraEntry = {"name": name, "K": K, "dist": dist, "R": R, "t": -R @ position_mm,
                                  "image_size": (round(width * scale), round(height * scale))}
            rotation = int(float(cam.get("viewrotation", 0))) % 360
            if rotation % 90:
                raise CalibrationError(f"{path}: camera {name!r}: viewrotation {rotation} is not a multiple of 90")
            for _ in range(rotation // 90):
                entry = _rotate_view_clockwise(entry)
        except (KeyError, TypeError, ValueError) as exc:
            raise _camera_error(path, name, exc, "qca") from exc
        entries.append(entry)
    entries.sort(key=lambda e: _natural_key(e["name"]))
    return entries, "mm"


_READERS: dict[str, Callable[[str, Path, ImageSize], Parsed]] = {
    "toml": _read_toml, "opencv_yaml": _read_opencv_yaml, "opencv_json": _read_opencv_json, "qca": _read_qca,
    "shelf_json": _read_shelf_json}
_WRITERS: dict[str, Callable[[Rig, Path], str]] = {
    "toml": _write_toml, "opencv_yaml": _write_opencv_yaml, "opencv_json": _write_opencv_json,
    "shelf_json": _write_shelf_json}
