"""What the triangulated COCO-17 joints say about the floor: the people's "up" and their standing feet.

All inputs are ``points`` (T, P, 17, 3) m in the calibration's world, NaN where missing. The sole under a foot is
either its lowest triangulated foot keypoint (heel, toes: :func:`lowest_foot_points`) where the 2D source carries
them, or the COCO ankle less the body model's ankle height.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.body import BodyModelData, forward_numpy
from ringcap.joints import COCO17
LEGS = ((COCO17.index("left_hip"), COCO17.index("left_knee"), COCO17.index("left_ankle")),
        (COCO17.index("right_hip"), COCO17.index("right_knee"), COCO17.index("right_ankle")))
ANKLES = tuple(leg[2] for leg in LEGS)


def body_foot_reference(data: BodyModelData) -> tuple[float, float]:
    """The body model's mean shape in its rest pose -> (ankle height m: the COCO ankle keypoints above the lowest
    vertex, leg length m: COCO hip-knee plus knee-ankle, both legs averaged). Canonical frame, Y up."""
    zeros = np.zeros((1, 3))
    verts, _, coco = forward_numpy(data, np.zeros((1, data.num_betas)), zeros, np.zeros((1, 23, 3)), zeros)
    sole = float(verts[0, :, 1].min())
    ankle = float(np.mean(coco[0, list(ANKLES), 1])) - sole
    legs = [np.linalg.norm(coco[0, h] - coco[0, k]) + np.linalg.norm(coco[0, k] - coco[0, a]) for h, k, a in LEGS]
    return ankle, float(np.mean(legs))


def leg_length_m(points: np.ndarray, person: int) -> float | None:
    """Person's leg length (median hip-knee plus median knee-ankle over frames, legs averaged), m; None unseen."""
    legs = []
    for h, k, a in LEGS:
        thigh = np.linalg.norm(points[:, person, h] - points[:, person, k], axis=-1)
        shank = np.linalg.norm(points[:, person, k] - points[:, person, a], axis=-1)
        if np.isfinite(thigh).any() and np.isfinite(shank).any():
            legs.append(float(np.nanmedian(thigh) + np.nanmedian(shank)))
    return float(np.mean(legs)) if legs else None


# Foot keypoints of each foot in ringcap.io.tables.FOOT6 (big toe, small toe, heel; left, then right), and the
# COCO ankle of that foot (LEGS / ANKLES order: left, right).
FOOT_KEYPOINTS = ((0, 1, 2), (3, 4, 5))


def lowest_foot_points(feet: np.ndarray, feet_views: np.ndarray, ankles: np.ndarray, up: np.ndarray,
                       max_from_ankle_m: float, keypoint_height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The sole under each foot from its keypoints -> (soles (T, P, 2, 3) m, views (T, P, 2) int).

    ``feet`` (T, P, 6, 3) m triangulated foot keypoints (FOOT6 order, NaN missing) and ``feet_views`` (T, P, 6)
    their cameras; ``ankles`` (T, P, 2, 3) m the COCO ankles (left, right). Per foot, the lowest of its keypoints
    along ``up`` (3,) that lies within ``max_from_ankle_m`` of that foot's ankle (a keypoint farther than a foot's
    length from its ankle is a mistriangulation or the other foot's), less ``keypoint_height_m`` along ``up``
    (the keypoints' height over the floor on a flat foot). NaN (views 0) where a foot has no such keypoint.
    """
    T, P = feet.shape[:2]
    soles = np.full((T, P, 2, 3), np.nan)
    sole_views = np.zeros((T, P, 2), dtype=np.int64)
    for foot, kps in enumerate(FOOT_KEYPOINTS):
        pts = feet[:, :, list(kps)]  # (T, P, 3, 3)
        near = np.linalg.norm(pts - ankles[:, :, foot, None], axis=-1) <= max_from_ankle_m  # NaN -> False
        height = np.where(near, pts @ up, np.inf)
        low = np.argmin(height, axis=2)  # (T, P)
        found = np.isfinite(np.min(height, axis=2))
        chosen = np.take_along_axis(pts, low[..., None, None], axis=2)[:, :, 0]
        soles[:, :, foot] = np.where(found[..., None], chosen - keypoint_height_m * up, np.nan)
        chosen_views = np.take_along_axis(feet_views[:, :, list(kps)], low[..., None], axis=2)[..., 0]
        sole_views[:, :, foot] = np.where(found, chosen_views, 0)
    return soles, sole_views


@dataclass(frozen=True)
class FootSamples:
    """Per person-frame, the sole under the lower foot (along ``up``): ``sole`` (N, 3) m, ``person`` (N,) index,
    ``frame`` (N,) index, ``still`` (N,) bool (that foot's ankle standing: slow, no jump, neighbours seen),
    ``views`` (N,) cameras that triangulated the sole's point (the ankle, or the foot keypoint)."""

    sole: np.ndarray
    person: np.ndarray
    frame: np.ndarray
    still: np.ndarray
    views: np.ndarray


def foot_samples(points: np.ndarray, usable: np.ndarray, views: np.ndarray, fps: float, up: np.ndarray,
                 ankle_height_m: np.ndarray, still_speed_m_s: float, max_jump_m: float, window_s: float = 0.2,
                 soles: tuple[np.ndarray, np.ndarray] | None = None) -> FootSamples:
    """The lowest foot point of each person in each frame (see :class:`FootSamples`).

    ``usable`` (T, P, 17) bool: joints to trust (triangulated or spline-filled); ``views`` (T, P, 17) int cameras
    per joint; ``ankle_height_m`` (P,) m: each person's ankle keypoint above the sole, for the sole under the
    ankle; ``soles``: (soles (T, P, 2, 3) m, views (T, P, 2)) the sole of each foot from its keypoints
    (:func:`lowest_foot_points`), which replaces the ankle's where given. A foot is still where its ankle's speed
    over ``window_s`` (centred: the displacement between the window's ends, which averages out the triangulation's
    frame-to-frame noise) is below ``still_speed_m_s`` and no step between two frames of the window exceeds
    ``max_jump_m``: the ankle, a joint the triangulation cleaned, moves as the foot does.
    """
    T, P = points.shape[:2]
    ankles = points[:, :, list(ANKLES)]  # (T, P, 2, 3)
    ok = usable[:, :, list(ANKLES)] & np.all(np.isfinite(ankles), axis=-1)
    w = max(1, int(round(0.5 * window_s * fps)))
    step = np.full((T, P, 2), np.inf)
    step[1:] = np.linalg.norm(ankles[1:] - ankles[:-1], axis=-1)
    step[1:][~(ok[1:] & ok[:-1])] = np.inf  # (t-1 -> t), inf where either end is missing
    padded = np.concatenate([np.full((w, P, 2), np.inf), step, np.full((w + 1, P, 2), np.inf)])
    largest = np.max(np.stack([padded[i + 1: i + 1 + T] for i in range(2 * w)]), axis=0)  # steps t-w+1 .. t+w
    speed = np.full((T, P, 2), np.inf)
    if T > 2 * w:
        speed[w:T - w] = np.linalg.norm(ankles[2 * w:] - ankles[:T - 2 * w], axis=-1) * fps / (2 * w)
    still = ok & (speed < still_speed_m_s) & (largest < max_jump_m)
    if soles is None:
        candidate = ankles - np.asarray(ankle_height_m, dtype=np.float64)[None, :, None, None] * up
        candidate_ok, candidate_views = ok, views[:, :, list(ANKLES)]
    else:
        candidate, candidate_views = soles
        candidate_ok = np.all(np.isfinite(candidate), axis=-1)
    height = np.where(candidate_ok, candidate @ up, np.inf)
    lower = np.argmin(height, axis=2)  # (T, P)
    t_idx, p_idx = np.nonzero(np.isfinite(np.min(height, axis=2)))
    foot = lower[t_idx, p_idx]
    return FootSamples(candidate[t_idx, p_idx, foot], p_idx, t_idx, still[t_idx, p_idx, foot],
                       candidate_views[t_idx, p_idx, foot])
