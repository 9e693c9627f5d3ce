"""Where and why a fit departs from its evidence: per person and joint, per camera, over time, per loss term.

:func:`fit_diagnostics` returns the JSON-ready keys the fitting stage adds to its metrics (QA copies them into
``stages.fit``); no ground truth is needed. Distances are to the triangulated joints the fit was given, the 2D
errors are to the associated 2D keypoints in the views the triangulation used (the triangulation's own error is
measured the same way beside the fit's), so a person seen by few cameras is judged in his views.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ringcap.associate.result import Association
from ringcap.cameras import Rig
from ringcap.errors import StageError
from ringcap.fit.optimise import TERMS
from ringcap.fit.result import SMPLFit
from ringcap.fit.settings import FitSettings
from ringcap.fit.stage import _observations
from ringcap.io.keypoints2d import Keypoints2D
from ringcap.joints import COCO17, COCO17_BONES
from ringcap.triangulate.stage import Joints3D

# Mean length of an isotropic 3D Gaussian error of per-axis std sigma (the Maxwell distribution's mean), / sigma.
MAXWELL_MEAN = 2.0 * np.sqrt(2.0 / np.pi)
# A bone enters the noise estimate when it is seen in this many frames (fewer give no variance worth the name).
MIN_BONE_FRAMES = 10
# Ratios to the triangulation's noise are taken against at least this, mm: below it the estimate is rounding (an
# exact synthetic triangulation has none), and a fit within a few mm of its evidence follows it whatever the ratio.
NOISE_FLOOR_MM = 5.0


def _mean(values: np.ndarray, mask: np.ndarray, axis: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Mean of ``values`` where ``mask``, NaN where nothing counts."""
    total = np.where(mask, values, 0.0).sum(axis=axis)
    count = mask.sum(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _num(x: float | np.floating | np.ndarray, digits: int = 2) -> float | None:
    """A finite float (or 0-d array) rounded for the JSON, None for NaN."""
    value = float(x)
    return round(value, digits) if np.isfinite(value) else None


def _pinhole(points: np.ndarray, projections: np.ndarray) -> np.ndarray:
    """points (..., 3) m, projections (C, 3, 4) -> (C, ..., 2) ideal-pinhole px (NaN behind a camera)."""
    shift = projections[:, :, 3].reshape((len(projections),) + (1,) * (points.ndim - 1) + (3,))
    homo = np.einsum("cij,...j->c...i", projections[..., :3], points) + shift
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(homo[..., 2:] > 1e-6, homo[..., :2] / homo[..., 2:], np.nan)


def loss_shares(terms: dict[str, dict[str, np.ndarray]], person: int | None = None) -> dict[str, Any]:
    """``SMPLFit.loss_terms`` -> {pass: {stage: {term: share of the stage's total}}} for all persons (None) or one
    person index; terms that are off are left out."""
    out: dict[str, Any] = {}
    for pass_name, stages in terms.items():
        out[pass_name] = {}
        for stage_name, values in stages.items():
            v = np.asarray(values, dtype=np.float64)
            v = v.sum(axis=0) if person is None else v[person]
            total = v.sum()
            out[pass_name][stage_name] = {name: _num(x / total, 4) if total > 0 else None
                                          for name, x in zip(TERMS, v) if x != 0}
    return out


def fit_diagnostics(fit: SMPLFit, triangulated: Joints3D, keypoints: Keypoints2D, association: Association,
                    rig: Rig, settings: FitSettings, *, bout: str | None = None) -> dict[str, Any]:
    """Diagnostics of one bout x camera set's fit, keys carrying units.

    ``per_person``: person id (str) -> ``frames``; ``residual_to_triangulated_mm`` / ``..._median_mm`` (fitted vs
    triangulated COCO17 over every joint and frame both have) and ``residual_max_joint_mm``; ``residual_per_joint_mm``
    (COCO17 name -> mean mm); ``views_per_joint`` (name -> mean views the triangulation used) and ``mean_views``;
    ``reprojection_fit_px`` / ``reprojection_triangulated_px`` (camera -> mean px between the fitted /
    triangulated joints projected into the camera and the 2D keypoints the triangulation used there) and their
    ``..._mean_px`` over all cameras; ``bone_length_std_mm`` (``fit`` / ``triangulated``: the mean over COCO17
    bones of each bone length's standard deviation over frames); ``triangulation_noise_mm`` (the random error of
    the triangulated joints that their varying bone lengths imply, :func:`bone_noise_mm`) and
    ``residual_over_noise`` (``residual_to_triangulated_mm`` / max(that, ``NOISE_FLOOR_MM``): near or below 1 the
    fit is as close to its evidence as a body of constant bones can be; well above it, priors, smoothing or the
    body model decide, not the evidence); ``loss_share`` (as :func:`loss_shares`).
    ``residual_over_time_mm``: ``frame`` (T,) and ``persons`` (id -> (T,) mean residual over joints, mm, None
    where absent). ``loss_share``: all persons together. ``cameras``: the rig's names.
    """
    if not np.array_equal(fit.frame, triangulated.frame) or not np.array_equal(fit.person_id,
                                                                               triangulated.person_id):
        raise StageError("fit diagnostics: the fit and the triangulation are on different frames or persons",
                         bout=bout)
    data = _observations(triangulated, keypoints, association, rig, settings, bout)
    tri = triangulated.points  # (T, P, 17, 3)
    fitted = fit.joints_coco17
    dist_mm = np.linalg.norm(fitted - tri, axis=-1) * 1000.0  # (T, P, 17), NaN where either is absent
    has = np.isfinite(dist_mm)
    # Views the triangulation used, in the rig's camera order: (C, T, P, 17).
    cam_of = {c: i for i, c in enumerate(triangulated.cameras)}
    used = np.zeros((len(rig),) + tri.shape[:3], dtype=bool)
    for c, name in enumerate(rig.names):
        if name in cam_of:
            used[c] = triangulated.views_used[..., cam_of[name]]
    observed = np.moveaxis(data.observed_2d, 1, 2)  # (C, T, P, 17, 2)
    seen = used & (np.moveaxis(data.confidence_2d, 1, 2) > 0)
    err_fit = np.linalg.norm(_pinhole(fitted, data.projections) - observed, axis=-1)
    err_tri = np.linalg.norm(_pinhole(tri, data.projections) - observed, axis=-1)
    both = seen & np.isfinite(err_fit) & np.isfinite(err_tri)

    per_person: dict[str, Any] = {}
    over_time: dict[str, list[float | None]] = {}
    for i, pid in enumerate(fit.person_id):
        d, h = dist_mm[:, i], has[:, i]
        joint_mean = _mean(d, h, axis=0)
        views = triangulated.n_views[:, i]
        tri_present = np.isfinite(tri[:, i]).all(-1)
        cam_fit, cam_tri = _mean(err_fit[:, :, i], both[:, :, i], (1, 2)), _mean(err_tri[:, :, i], both[:, :, i],
                                                                                  (1, 2))
        residual, noise = _mean(d, h), bone_noise_mm(tri[:, i])
        per_person[str(int(pid))] = {
            "frames": int(fit.present[:, i].sum()),
            "residual_to_triangulated_mm": _num(residual),
            "residual_to_triangulated_median_mm": _num(np.median(d[h])) if h.any() else None,
            "residual_max_joint_mm": _num(np.nanmax(joint_mean)) if np.isfinite(joint_mean).any() else None,
            "residual_per_joint_mm": {name: _num(x) for name, x in zip(COCO17, joint_mean)},
            "views_per_joint": {name: _num(x) for name, x in zip(COCO17, _mean(views, tri_present, axis=0))},
            "mean_views": _num(_mean(views, tri_present)),
            "reprojection_fit_px": {c: _num(x) for c, x in zip(rig.names, cam_fit)},
            "reprojection_triangulated_px": {c: _num(x) for c, x in zip(rig.names, cam_tri)},
            "reprojection_fit_mean_px": _num(_mean(err_fit[:, :, i], both[:, :, i])),
            "reprojection_triangulated_mean_px": _num(_mean(err_tri[:, :, i], both[:, :, i])),
            "bone_length_std_mm": {"fit": _num(_bone_std_mm(fitted[:, i])),
                                   "triangulated": _num(_bone_std_mm(tri[:, i]))},
            "triangulation_noise_mm": _num(noise),
            "residual_over_noise": _num(residual / max(noise, NOISE_FLOOR_MM)) if np.isfinite(noise) else None,
            "loss_share": loss_shares(fit.loss_terms, i) if fit.loss_terms else {},
        }
        over_time[str(int(pid))] = [_num(x, 1) for x in _mean(d, h, axis=1)]
    return {"per_person": per_person,
            "residual_over_time_mm": {"frame": fit.frame.astype(int).tolist(), "persons": over_time},
            "loss_share": loss_shares(fit.loss_terms) if fit.loss_terms else {},
            "cameras": list(rig.names)}


def _bone_lengths(joints: np.ndarray) -> list[np.ndarray]:
    """(T, 17, 3) m -> each COCO17 bone's lengths (m) over the frames that see both its ends."""
    a, b = (np.array(x) for x in zip(*COCO17_BONES))
    length = np.linalg.norm(joints[:, a] - joints[:, b], axis=-1)  # (T, n_bones), NaN where an end is missing
    return [col[np.isfinite(col)] for col in length.T]


def _bone_std_mm(joints: np.ndarray) -> float:
    """(T, 17, 3) m -> mean over COCO17 bones of the bone length's standard deviation over frames, mm (NaN if no
    bone is seen in two frames)."""
    stds = [np.std(seen) for seen in _bone_lengths(joints) if len(seen) >= 2]
    return float(np.mean(stds)) * 1000.0 if stds else float("nan")


def bone_noise_mm(joints: np.ndarray) -> float:
    """(T, 17, 3) m triangulated joints -> the mean length of their random 3D error, mm, that the variation of the
    COCO17 bone lengths over the bout implies (NaN if no bone is seen in ``MIN_BONE_FRAMES`` frames).

    A body's bones keep their length, so a triangulated bone's length varies only by its ends' errors: with
    independent isotropic errors of per-axis std sigma at each end, var(length) = 2 sigma^2 (the components along
    the bone). sigma^2 is the mean over bones of var / 2, and the mean error length MAXWELL_MEAN sigma. Errors
    that move both ends of a bone alike (a limb offset, a depth shared by the joints of one view pair) do not change
    its length: this is a lower bound on the triangulation's error, not its whole (on the synthetic demo, 0.7x the
    error against the truth). A keypoint that is not a fixed body point (a detector's shoulder rides up with the arm)
    adds its own variation, counted here as noise because no body of constant bones can follow it either.
    """
    var = [np.var(seen) for seen in _bone_lengths(joints) if len(seen) >= MIN_BONE_FRAMES]
    if not var:
        return float("nan")
    return float(MAXWELL_MEAN * np.sqrt(np.mean(var) / 2.0)) * 1000.0
