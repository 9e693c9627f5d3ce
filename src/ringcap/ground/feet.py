"""What the triangulated COCO-17 joints say about the floor: the people's "up" and their standing feet.

All inputs are ``points`` (T, P, 17, 3) m in the calibration's world, NaN where missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ringcap.body import BodyModelData, forward_numpy
from ringcap.joints import COCO17

HIPS = (COCO17.index("left_hip"), COCO17.index("right_hip"))
SHOULDERS = (COCO17.index("left_shoulder"), COCO17.index("right_shoulder"))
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


def pelvis(points: np.ndarray) -> np.ndarray:
    """(T, P, 3) m mid-hip point (NaN where a hip is missing)."""
    return points[:, :, list(HIPS)].mean(axis=2)


def spine_up(points: np.ndarray) -> tuple[np.ndarray | None, int]:
    """The people's mean spine direction (pelvis -> neck, the mid-shoulder point) -> (unit (3,) or None, number of
    person-frames it averages)."""
    spine = points[:, :, list(SHOULDERS)].mean(axis=2) - pelvis(points)
    spine = spine[np.all(np.isfinite(spine), axis=-1)]
    length = np.linalg.norm(spine, axis=-1)
    spine = spine[length > 1e-6] / length[length > 1e-6, None]
    if len(spine) == 0:
        return None, 0
    mean = spine.mean(axis=0)
    return (mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-6 else None), len(spine)


def leg_length_m(points: np.ndarray, person: int) -> float | None:
    """Person's leg length (median hip-knee plus median knee-ankle over frames, legs averaged), m; None unseen."""
    legs = []
    for h, k, a in LEGS:
        thigh = np.linalg.norm(points[:, person, h] - points[:, person, k], axis=-1)
        shank = np.linalg.norm(points[:, person, k] - points[:, person, a], axis=-1)
        if np.isfinite(thigh).any() and np.isfinite(shank).any():
            legs.append(float(np.nanmedian(thigh) + np.nanmedian(shank)))
    return float(np.mean(legs)) if legs else None


@dataclass(frozen=True)
class FootSamples:
    """Per person-frame, the sole under the lower ankle (along ``up``): ``sole`` (N, 3) m, ``person`` (N,) index,
    ``frame`` (N,) index, ``still`` (N,) bool (that ankle standing: slow, no jump, neighbours seen), ``views``
    (N,) cameras that triangulated that ankle."""

    sole: np.ndarray
    person: np.ndarray
    frame: np.ndarray
    still: np.ndarray
    views: np.ndarray


def foot_samples(points: np.ndarray, usable: np.ndarray, views: np.ndarray, fps: float, up: np.ndarray,
                 ankle_height_m: np.ndarray, still_speed_m_s: float, max_jump_m: float, window_s: float = 0.2
                 ) -> FootSamples:
    """The lowest foot point of each person in each frame (see :class:`FootSamples`).

    ``usable`` (T, P, 17) bool: joints to trust (triangulated or spline-filled); ``views`` (T, P, 17) int cameras
    per joint; ``ankle_height_m`` (P,) m: each
    person's ankle keypoint above the sole; a foot is still where its speed over ``window_s`` (centred: the
    displacement between the window's ends, which averages out the triangulation's frame-to-frame noise) is below
    ``still_speed_m_s`` and no step between two frames of the window exceeds ``max_jump_m``.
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
    height = np.where(ok, ankles @ up, np.inf)
    lower = np.argmin(height, axis=2)  # (T, P)
    t_idx, p_idx = np.nonzero(np.isfinite(np.min(height, axis=2)))
    foot = lower[t_idx, p_idx]
    sole = ankles[t_idx, p_idx, foot] - ankle_height_m[p_idx, None] * up
    return FootSamples(sole, p_idx, t_idx, still[t_idx, p_idx, foot],
                       views[:, :, list(ANKLES)][t_idx, p_idx, foot])
