"""One USD stage per bout: each boxer a UsdSkel skeleton on the SMPL-24 tree with a skinned body mesh, and the
calibrated cameras as UsdGeom.Camera prims.

Stage: metersPerUnit 1, upAxis Z (ringcap's world), timeCodesPerSecond = framesPerSecond = fps, one time code per
bout frame (time code = bout frame index). Layout::

    /Bout                        Xform (default prim), customData ringcap:* (bout, camset, source, version)
    /Bout/Boxers/person_<id>     SkelRoot; visibility time-sampled (invisible on frames without the person)
        Skel                     Skeleton: joints (SMPL24 paths), bindTransforms (rest joints, canonical frame),
                                 restTransforms (bone offsets); skel:animationSource -> Anim
        Anim                     SkelAnimation: per frame rotations (SMPL local axis-angle as quaternions) and
                                 translations (bone offsets; root = rest pelvis + transl), scales 1
        Body                     Mesh: the shaped rest mesh, SMPL skinning weights via UsdSkel.BindingAPI
    /Bout/Cameras/<name>         Camera: pinhole from K and image size (distortion kept as ringcap:distortion)
    /Bout/Floor                  Xform placing the floor frame (z up, the floor at z = 0) in the bout's world, when
                                 the floor is known (the ground stage's, as the physics stage used it);
                                 ringcap:worldToFloor (Matrix4d, USD's row-vector convention: p_world * M =
                                 p_floor) its inverse, customData ringcap:floor_source
        Plane                    Plane (axis Z) at z = 0 of the floor frame, covering where the people are

The stage's upAxis is Z and metersPerUnit 1 as the calibration's world is; where that world's z is not "up" (a
calibration tilted or with its origin off the floor), /Bout/Floor says where the floor and its up are.

The skeleton's joint transforms reproduce the body model's posed joints exactly (float32 storage, ~1e-6 m).
The skinned mesh is SMPL's linear blend skinning without pose-corrective blend shapes (the shipped body has none;
official SMPL files' ``posedirs`` are not representable in UsdSkel and are left out).
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdSkel, Vt
from scipy.spatial.transform import Rotation

from ringcap.body import BodyModelData, rest_joints, rest_vertices
from ringcap.cameras import Camera, Rig
from ringcap.errors import StageError
from ringcap.export.motion import SmplMotion
from ringcap.io.atomic import atomic_path
from ringcap.joints import SMPL24

SENSOR_WIDTH_MM = 36.0  # nominal filmback width; only the ratios focal/aperture matter for the projection
PERSON_COLOURS = ((0.80, 0.15, 0.15), (0.15, 0.30, 0.85))  # red corner, blue corner


def joint_paths(parents: Sequence[int], names: Sequence[str] = SMPL24) -> list[str]:
    """UsdSkel joint paths ("pelvis/left_hip/left_knee", ...) from a parent list (parents before children)."""
    paths: list[str] = []
    for j, parent in enumerate(parents):
        if parent >= j:
            raise StageError(f"joint {names[j]!r} comes before its parent; UsdSkel needs parents first")
        paths.append(names[j] if parent < 0 else f"{paths[parent]}/{names[j]}")
    return paths


def _translation_matrices(offsets: np.ndarray) -> Vt.Matrix4dArray:
    """(J, 3) m -> J translation-only matrices (USD row-vector convention: translation in the last row)."""
    mats = np.tile(np.eye(4), (len(offsets), 1, 1))
    mats[:, 3, :3] = offsets
    return Vt.Matrix4dArray.FromNumpy(mats)


def _quaternions(rotvec: np.ndarray) -> Vt.QuatfArray:
    """(J, 3) axis-angle rad -> J quaternions (GfQuatf stores imaginary xyz then real w, as scipy's order)."""
    return Vt.QuatfArray.FromNumpy(Rotation.from_rotvec(rotvec).as_quat().astype(np.float32))


def skinning_influences(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, J) dense skinning weights -> joint indices and weights (V, K) int32 / float32, K = the most joints any
    vertex uses; unused slots carry weight 0. Exact: no weight is pruned."""
    k = max(int((weights > 0).sum(axis=1).max()), 1)
    order = np.argsort(-weights, axis=1, kind="stable")[:, :k]
    picked = np.take_along_axis(weights, order, axis=1)
    return order.astype(np.int32), picked.astype(np.float32)


def _define_person(stage: Usd.Stage, path: Sdf.Path, motion: SmplMotion, body: BodyModelData,
                   frames: np.ndarray) -> None:
    parents = [int(p) for p in body.parents]
    names = joint_paths(parents)
    joints_rest = rest_joints(body, motion.betas)  # (24, 3) canonical frame
    offsets = joints_rest.copy()
    offsets[1:] -= joints_rest[parents[1:]]

    root = UsdSkel.Root.Define(stage, path)
    skel = UsdSkel.Skeleton.Define(stage, path.AppendChild("Skel"))
    skel.CreateJointsAttr(Vt.TokenArray(names))
    skel.CreateJointNamesAttr(Vt.TokenArray(list(SMPL24)))
    skel.CreateBindTransformsAttr(_translation_matrices(joints_rest))
    skel.CreateRestTransformsAttr(_translation_matrices(offsets))

    anim = UsdSkel.Animation.Define(stage, path.AppendChild("Anim"))
    anim.CreateJointsAttr(Vt.TokenArray(names))
    anim.CreateScalesAttr(Vt.Vec3hArray.FromNumpy(np.ones((len(names), 3), np.float16)))
    rot_attr, trans_attr = anim.CreateRotationsAttr(), anim.CreateTranslationsAttr()
    pose = np.concatenate([motion.global_orient[:, None], motion.body_pose], axis=1)  # (T, 24, 3)
    for t, frame in enumerate(motion.frame):
        local = offsets.copy()
        local[0] = joints_rest[0] + motion.transl[t]
        code = Usd.TimeCode(float(frame))
        rot_attr.Set(_quaternions(pose[t]), code)
        trans_attr.Set(Vt.Vec3fArray.FromNumpy(local.astype(np.float32)), code)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])

    shaped = rest_vertices(body, motion.betas)
    mesh = UsdGeom.Mesh.Define(stage, path.AppendChild("Body"))
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(shaped.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(body.faces), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(body.faces.reshape(-1).astype(np.int32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*shaped.min(axis=0)), Gf.Vec3f(*shaped.max(axis=0))]))
    colour = PERSON_COLOURS[motion.person_id % len(PERSON_COLOURS)]
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(*colour)]))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    indices, weights = skinning_influences(body.weights)
    k = indices.shape[1]
    binding.CreateJointIndicesPrimvar(False, k).Set(Vt.IntArray.FromNumpy(indices.reshape(-1)))
    binding.CreateJointWeightsPrimvar(False, k).Set(Vt.FloatArray.FromNumpy(weights.reshape(-1)))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))

    # Hide the boxer on bout frames where the motion has no sample (USD would otherwise hold the last pose).
    present = np.isin(frames, motion.frame)
    visibility = root.CreateVisibilityAttr()
    if present.all():
        visibility.Set(UsdGeom.Tokens.inherited)
    else:
        for frame, here in zip(frames, present):
            visibility.Set(UsdGeom.Tokens.inherited if here else UsdGeom.Tokens.invisible, Usd.TimeCode(float(frame)))
    root.GetPrim().SetCustomDataByKey("ringcap:person_id", int(motion.person_id))


def camera_to_world_usd(camera: Camera) -> np.ndarray:
    """(4, 4) USD local-to-world matrix (row-vector convention) of a camera: USD cameras look down -Z with +Y up,
    OpenCV ones down +Z with +Y down, so the camera axes are flipped in Y and Z."""
    rot = camera.R.T @ np.diag([1.0, -1.0, -1.0])  # USD camera axes in world coordinates (columns)
    m = np.eye(4)
    m[:3, :3] = rot.T
    m[3, :3] = camera.center
    return m


def _define_camera(stage: Usd.Stage, path: Sdf.Path, camera: Camera) -> None:
    w, h = camera.image_size
    fx, fy, cx, cy = camera.K[0, 0], camera.K[1, 1], camera.K[0, 2], camera.K[1, 2]
    pitch = SENSOR_WIDTH_MM / w / 100.0  # tenths of a scene unit (0.1 m) per pixel
    cam = UsdGeom.Camera.Define(stage, path)
    cam.AddTransformOp().Set(Gf.Matrix4d(camera_to_world_usd(camera).tolist()))
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(float(fx * pitch))
    cam.CreateHorizontalApertureAttr(float(w * pitch))
    cam.CreateVerticalApertureAttr(float(h * pitch * fx / fy))  # square pixels in USD: fold fy into the height
    # Principal point: OpenCV pixel centres, the image spans [-0.5, w - 0.5]. USD's offsets move the filmback
    # (+x right, +y up) relative to the optical axis: an axis right of the image centre is a filmback moved left.
    cam.CreateHorizontalApertureOffsetAttr(float(-(cx - (w - 1) / 2.0) * pitch))
    cam.CreateVerticalApertureOffsetAttr(float((cy - (h - 1) / 2.0) * pitch * fx / fy))
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.05, 1000.0))
    prim = cam.GetPrim()
    prim.CreateAttribute("ringcap:K", Sdf.ValueTypeNames.Matrix3d, custom=True).Set(Gf.Matrix3d(camera.K.tolist()))
    prim.CreateAttribute("ringcap:distortion", Sdf.ValueTypeNames.DoubleArray, custom=True).Set(
        Vt.DoubleArray([float(d) for d in camera.dist]))
    prim.CreateAttribute("ringcap:imageSize", Sdf.ValueTypeNames.Int2, custom=True).Set(Gf.Vec2i(w, h))


FLOOR_MARGIN_M = 1.5  # the floor plane reaches this far beyond the people's pelvis positions, m


def floor_extent(motions: Sequence[SmplMotion], body: BodyModelData, world_to_floor: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Where the people are on the floor: ((2,) centre, (2,) size) m in the floor frame's x, y, of the rectangle
    around every pelvis position, widened by :data:`FLOOR_MARGIN_M` on each side."""
    pelvis = np.concatenate([m.transl + rest_joints(body, m.betas)[0] for m in motions])  # (N, 3) world m
    xy = (pelvis @ world_to_floor[:3, :3].T + world_to_floor[:3, 3])[:, :2]
    low, high = xy.min(axis=0) - FLOOR_MARGIN_M, xy.max(axis=0) + FLOOR_MARGIN_M
    return (low + high) / 2.0, high - low


def _define_floor(stage: Usd.Stage, path: Sdf.Path, world_to_floor: np.ndarray, motions: Sequence[SmplMotion],
                  body: BodyModelData, source: str | None) -> None:
    floor = UsdGeom.Xform.Define(stage, path)
    floor_to_world = np.linalg.inv(world_to_floor)
    floor.AddTransformOp().Set(Gf.Matrix4d(floor_to_world.T.tolist()))  # USD: row vectors, translation last row
    prim = floor.GetPrim()
    prim.CreateAttribute("ringcap:worldToFloor", Sdf.ValueTypeNames.Matrix4d, custom=True).Set(
        Gf.Matrix4d(world_to_floor.T.tolist()))
    if source:
        prim.SetCustomDataByKey("ringcap:floor_source", source)
    centre, size = floor_extent(motions, body, world_to_floor)
    plane = UsdGeom.Plane.Define(stage, path.AppendChild("Plane"))
    plane.CreateAxisAttr(UsdGeom.Tokens.z)
    plane.CreateWidthAttr(float(size[0]))
    plane.CreateLengthAttr(float(size[1]))
    plane.CreateDoubleSidedAttr(True)
    half = Gf.Vec3f(float(size[0] / 2), float(size[1] / 2), 0.0)
    plane.CreateExtentAttr(Vt.Vec3fArray([-half, half]))
    plane.AddTranslateOp().Set(Gf.Vec3d(float(centre[0]), float(centre[1]), 0.0))
    plane.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(0.6, 0.6, 0.6)]))


def build_bout_stage(motions: Sequence[SmplMotion], body: BodyModelData, rig: Rig | None, *, fps_hz: float,
                     metadata: Mapping[str, Any] | None = None, world_to_floor: np.ndarray | None = None,
                     floor_source: str | None = None) -> Usd.Stage:
    """SMPL motions of one bout (+ its cameras, + its floor) -> an in-memory USD stage (layout in the module
    docstring).

    ``metadata`` (JSON-like scalars/strings: bout, camset, source, ringcap version) goes to the root layer's
    customLayerData and ``/Bout``'s customData under ``ringcap:``. ``world_to_floor`` (4, 4) the rigid transform
    of the bout's world to its floor frame (column-vector convention, as the ground json and the physics table's
    ``floor_frame``), None when the floor is not known; ``floor_source`` where it came from.
    """
    if not motions:
        raise StageError("no person to export to USD")
    if not fps_hz > 0:
        raise StageError(f"fps must be > 0, got {fps_hz}")
    frames = np.unique(np.concatenate([m.frame for m in motions]))
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(float(fps_hz))
    stage.SetFramesPerSecond(float(fps_hz))
    stage.SetStartTimeCode(float(frames[0]))
    stage.SetEndTimeCode(float(frames[-1]))
    top = UsdGeom.Xform.Define(stage, "/Bout")
    stage.SetDefaultPrim(top.GetPrim())
    info = {f"ringcap:{k}": v for k, v in (metadata or {}).items() if v is not None}
    for key, value in info.items():
        top.GetPrim().SetCustomDataByKey(key, value)
    stage.GetRootLayer().customLayerData = info
    UsdGeom.Scope.Define(stage, "/Bout/Boxers")
    for motion in motions:
        _define_person(stage, Sdf.Path(f"/Bout/Boxers/person_{motion.person_id}"), motion, body, frames)
    if rig is not None:
        UsdGeom.Scope.Define(stage, "/Bout/Cameras")
        for camera in rig:
            _define_camera(stage, Sdf.Path(f"/Bout/Cameras/{Tf.MakeValidIdentifier(camera.name)}"), camera)
    if world_to_floor is not None:
        _define_floor(stage, Sdf.Path("/Bout/Floor"), _rigid(world_to_floor), motions, body, floor_source)
    return stage


def _rigid(matrix: np.ndarray) -> np.ndarray:
    """A (4, 4) rigid transform as float64, or a StageError saying why it is not one."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4) or not np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-6) \
            or np.linalg.det(m[:3, :3]) < 0 or not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise StageError(f"the floor transform is not a rigid 4x4 transform: {m.tolist()}")
    return m


def write_bout_usd(path: str | os.PathLike[str], motions: Sequence[SmplMotion], body: BodyModelData,
                   rig: Rig | None, *, fps_hz: float, metadata: Mapping[str, Any] | None = None,
                   world_to_floor: np.ndarray | None = None, floor_source: str | None = None) -> None:
    """Write :func:`build_bout_stage`'s stage to ``path`` atomically (``.usd``/``.usdc`` binary, ``.usda`` text)."""
    stage = build_bout_stage(motions, body, rig, fps_hz=fps_hz, metadata=metadata, world_to_floor=world_to_floor,
                             floor_source=floor_source)
    with atomic_path(path) as tmp:
        if not stage.GetRootLayer().Export(os.fspath(tmp)):
            raise StageError(f"USD could not write {os.fspath(path)!r}")


def validation_errors(path: str | os.PathLike[str]) -> list[str]:
    """Open ``path`` with usd-core and run its compliance checks; the errors found (empty = compliant).

    usd-core 26 replaced ``UsdUtils.ComplianceChecker`` by the UsdValidation framework (the same rules: stage
    metadata, encapsulation, skel / material binding APIs, composition, attribute types); the usdz package rules
    are skipped (this is not a package). Older usd-core falls back to the ComplianceChecker.
    """
    stage = Usd.Stage.Open(os.fspath(path))
    if stage is None:
        return [f"usd-core cannot open {os.fspath(path)!r}"]
    try:
        from pxr import UsdValidation
    except ImportError:  # usd-core < 24.11
        from pxr import UsdUtils

        checker = UsdUtils.ComplianceChecker(skipARKitRootLayerCheck=True)
        checker.CheckCompliance(os.fspath(path))
        return list(checker.GetErrors()) + list(checker.GetFailedChecks())
    registry = UsdValidation.ValidationRegistry()
    metadata = [m for m in registry.GetAllValidatorMetadata()
                if "UsdzValidators" not in m.GetKeywords() and not m.isSuite]
    context = UsdValidation.ValidationContext(metadata, True)
    errors = context.Validate(stage)
    return [e.GetErrorAsString() for e in errors
            if not e.HasNoError() and e.GetType() in (UsdValidation.ValidationErrorType.Error,
                                                      UsdValidation.ValidationErrorType.Warn)]
