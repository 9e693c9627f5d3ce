"""The fitting stage's door: triangulated joints + associated 2D keypoints -> SMPL parameters per person and frame.

Steps: gather the 3D targets (confidence by triangulation source) and the undistorted 2D keypoints per view on
the triangulation's frame grid -> shape pass: the staged schedule on ``shape_frames`` well-triangulated frames per
person, without L_smooth, gives beta (shared over the bout) -> pose pass: windows of ``chunk_frames`` frames that
overlap by ``overlap_frames``, each initialised from the triangulated torso (root) and the previous window, fitted
with beta held, cross-faded over the overlap -> joints from the body model. Memory is bounded by the window.
:func:`fit_bout` runs both passes; the workflow runs :func:`fit_shape` once per bout and :func:`fit_poses` once
per time segment (:mod:`ringcap.segments`), joined by :func:`ringcap.fit.join.join_fits`.

World frame: the fit computes in the rig's frame (:func:`rig_frame`) and maps its result back, and nothing in it
assumes the world's z is up or the floor at z = 0 (the root is optimised in the body's own axes, see
:func:`ringcap.fit.optimise.fit_window`): a calibration moved to another world frame gives the same fit, moved.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from ringcap.associate.result import Association
from ringcap.body import BodyModelData, rest_joints
from ringcap.cameras import Camera, Rig
from ringcap.errors import StageError
from ringcap.fit.model import FitBody, continuous_rotvec, initial_body_pose, initial_root, reduced_body
from ringcap.fit.optimise import WindowData, WindowParams, fit_window, nearest_representative
from ringcap.fit.priors import Priors
from ringcap.fit.result import SMPLFit
from ringcap.fit.settings import FitSettings
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.segments import crossfade_weights
from ringcap.triangulate.stage import Joints3D, Source

N_JOINTS = 17
MIN_SHAPE_JOINTS = 12  # a frame of the shape pass needs this many triangulated joints


def _observations(joints3d: Joints3D, keypoints: Keypoints2D, association: Association, rig: Rig,
                  settings: FitSettings, bout: str | None) -> WindowData:
    """The whole bout as one :class:`WindowData` (P, T) on the triangulation's frames and persons."""
    n_t, n_p = len(joints3d.frame), len(joints3d.person_id)
    conf3 = _confidence_3d(joints3d, settings)
    xy = np.full((len(rig), n_t, n_p, N_JOINTS, 2), np.nan)
    conf2 = np.zeros((len(rig), n_t, n_p, N_JOINTS))
    if len(association):
        cam_index = {name: i for i, name in enumerate(rig.names)}
        unknown = sorted(set(np.unique(association.camera)) - set(cam_index))
        if unknown:
            raise StageError(f"association names cameras not in the rig: {unknown}", bout=bout)
        if association.row.max() >= len(keypoints) or association.row.min() < 0:
            raise StageError(f"association rows point outside the keypoints table ({len(keypoints)} rows)", bout=bout)
        ti = np.searchsorted(joints3d.frame, association.frame)
        pi = np.searchsorted(joints3d.person_id, association.person_id)
        ok = (ti < n_t) & (pi < n_p)
        ok[ok] &= (joints3d.frame[ti[ok]] == association.frame[ok]) & (joints3d.person_id[pi[ok]]
                                                                       == association.person_id[ok])
        ci = np.array([cam_index[c] for c in association.camera], dtype=np.int64)
        rows = association.row[ok]
        xy[ci[ok], ti[ok], pi[ok]] = keypoints.xy[rows]
        conf2[ci[ok], ti[ok], pi[ok]] = np.nan_to_num(keypoints.confidence[rows])
    und = rig.undistort_points(xy)  # once, (C, T, P, 17, 2) ideal-pinhole px
    conf2 = np.where((conf2 >= settings.min_confidence_2d) & np.isfinite(und).all(axis=-1), conf2, 0.0)
    scale = _pixel_scale(joints3d.points, rig, settings.reference_px_per_m)
    return WindowData(np.moveaxis(joints3d.points, 0, 1), np.moveaxis(conf3, 0, 1), np.moveaxis(und, 1, 2),
                      np.moveaxis(conf2, 1, 2), rig.projection_matrices(), np.moveaxis(scale, 1, 2))


def _confidence_3d(joints3d: Joints3D, settings: FitSettings) -> np.ndarray:
    """(T, P, 17) confidence of each triangulated joint as a 3D target (by its source, 0 where missing)."""
    source = joints3d.source
    conf3 = np.select([source == Source.TRIANGULATED, source == Source.SPLINE, source == Source.EKF],
                      [settings.confidence_triangulated, settings.confidence_spline, settings.confidence_ekf], 0.0)
    # A joint triangulated from few views has no redundancy (its 2D term already holds all its evidence) and a
    # weak depth: its 3D confidence grows with the views up to views_full_confidence.
    redundancy = np.clip((joints3d.n_views - 1) / max(settings.views_full_confidence - 1, 1), 0.0, 1.0)
    conf3 = np.where(source == Source.TRIANGULATED, conf3 * redundancy, conf3)
    return np.where(np.isfinite(joints3d.points).all(axis=-1), conf3, 0.0)


def _pixel_scale(points: np.ndarray, rig: Rig, reference_px_per_m: float | None) -> np.ndarray:
    """(T, P, 17, 3) triangulated m -> (C, T, P) reference px per px of each view at each person.

    A view images 1 m at a person depth Z away as f / Z px; its residuals are multiplied by
    reference / (f / Z) so that the 2D term weighs a view by the metric error it sees, whatever its resolution
    (Z: the median depth of the person's joints in that frame, else over the bout; 1 where unknown or None).
    """
    n_t, n_p = points.shape[:2]
    if reference_px_per_m is None:
        return np.ones((len(rig), n_t, n_p))
    out = np.ones((len(rig), n_t, n_p))
    for c, cam in enumerate(rig):
        depth = cam.world_to_camera(points)[..., 2]  # (T, P, 17)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN person-frames
            z = np.nanmedian(depth, axis=-1)  # (T, P)
            z = np.where(np.isfinite(z), z, np.nanmedian(depth.reshape(-1, n_p).T, axis=-1)[None])
        focal = 0.5 * (cam.K[0, 0] + cam.K[1, 1])
        out[c] = np.where(np.isfinite(z) & (z > 0), reference_px_per_m * z / focal, 1.0)
    return out


def _take(data: WindowData, frames: np.ndarray) -> WindowData:
    """Per-person frame selection: frames (P, K) indices -> a (P, K) window."""
    p = np.arange(data.target_3d.shape[0])[:, None]
    return WindowData(data.target_3d[p, frames], data.confidence_3d[p, frames], data.observed_2d[:, p, frames],
                      data.confidence_2d[:, p, frames], data.projections, data.pixel_scale[:, p, frames])


def _slice(data: WindowData, start: int, stop: int) -> WindowData:
    return WindowData(data.target_3d[:, start:stop], data.confidence_3d[:, start:stop],
                      data.observed_2d[:, :, start:stop], data.confidence_2d[:, :, start:stop], data.projections,
                      data.pixel_scale[:, :, start:stop])


def _initial(body: BodyModelData, betas: np.ndarray, target: np.ndarray) -> WindowParams:
    """betas (P, S), target (P, T, 17, 3) m -> root from the torso, limbs pointed along the keypoints."""
    roots = [initial_root(body, betas[p], target[p]) for p in range(target.shape[0])]
    go, tr = np.stack([r[0] for r in roots]), np.stack([r[1] for r in roots])
    bp = np.stack([initial_body_pose(body, betas[p], target[p], go[p]) for p in range(target.shape[0])])
    return WindowParams(betas, go, bp, tr)


def _shape_frames(confidence_3d: np.ndarray, source_ok: np.ndarray, count: int) -> np.ndarray:
    """(P, T) triangulated-joint counts -> (P, K) evenly spread frame indices with enough joints (padded)."""
    picks = []
    for p in range(source_ok.shape[0]):
        good = np.flatnonzero(source_ok[p] >= MIN_SHAPE_JOINTS)
        if good.size == 0:
            good = np.flatnonzero(confidence_3d[p].sum(-1) > 0)
        if good.size == 0:
            good = np.zeros(1, dtype=np.int64)
        picks.append(good[np.linspace(0, good.size - 1, count).round().astype(np.int64)])
    return np.stack(picks)


def windows(n_frames: int, chunk: int, overlap: int) -> list[tuple[int, int]]:
    """[(start, stop)) windows of at most ``chunk`` frames covering ``n_frames``, consecutive ones sharing
    ``overlap`` frames."""
    out, start = [], 0
    while True:
        stop = min(start + chunk, n_frames)
        out.append((start, stop))
        if stop == n_frames:
            return out
        start = stop - overlap


def _blend_into(full: WindowParams, part: WindowParams, start: int, overlap: int) -> None:
    """Write ``part`` (frames start..) into ``full``, cross-fading linearly over its first ``overlap`` frames.

    The root orientation is cross-faded along the rotation from the old to the new one (the same fade in any world
    frame; a linear fade of world axis-angle vectors is not), the body pose and translation linearly."""
    n = part.global_orient.shape[1]
    ramp = crossfade_weights(n, overlap)
    for name in ("body_pose", "transl"):
        old, new = getattr(full, name)[:, start:start + n], getattr(part, name)
        w = ramp.reshape((1, n) + (1,) * (new.ndim - 2))
        old[...] = (1 - w) * old + w * new
    old_root = full.global_orient[:, start:start + n]
    a, b = Rotation.from_rotvec(old_root.reshape(-1, 3)), Rotation.from_rotvec(part.global_orient.reshape(-1, 3))
    blended = a * Rotation.from_rotvec((a.inv() * b).as_rotvec() * np.tile(ramp, old_root.shape[0])[:, None])
    old_root[...] = nearest_representative(blended.as_rotvec().reshape(old_root.shape), part.global_orient)


def _forward_joints(fit_body: FitBody, params: WindowParams, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """All frames through the body model -> smpl24 (P, T, 24, 3), coco17 (P, T, 17, 3) m."""
    p, t = params.global_orient.shape[:2]
    smpl24, coco17 = np.zeros((p, t, 24, 3)), np.zeros((p, t, 17, 3))
    dtype = fit_body.model.v_template.dtype
    with torch.no_grad():
        for start, stop in windows(t, chunk, 0):
            n = stop - start
            tt = lambda a: torch.as_tensor(np.ascontiguousarray(a[:, start:stop]), dtype=dtype)  # noqa: E731
            out = fit_body.model(torch.as_tensor(params.betas, dtype=dtype).repeat_interleave(n, 0),
                                 tt(params.global_orient).reshape(-1, 3), tt(params.body_pose).reshape(-1, 23, 3),
                                 tt(params.transl).reshape(-1, 3))
            smpl24[:, start:stop] = out.joints.reshape(p, n, 24, 3).double().numpy()
            coco17[:, start:stop] = out.coco17.reshape(p, n, 17, 3).double().numpy()
    return smpl24, coco17


def rig_frame(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """The frame the fit computes in: origin at the mean camera centre, z the cameras' mean image "up" (upright to
    within their mean tilt: capture cameras stand upright), x the first camera's view levelled.

    Upright matters: in the first camera's own axes (z along its view) the Pose2Sim bystander seen by two cameras
    was fitted 89 mm from his triangulation, in this frame 62 mm (the man 22.5 / 22.0 mm): the fit's
    initialisation and priors still do best near upright, so the frame is upright and derived from the cameras.

    -> (rot (3, 3), origin (3,) m), x_rig = rot (x_world - origin). It moves with the calibration's world frame,
    so the numbers the fit optimises (in float32 by default) are the same whatever world frame the calibration
    uses: the fit's result is then the same, bit for bit up to the world's own rounding (in the world's own
    coordinates float32 rounding differs with the frame, and LBFGS had turned that into up to 8 mm)."""
    if len(rig) == 0:
        return np.eye(3), np.zeros(3)
    rotations = np.array([cam.R for cam in rig])
    up = rig.mean_image_up()
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else -rotations[0, 1]
    forward = rotations[0, 2] - (rotations[0, 2] @ up) * up  # the first camera's view, levelled
    if np.linalg.norm(forward) < 1e-6:
        forward = rotations[0, 0] - (rotations[0, 0] @ up) * up
    forward = forward / np.linalg.norm(forward)
    return np.stack([forward, np.cross(up, forward), up]), np.mean([cam.center for cam in rig], axis=0)


def _rig_in_frame(rig: Rig, rot: np.ndarray, origin: np.ndarray) -> Rig:
    """The cameras seen from the frame x' = rot (x - origin): x_cam = R x + t = (R rot^T) x' + (R origin + t)."""
    return Rig(tuple(Camera(c.name, c.K, c.dist, c.R @ rot.T, c.R @ origin + c.t, c.image_size) for c in rig))


def _params_to_world(body: BodyModelData, params: WindowParams, rot: np.ndarray, origin: np.ndarray
                     ) -> WindowParams:
    """Fitted parameters (P, T) in the frame x' = rot (x - origin) -> the world's: the root turned back, the
    pelvis (SMPL's translation + the rest pelvis) moved back, the axis-angle kept continuous over frames."""
    go, tr = np.empty_like(params.global_orient), np.empty_like(params.transl)
    for p in range(params.betas.shape[0]):
        pelvis = rest_joints(body, params.betas[p])[0]
        local = Rotation.from_rotvec(params.global_orient[p])
        go[p] = continuous_rotvec((Rotation.from_matrix(rot.T) * local).as_rotvec())
        tr[p] = (params.transl[p] + pelvis) @ rot + origin - pelvis
    return WindowParams(params.betas, go, params.body_pose, tr, params.stage_terms)


@dataclass(frozen=True, eq=False)
class ShapeFit:
    """The shape pass's result: person_id (P,) int64, betas (P, S) (shared by every frame and segment of the bout),
    loss_terms: stage name -> (P, len(ringcap.fit.optimise.TERMS)) each person's weighted terms at its end."""

    person_id: np.ndarray
    betas: np.ndarray
    loss_terms: dict[str, np.ndarray]


def _check_inputs(joints3d: Joints3D, fps_hz: float, bout: str | None) -> None:
    if not fps_hz > 0:
        raise StageError(f"fps must be > 0, got {fps_hz}", bout=bout)
    if len(joints3d.frame) == 0 or len(joints3d.person_id) == 0:
        raise StageError("the triangulation holds no frame or no person to fit", bout=bout)


def _frames_of(joints3d: Joints3D, association: Association, first: int, stop: int
               ) -> tuple[Joints3D, Association]:
    """The triangulation's frames ``first .. stop - 1`` (bout frame numbers) and the association's rows on them."""
    keep = (joints3d.frame >= first) & (joints3d.frame < stop)
    sub = replace(joints3d, frame=joints3d.frame[keep], points=joints3d.points[keep],
                  reproj_error_px=joints3d.reproj_error_px[keep], views_used=joints3d.views_used[keep],
                  source=joints3d.source[keep])
    return sub, association.select((association.frame >= first) & (association.frame < stop))


class _FitFrame:
    """What the shape and pose passes share: the reduced body, the rate-scaled settings and the rig frame."""

    def __init__(self, rig: Rig, body: BodyModelData, settings: FitSettings, fps_hz: float) -> None:
        dtype = torch.float64 if settings.double_precision else torch.float32
        self.fit_body = reduced_body(body, settings.smooth_vertices, dtype)
        self.n_betas = min(settings.num_betas, body.num_betas)
        self.settings = settings.at_frame_rate((fps_hz / settings.smooth_reference_fps) ** 2)
        self.rot, self.origin = rig_frame(rig)
        self.rig = _rig_in_frame(rig, self.rot, self.origin)

    def observations(self, joints3d: Joints3D, keypoints: Keypoints2D, association: Association,
                     settings: FitSettings, bout: str | None) -> WindowData:
        local = replace(joints3d, points=(joints3d.points - self.origin) @ self.rot.T)
        return _observations(local, keypoints, association, self.rig, settings, bout)


def fit_shape(joints3d: Joints3D, keypoints: Keypoints2D, association: Association, rig: Rig, body: BodyModelData,
              priors: Priors, settings: FitSettings, fps_hz: float, *, bout: str | None = None) -> ShapeFit:
    """The shape pass: beta per person from ``settings.shape_frames`` well-triangulated frames spread over the
    whole bout (the staged schedule without L_smooth). Arguments as :func:`fit_bout`'s. Only the picked frames'
    observations are gathered, so memory does not grow with the bout."""
    _check_inputs(joints3d, fps_hz, bout)
    frame = _FitFrame(rig, body, settings, fps_hz)
    triangulated = np.moveaxis((joints3d.source == Source.TRIANGULATED).sum(-1), 0, 1)  # (P, T)
    picks = _shape_frames(np.moveaxis(_confidence_3d(joints3d, settings), 0, 1), triangulated,
                          settings.shape_frames)
    used = np.unique(picks)  # the picked frames as a (sparse) grid of their own
    sub = replace(joints3d, frame=joints3d.frame[used], points=joints3d.points[used],
                  reproj_error_px=joints3d.reproj_error_px[used], views_used=joints3d.views_used[used],
                  source=joints3d.source[used])
    assoc = association.select(np.isin(association.frame, sub.frame))
    shape_data = _take(frame.observations(sub, keypoints, assoc, settings, bout), np.searchsorted(used, picks))
    shape_init = _initial(body, np.zeros((len(joints3d.person_id), frame.n_betas)), shape_data.target_3d)
    shape_fit = fit_window(frame.fit_body, priors, shape_data, shape_init, frame.settings, smooth=False)
    return ShapeFit(joints3d.person_id.astype(np.int64), shape_fit.betas, shape_fit.stage_terms)


def fit_poses(joints3d: Joints3D, keypoints: Keypoints2D, association: Association, rig: Rig, body: BodyModelData,
              priors: Priors, settings: FitSettings, fps_hz: float, shape: ShapeFit,
              frames: tuple[int, int] | None = None, *, bout: str | None = None) -> SMPLFit:
    """The pose pass with the shape's betas held, over bout frames ``frames`` = (first, stop) (None: the whole
    triangulation): windows of ``chunk_frames`` overlapping by ``overlap_frames``, cross-faded -- the whole bout's
    windows, clipped to the range, so that a segment fits the frames it holds in the windows the whole bout would
    (placed anew at each segment, 1.0 s and 1.5 s segments had differed by up to 3.8 mm per frame outside the
    seams: LBFGS stops short of convergence, and where a window lies matters; tests/test_segments.py). Returns the
    fit on the triangulation's frames in that range (every person of the triangulation, NaN where absent); its
    ``loss_terms["pose"]`` are frame-weighted means over the windows."""
    _check_inputs(joints3d, fps_hz, bout)
    if not np.array_equal(shape.person_id, joints3d.person_id):
        raise StageError(f"the shape fit's persons {shape.person_id.tolist()} are not the triangulation's "
                         f"{joints3d.person_id.tolist()}", bout=bout)
    grid = windows(len(joints3d.frame), settings.chunk_frames, settings.overlap_frames)  # the bout's windows
    offset = 0
    if frames is not None:
        offset = int(np.searchsorted(joints3d.frame, frames[0]))
        joints3d, association = _frames_of(joints3d, association, *frames)
        if len(joints3d.frame) == 0:
            raise StageError(f"the triangulation has no frame in {frames[0]}..{frames[1] - 1}", bout=bout)
    frame = _FitFrame(rig, body, settings, fps_hz)
    data = frame.observations(joints3d, keypoints, association, settings, bout)
    n_t = data.target_3d.shape[1]
    betas = shape.betas
    full = _initial(body, betas, data.target_3d)
    previous_stop = 0
    pose_terms: dict[str, np.ndarray] = {}
    # The bout's windows clipped to these frames: a segment's windows are the whole bout's wherever it holds them.
    own = [(max(a - offset, 0), min(b - offset, n_t)) for a, b in grid if b > offset and a < offset + n_t]
    for start, stop in own:
        init = WindowParams(betas, full.global_orient[:, start:stop].copy(), full.body_pose[:, start:stop].copy(),
                            full.transl[:, start:stop].copy())
        part = fit_window(frame.fit_body, priors, _slice(data, start, stop), init, frame.settings, fit_betas=False)
        _blend_into(full, part, start, max(previous_stop - start, 0))
        previous_stop = stop
        for name, terms in part.stage_terms.items():  # per-frame means -> frame-weighted sums over windows
            pose_terms[name] = pose_terms.get(name, 0.0) + terms * (stop - start) / n_t

    full = _params_to_world(body, full, frame.rot, frame.origin)
    present = np.moveaxis((joints3d.source != Source.MISSING).any(-1), 0, 1)  # (P, T)
    return fit_from_params(frame.fit_body, joints3d.frame, joints3d.person_id, full, present, settings.chunk_frames,
                           {"shape": shape.loss_terms, "pose": pose_terms})


def fit_from_params(fit_body: FitBody, frames: np.ndarray, person_id: np.ndarray, params: WindowParams,
                    present: np.ndarray, chunk: int, loss_terms: dict[str, dict[str, np.ndarray]]) -> SMPLFit:
    """World-frame parameters (P, T) -> the :class:`SMPLFit` (T, P) with its joints from the body model, NaN where
    ``present`` (P, T) is False."""
    smpl24, coco17 = _forward_joints(fit_body, params, chunk)
    t_first = lambda a: np.where(present.reshape(present.shape + (1,) * (a.ndim - 2)), a, np.nan).swapaxes(0, 1)  # noqa: E731
    return SMPLFit(frames.astype(np.int64), person_id.astype(np.int64), params.betas,
                   t_first(params.global_orient), t_first(params.body_pose), t_first(params.transl),
                   t_first(smpl24), t_first(coco17), loss_terms=loss_terms)


def fit_bout(joints3d: Joints3D, keypoints: Keypoints2D, association: Association, rig: Rig, body: BodyModelData,
             priors: Priors, settings: FitSettings, fps_hz: float, *, bout: str | None = None) -> SMPLFit:
    """Fit SMPL (shared beta, per-frame pose and translation) to one bout's triangulated and 2D joints: the shape
    pass (:func:`fit_shape`) then the pose pass over the whole bout (:func:`fit_poses`).

    joints3d: the triangulation (T, P) grid; keypoints/association: the camera set's 2D detections and their
    persons (rows outside the grid are ignored); rig: the camera set's cameras (the cameras the association
    names). ``fps_hz`` scales L_smooth's per-frame differences to the settings' reference rate. Returns the fit on
    the triangulation's grid, NaN where the triangulation has no joint of a person.
    """
    shape = fit_shape(joints3d, keypoints, association, rig, body, priors, settings, fps_hz, bout=bout)
    return fit_poses(joints3d, keypoints, association, rig, body, priors, settings, fps_hz, shape, bout=bout)
