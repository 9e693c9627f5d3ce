"""What the QA checks and the plots over time read, computed from a bout's tables (no ground truth needed):
per camera the 2D detections' confidence, association and track segments; per person and frame the
triangulation's reprojection error, views and fill, bone lengths, the fit's residual and 2D reprojection, the
physics motion's distance to the fit, force, penetration, feet height and lost frames.

Everything here is measured from :class:`ringcap.qa.data.BoutData`; nothing is read from files.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from ringcap.qa.camera_evidence import camera_evidence_of, track_segments  # noqa: F401 (re-exported)
from ringcap.qa.data import BoutData
from ringcap.qa.evidence_types import BoutEvidence, CameraEvidence, PersonSeries  # noqa: F401 (re-exported)
from ringcap.triangulate.stage import Source

# Limbs and trunk (COCO17 pairs) whose lengths a rigid skeleton keeps; the face's short bones are left out (their
# relative noise says nothing about the body).
LIMB_BONES: tuple[tuple[int, int], ...] = (
    (5, 7), (7, 9), (6, 8), (8, 10), (5, 6), (11, 12), (5, 11), (6, 12), (11, 13), (13, 15), (12, 14), (14, 16))
SMPL24_FEET = (7, 8, 10, 11)  # ankles and feet of the SMPL24 layout


def _frame_grid(data: BoutData) -> np.ndarray:
    if data.joints is not None and len(data.joints.frame):
        return np.asarray(data.joints.frame, np.int64)
    if data.keypoints is not None and len(data.keypoints):
        return np.arange(int(data.keypoints.frame.min()), int(data.keypoints.frame.max()) + 1)
    first, n = int(data.manifest.get("first_frame") or 0), int(data.manifest.get("n_frames") or 0)
    return np.arange(first, first + n)


def _median_over(values: np.ndarray, mask: np.ndarray, axis: int = -1) -> np.ndarray:
    with np.errstate(all="ignore"):
        masked = np.where(mask, values, np.nan).astype(np.float64)
        out = np.full(np.delete(masked.shape, axis), np.nan)
        has = np.isfinite(masked).any(axis=axis)
        out[has] = np.nanmedian(np.moveaxis(masked, axis, -1)[has], axis=-1)
    return out


def _nanmean(values: np.ndarray, axis: int) -> np.ndarray:
    """NaN-aware mean that gives NaN for all-NaN slices without a warning (absent persons are expected)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(values, axis=axis)


def _on_grid(frames: np.ndarray, src_frames: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(T_src, ...) values on ``src_frames`` -> (T, ...) on ``frames`` (NaN where absent)."""
    out = np.full((len(frames),) + values.shape[1:], np.nan)
    idx = np.searchsorted(frames, src_frames)
    ok = (idx < len(frames)) & (frames[np.minimum(idx, len(frames) - 1)] == src_frames) if len(frames) else idx < 0
    out[idx[ok]] = values[ok]
    return out


def camera_evidence(data: BoutData, frames: np.ndarray) -> dict[str, CameraEvidence]:
    """Per camera of the set: detections, their confidence, the associated share and the track segments."""
    if data.keypoints is None:
        return {}
    cameras = data.rig.names if data.rig is not None else data.keypoints.cameras
    rows = data.association.row if data.association is not None else None
    return camera_evidence_of(data.keypoints, cameras, frames, data.fps, rows)


def bone_length_cv(points: np.ndarray, triangulated: np.ndarray) -> float | None:
    """(T, 17, 3) m one person's joints, (T, 17) bool -> median over limbs of std / mean of the limb's length over
    the frames where both its ends are triangulated (None: no limb measured in 5 frames)."""
    cvs = []
    for a, b in LIMB_BONES:
        ok = triangulated[:, a] & triangulated[:, b]
        if ok.sum() < 5:
            continue
        length = np.linalg.norm(points[ok, a] - points[ok, b], axis=-1)
        if length.mean() > 0:
            cvs.append(float(length.std() / length.mean()))
    return float(np.median(cvs)) if cvs else None


def _fit_reprojection_px(data: BoutData, frames: np.ndarray, person_ids: np.ndarray) -> np.ndarray | None:
    """(T, P) median px over views and confident joints between the fitted COCO17 joints projected into each
    associated camera and that camera's 2D detection."""
    fit, assoc, kp, rig = data.fit, data.association, data.keypoints, data.rig
    if fit is None or assoc is None or kp is None or rig is None or len(assoc) == 0:
        return None
    out = np.full((len(frames), len(person_ids)), np.nan)
    fit_t = {int(f): i for i, f in enumerate(fit.frame)}
    fit_p = {int(p): i for i, p in enumerate(fit.person_id)}
    grid_t = {int(f): i for i, f in enumerate(frames)}
    grid_p = {int(p): i for i, p in enumerate(person_ids)}
    per_cell: dict[tuple[int, int], list[float]] = {}
    for cam in rig.names:
        sel = np.flatnonzero(assoc.camera == cam)
        keep = np.asarray([i for i in sel if int(assoc.frame[i]) in fit_t and int(assoc.person_id[i]) in fit_p],
                          dtype=np.int64)
        if not keep.size:
            continue
        ti = np.array([fit_t[int(f)] for f in assoc.frame[keep]])
        pi = np.array([fit_p[int(p)] for p in assoc.person_id[keep]])
        projected = rig[cam].project(fit.joints_coco17[ti, pi])  # (M, 17, 2)
        rows = assoc.row[keep]
        observed = kp.predicted_xy[rows]
        err = np.linalg.norm(projected - observed, axis=-1)  # (M, 17), NaN where not predicted
        med = _median_over(err, np.isfinite(err))
        for i, m in zip(keep.tolist(), med.tolist()):
            if np.isfinite(m):
                per_cell.setdefault((int(assoc.frame[i]), int(assoc.person_id[i])), []).append(m)
    for (f, p), values in per_cell.items():
        if f in grid_t and p in grid_p:
            out[grid_t[f], grid_p[p]] = float(np.median(values))
    return out


FloorPlane = tuple[np.ndarray, float]  # (unit normal (3,), offset m): the floor is normal . x + offset = 0


def floor_plane_at(z_m: float) -> FloorPlane:
    """The horizontal floor z = ``z_m`` of a world with Z up."""
    return np.array([0.0, 0.0, 1.0]), -float(z_m)


def _lowest_height_m(points: np.ndarray, floor: FloorPlane) -> np.ndarray:
    """(..., J, 3) m -> (...) m: the lowest of the points' signed heights over the floor plane."""
    normal, offset = floor
    return np.min(points @ normal + offset, axis=-1)


def _physics_series(data: BoutData, frames: np.ndarray, pid: int, floor: FloorPlane) -> dict[str, np.ndarray]:
    table = data.physics
    if table is None or table.num_rows == 0:
        return {}
    person = table["person_id"].to_numpy()
    rows = np.flatnonzero(person == pid)
    if rows.size == 0:
        return {}
    frame = table["frame"].to_numpy()[rows].astype(np.int64)
    order = np.argsort(frame)
    rows, frame = rows[order], frame[order]
    col = lambda name: np.asarray(table[name].to_numpy(zero_copy_only=False), dtype=np.float64)[rows]  # noqa: E731
    joints = np.asarray(table["smpl24_m"].combine_chunks().flatten().to_numpy(), np.float64).reshape(
        table.num_rows, 24, 3)[rows]
    out = {"penetration_mm": col("penetration_mm"), "floor_penetration_mm": col("floor_penetration_mm"),
           "residual_force_n": col("residual_force_n"),
           "physics_feet_height_m": _lowest_height_m(joints[:, SMPL24_FEET], floor),
           "lost": np.asarray(table["lost"].to_numpy(zero_copy_only=False), dtype=np.float64)[rows]}
    if data.fit is not None and pid in data.fit.person_id.tolist():
        p = data.fit.person_id.tolist().index(pid)
        fitted = _on_grid(frame, np.asarray(data.fit.frame, np.int64), data.fit.joints_smpl24[:, p])
        with np.errstate(invalid="ignore"):
            out["physics_to_fit_mm"] = _nanmean(np.linalg.norm(joints - fitted, axis=-1), axis=-1) * 1000.0
    return {k: _on_grid(frames, frame, v) for k, v in out.items()}


def gather_evidence(data: BoutData, floor: FloorPlane = floor_plane_at(0.0),
                    truth: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> BoutEvidence:
    """Everything the checks and plots read, from the bout's tables. ``floor``: the plane feet heights are measured
    from (the ground stage's, where it ran). ``truth`` = (frames (F,), person ids (G,), points (F, G, 17, 3) m) of a
    synthetic bout, matched to the estimated persons by mean distance."""
    frames = _frame_grid(data)
    n_boxers = data.manifest.get("n_boxers")
    cameras = camera_evidence(data, frames)
    persons: dict[int, PersonSeries] = {}
    joints = data.joints
    if joints is not None and len(joints.frame):
        fit_reproj = _fit_reprojection_px(data, frames, joints.person_id)
        for p, pid in enumerate(joints.person_id.tolist()):
            src = joints.source[:, p]
            tri, present = src == Source.TRIANGULATED, src != Source.MISSING
            with np.errstate(invalid="ignore"):
                filled = np.where(present.any(axis=1), ((src == Source.SPLINE) | (src == Source.EKF)).sum(axis=1)
                                  / np.maximum(present.sum(axis=1), 1), np.nan)
            used = np.asarray(joints.views_used[:, p].any(axis=(0, 1)), dtype=bool)  # (C,)
            series: dict = dict(
                reprojection_px=_median_over(joints.reproj_error_px[:, p], tri),
                views=_median_over(joints.n_views[:, p].astype(np.float64), tri), filled=filled,
                present=present.any(axis=1),
                cameras_seen=tuple(c for c, u in zip(joints.cameras, used.tolist()) if u),
                bone_length_cv=bone_length_cv(joints.points[:, p], tri))
            if data.fit is not None and pid in data.fit.person_id.tolist():
                q = data.fit.person_id.tolist().index(pid)
                fit_frames = np.asarray(data.fit.frame, np.int64)
                fitted = _on_grid(frames, fit_frames, data.fit.joints_coco17[:, q])
                with np.errstate(invalid="ignore"):
                    dist = np.linalg.norm(fitted - joints.points[:, p], axis=-1)
                    series["fit_residual_mm"] = _nanmean(np.where(present, dist, np.nan), axis=-1) * 1000.0
                feet = _on_grid(frames, fit_frames, data.fit.joints_smpl24[:, q][:, SMPL24_FEET])
                series["fit_feet_height_m"] = _lowest_height_m(feet, floor)
            if fit_reproj is not None:
                series["fit_reprojection_px"] = fit_reproj[:, p]
            series.update(_physics_series(data, frames, int(pid), floor))
            persons[int(pid)] = PersonSeries(**series)
        if truth is not None:
            persons = _with_truth_error(persons, frames, joints.person_id, joints.points, truth)
    return BoutEvidence(frames=frames, fps=data.fps, n_boxers=int(n_boxers) if n_boxers else None,
                        n_referees=int(data.manifest.get("referees") or 0), cameras=cameras, persons=persons)


def _with_truth_error(persons: dict[int, PersonSeries], frames: np.ndarray, person_ids: np.ndarray,
                      points: np.ndarray, truth: tuple[np.ndarray, np.ndarray, np.ndarray]) -> dict[int, PersonSeries]:
    """Each estimated person's per-frame mean joint error (mm) against the true person nearest on average."""
    t_frames, _, t_points = truth
    true = _on_grid(frames, np.asarray(t_frames, np.int64), np.asarray(t_points, np.float64))  # (T, G, 17, 3)
    out = dict(persons)
    for p, pid in enumerate(person_ids.tolist()):
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames and persons are expected
            err = np.nanmean(np.linalg.norm(points[:, p, None] - true, axis=-1), axis=-1)  # (T, G)
            if not np.isfinite(err).any():
                continue
            g = int(np.nanargmin(np.nanmean(err, axis=0)))
        out[int(pid)] = replace(out[int(pid)], truth_error_mm=err[:, g] * 1000.0)
    return out
