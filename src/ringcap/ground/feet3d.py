"""The foot keypoints in 3D: the associated detections' big toe, small toe and heel per foot, triangulated per
person and frame by the triangulation's own kernel (:func:`ringcap.triangulate.dlt.triangulate_robust`, the
poster's Eq. 1 with view rejection), on the ground stage's frame x person grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.associate.result import Association
from ringcap.cameras import Rig
from ringcap.errors import StageError
from ringcap.io.feet2d import N_FOOT, Feet2D
from ringcap.triangulate.dlt import triangulate_robust, view_weights


@dataclass(frozen=True)
class FootPoints:
    """Triangulated foot keypoints (:data:`ringcap.io.tables.FOOT6` order) on a (T frames, P persons) grid:
    ``points`` (T, P, 6, 3) m in the calibration's world, NaN where fewer than two views saw the keypoint;
    ``views`` (T, P, 6) int cameras the triangulation used."""

    points: np.ndarray
    views: np.ndarray


def triangulate_feet(feet: Feet2D, association: Association, rig: Rig, frames: np.ndarray, person_ids: np.ndarray,
                     *, min_confidence: float, threshold_px: float, per_joint: bool, bout: str | None = None
                     ) -> FootPoints:
    """Foot keypoints of the associated detections -> :class:`FootPoints` on the grid ``frames`` (T,) x
    ``person_ids`` (P,) (the joints3d table's; association rows outside it are left out).

    ``feet`` are the camera set's foot rows (its cameras' feet2d files in order: ``association.row`` indexes them
    as it indexes the keypoints2d rows); ``rig`` the camera set's cameras. As for the body's joints: a keypoint
    below ``min_confidence`` is no view; each view weighs the person's mean foot-keypoint confidence in that camera
    (``per_joint``: each keypoint's own); a view reprojecting beyond ``threshold_px`` px is dropped while three or
    more remain. Raises :class:`StageError` when the association's rows do not match the foot rows.
    """
    n_t, n_p = len(frames), len(person_ids)
    points = np.full((n_t, n_p, N_FOOT, 3), np.nan)
    views = np.zeros((n_t, n_p, N_FOOT), dtype=np.int64)
    if len(association) == 0 or n_t == 0 or n_p == 0:
        return FootPoints(points, views)
    rows = association.row
    if rows.min() < 0 or rows.max() >= len(feet):
        raise StageError(f"association rows point outside the foot keypoints table ({len(feet)} rows): the feet2d "
                         f"files do not match the keypoints2d files the association indexes", bout=bout)
    if np.any(feet.frame[rows] != association.frame) or np.any(feet.camera[rows] != association.camera):
        raise StageError("association rows disagree with the foot keypoints table on frame or camera: the feet2d "
                         "files do not match the keypoints2d files the association indexes", bout=bout)
    index = {name: i for i, name in enumerate(rig.names)}
    unknown = sorted(set(np.unique(association.camera)) - set(index))
    if unknown:
        raise StageError(f"association names cameras not in the rig: {unknown}", bout=bout)
    ti = np.searchsorted(frames, association.frame)
    pi = np.searchsorted(person_ids, association.person_id)
    keep = ((ti < n_t) & (pi < n_p) & (frames[np.minimum(ti, n_t - 1)] == association.frame)
            & (person_ids[np.minimum(pi, n_p - 1)] == association.person_id))
    ci = np.array([index[c] for c in association.camera], dtype=np.int64)
    xy = np.full((n_t, n_p, len(rig), N_FOOT, 2), np.nan)
    conf = np.zeros((n_t, n_p, len(rig), N_FOOT))
    xy[ti[keep], pi[keep], ci[keep]] = feet.xy[rows[keep]]
    conf[ti[keep], pi[keep], ci[keep]] = np.nan_to_num(feet.confidence[rows[keep]])
    und = np.moveaxis(rig.undistort_points(np.moveaxis(xy, 2, 0)), 0, 3)  # (T, P, 6, C, 2)
    conf_k = np.moveaxis(conf, 2, 3)  # (T, P, 6, C)
    usable = (conf_k >= min_confidence) & (conf_k > 0) & np.isfinite(und).all(axis=-1)
    weight = np.where(usable, view_weights(np.where(usable, conf_k, np.nan), per_joint=per_joint, joint_axis=-2),
                      0.0)
    robust = triangulate_robust(rig.projection_matrices(), und, weight, threshold_px=threshold_px)
    return FootPoints(robust.points, robust.views_used.sum(axis=-1).astype(np.int64))
